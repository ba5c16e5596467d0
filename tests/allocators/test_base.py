"""The allocator interface and registry, checked on every allocator and both robots:
tracking away from singularities, finite rates everywhere, batch = per-row reference, and the
invalid-input table."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from overact_pin import Robot
from overact_pin.allocators import (
    Allocator,
    EKFParams,
    allocator_class,
    available_allocators,
    make_allocator,
)
from overact_pin.allocators.base import LoopBatch, checked_vector
from overact_pin.exceptions import InvalidInput, OveractError, UnknownName

ALLOCATORS = ("dls", "ekf", "gradient_projection", "pinv", "qp", "sr_dither")

# A 2-joint arm with a 3-D output: m = 3 > n = 2.
URDF_2R = """<robot name="arm2r">
  <link name="base"/><link name="l1"/><link name="l2"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.5 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="tip"/>
  <joint name="tip_joint" type="fixed"><parent link="l2"/><child link="tip"/>
    <origin xyz="0.5 0 0"/></joint>
</robot>"""


def _random_configurations(robot, count, rng):
    lim = robot.q_limits
    lo, hi = np.maximum(lim[:, 0], -np.pi), np.minimum(lim[:, 1], np.pi)
    return rng.uniform(lo, hi, size=(count, robot.n))


def _singular_configurations(robot, count, rng):
    """Exactly singular configurations: for the planar arm q2, q3 ∈ {0, π} (spec §0); for the
    Panda the output maximised along random directions (workspace boundary, σ_min ~ 1e-11)."""
    if robot.n == 3:
        Q = np.zeros((count, 3))
        Q[:, 0] = rng.uniform(-np.pi, np.pi, count)
        Q[:, 1:] = rng.choice([0.0, np.pi], size=(count, 2))
        return Q
    out = []
    for _ in range(4):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        res = minimize(lambda q, d=d: -float(d @ robot.output(q)), rng.uniform(-1, 1, 7),
                       jac=lambda q, d=d: -(d @ robot.jacobian(q)), method="BFGS",
                       options={"gtol": 1e-12})
        out.append(res.x)
    return np.repeat(np.array(out), count // 4 + 1, axis=0)[:count]


def _sigma_min(J):
    return np.linalg.svd(J, compute_uv=False)[..., -1]


# ---------------------------------------------------------------- registry
def test_registry_lists_and_builds_every_allocator(planar):
    assert available_allocators() == sorted(ALLOCATORS)
    for name in ALLOCATORS:
        alloc = make_allocator(name, planar, ts=0.02)
        assert isinstance(alloc, Allocator) and alloc.name == name and alloc.ts == 0.02
        assert allocator_class(name) is type(alloc)
        assert name in repr(alloc)


def test_registry_holds_each_class_under_its_own_name():
    from overact_pin.allocators import _REGISTRY

    assert {name: cls.name for name, cls in _REGISTRY.items()} == {n: n for n in ALLOCATORS}
    assert all(issubclass(cls, Allocator) for cls in _REGISTRY.values())


def test_registry_imports_without_the_optional_qp_dependencies():
    """Every allocator module is imported with the package: without qpsolvers/daqp the package
    still imports, the others build, and "qp" says how to install its extra."""
    import subprocess
    import sys

    code = """
import importlib.abc, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("qpsolvers", "daqp"):
            raise ImportError(name)
sys.meta_path.insert(0, Block())
import importlib.util
real = importlib.util.find_spec
importlib.util.find_spec = lambda n, *a: None if n in ("qpsolvers", "daqp") else real(n, *a)
from overact_pin import Robot
from overact_pin.allocators import available_allocators, make_allocator
from overact_pin.exceptions import SolverError
robot = Robot.planar_3r()
built = [make_allocator(n, robot).name for n in available_allocators() if n != "qp"]
try:
    make_allocator("qp", robot)
except SolverError as e:
    print(len(built), "pip install overact_pin[qp]" in str(e))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120)
    assert out.stdout.split() == [str(len(ALLOCATORS) - 1), "True"], out.stderr


def test_unknown_allocator_lists_valid_names(planar):
    with pytest.raises(UnknownName, match=r"unknown allocator 'ekff'; valid names: dls, ekf, "
                                          r"gradient_projection, pinv, qp"):
        make_allocator("ekff", planar)


# ---------------------------------------------------------------- tracking
def _converged_rates(alloc, Q, U, robot):
    """Rates after the allocator's transient: 20 steps at fixed configurations (the EKF
    settles within ~10 steps; the others are stateless)."""
    batch = alloc.batched(len(Q))
    batch.reset(Q)
    kin = robot.kinematics_batch(Q)
    for _ in range(20):
        qdot = batch.step(Q, U, kin)
    return qdot, kin


@pytest.mark.parametrize("name", ALLOCATORS)
def test_tracks_away_from_singularities(robots, name):
    """J q̇_d ≈ ẏ_d away from singularities (σ_min(J) ≥ 0.3 m, κ ≤ 1e-3), ‖ẏ_d‖ = 0.1 m/s.

    - pinv, gradient projection: exact, 1e-9 m/s.
    - dls, qp (limits inactive at 0.1 m/s): the damped solution's error is exactly
      λ²(J Jᵀ + λ² I)⁻¹ ẏ_d, bounded by λ²/(σ_min² + λ²) ‖ẏ_d‖ (λ² = ρ for qp).
    - ekf (untuned spec §2 default), after its transient: the prior v1⁻ = (2/3) v1 and the
      pseudo-measurement v1 = κ ≈ 0 (R = 2.5e-3) regularise the solution like a damping
      λ_eff ≈ 0.08 m (measured steady-state error ≈ 3.5–7 % at σ_min ≥ 0.3 m on both robots),
      so we require ‖J q̇ − ẏ_d‖ ≤ 0.1 ‖ẏ_d‖ = λ²/(σ_min² + λ²) at λ = 0.1 m, and the
      realised direction within 6°.
    """
    robot = robots
    rng = np.random.default_rng(11)
    Q = _random_configurations(robot, 20000, rng)
    _, J, _ = robot.kinematics_batch(Q)
    det = np.linalg.det(J @ np.swapaxes(J, 1, 2))
    keep = (_sigma_min(J) >= 0.3) & ((1 + 1000 * det) ** -5 <= 1e-3)
    Q = Q[keep][:200]
    assert len(Q) >= 50
    U = rng.normal(size=(len(Q), robot.m))
    U *= 0.1 / np.linalg.norm(U, axis=1, keepdims=True)
    alloc = make_allocator(name, robot)
    qdot, kin = _converged_rates(alloc, Q, U, robot)
    J = kin[1]
    err = np.linalg.norm(np.einsum("bij,bj->bi", J, qdot) - U, axis=1)
    if name in ("pinv", "gradient_projection"):
        assert err.max() <= 1e-9
    elif name in ("dls", "qp"):
        lam2 = alloc.params.damping ** 2 if name == "dls" else alloc.params.damping
        s = _sigma_min(J)
        assert np.all(err <= lam2 / (s ** 2 + lam2) * 0.1 + 1e-12)
        assert err.max() > 1e-7  # the damping is really there
    else:
        assert err.max() <= 0.1 * 0.1
        Jq = np.einsum("bij,bj->bi", J, qdot)
        cos = np.einsum("bi,bi->b", Jq, U) / (np.linalg.norm(Jq, axis=1) * 0.1)
        assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 6.0


@pytest.mark.parametrize("name", ALLOCATORS)
def test_finite_everywhere_including_singularities(robots, name):
    """10⁴ configurations (a tenth of them exactly singular), 3 steps each: finite rates."""
    robot = robots
    rng = np.random.default_rng(5)
    Q = np.vstack([_random_configurations(robot, 9000, rng),
                   _singular_configurations(robot, 1000, rng)])
    U = rng.normal(size=(len(Q), robot.m))
    s_singular = _sigma_min(robot.kinematics_batch(Q[-1000:])[1])
    assert (s_singular < 1e-14).all() if robot.n == 3 else (s_singular < 1e-8).all()
    batch = make_allocator(name, robot).batched(len(Q))
    batch.reset(Q)
    kin = robot.kinematics_batch(Q)
    for _ in range(3):
        qdot = batch.step(Q, U, kin)
        assert qdot.shape == Q.shape
        assert np.isfinite(qdot).all()
    mon = batch.monitor()
    if name == "ekf":
        assert mon["finite"].all() and (mon["p_eig_min"] > 0).all()


# ---------------------------------------------------------------- batch = per-row reference
def _row_params(name, robot, B):
    n, m = robot.n, robot.m
    from overact_pin.allocators import DLSParams, GPParams, PinvParams, QPParams

    if name == "ekf":
        rng = np.random.default_rng(0)
        return [EKFParams.tied(*10 ** rng.uniform([-5, -7, -7, -9, -9, -3],
                                                  [-3, -5, -5, -7, -7, -2]),
                               n=n, m=m, kappa=bool(i % 2)) for i in range(B)]
    if name == "dls":
        return [DLSParams(damping=0.01 * (1 + i), variant=("constant", "nakamura")[i % 2],
                          w0=0.05 + 0.02 * i) for i in range(B)]
    if name == "gradient_projection":
        return [GPParams(gain=0.5 * i) for i in range(B)]
    if name == "pinv":
        return [PinvParams(rcond=10.0 ** -(8 + i)) for i in range(B)]
    if name == "sr_dither":
        from overact_pin.allocators import SRDitherParams
        from overact_pin.allocators.sr_dither import default_phases

        phases = tuple(default_phases(m))  # resolved, as the batch stores them
        return [SRDitherParams(lambda0=0.01 * (1 + i), eps0=0.005 * i, phases=phases)
                for i in range(B)]
    return [QPParams(damping=1e-4 * (1 + i), qdot_max=tuple([0.2 + 0.3 * i] * n))
            for i in range(B)]


@pytest.mark.parametrize("name", ALLOCATORS)
def test_batch_equals_loop_reference(robots, name):
    """300 steps, rows with different parameters, one row dropped halfway: the vectorised batch
    equals LoopBatch to 1e-12 (both fed the same configurations, away from singularities:
    near them the rates amplify round-off, e.g. the Pinocchio vs numpy Jacobians, without
    bound). Tolerance 1e-12 absolute + 1e-12 relative to the rates [rad/s]: the QP's
    Hessian JᵀJ + ρI has condition ~1/ρ = 1e4, which turns Jacobian round-off into ~1e-12."""
    robot = robots
    B = 6
    params = _row_params(name, robot, B)
    alloc = make_allocator(name, robot)
    batch = alloc.batched(B, params=params)
    loop = alloc.loop_batch(B, params=params)
    assert isinstance(loop, LoopBatch)
    if robot.n == 3:
        q0 = np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3])
        th = 2 * np.pi * np.arange(B) / B
        U = 0.25 * np.column_stack([np.cos(th), np.sin(th)])
    else:
        q0 = np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8])
        U = 0.1 * np.vstack([np.eye(3), -np.eye(3)])
    Q = np.tile(q0, (B, 1))
    batch.reset(Q)
    loop.reset(Q)
    for k in range(300):
        if k == 150:
            mask = np.arange(len(Q)) != 2
            batch.keep(mask)
            loop.keep(mask)
            Q, U = Q[mask], U[mask]
            assert batch.params == loop.params == [p for i, p in enumerate(params) if i != 2]
        qb = batch.step(Q, U, robot.kinematics_batch(Q))
        ql = loop.step(Q, U, None)
        np.testing.assert_allclose(qb, ql, rtol=1e-12, atol=1e-12)
        Q = Q + alloc.ts * qb
    mb, ml = batch.monitor(), loop.monitor()
    assert set(ml) <= set(mb)
    for key in ml:
        np.testing.assert_allclose(mb[key], ml[key], rtol=1e-9)


def test_batch_size_and_params_checked(planar):
    ekf = make_allocator("ekf", planar)
    with pytest.raises(InvalidInput, match=r"params has 2 entries, expected size = 3"):
        ekf.batched(3, params=[EKFParams()] * 2)
    with pytest.raises(InvalidInput, match=r"params\[1\] is a DLSParams, expected EKFParams"):
        from overact_pin.allocators import DLSParams

        ekf.batched(2, params=[EKFParams(), DLSParams()])
    with pytest.raises(InvalidInput, match=r"size = 0, expected an integer >= 1"):
        ekf.batched(0)
    with pytest.raises(UnknownName, match=r"unknown batch option\(s\) \['fast'\] for the 'dls'"):
        make_allocator("dls", planar).batched(2, fast=True)
    batch = ekf.batched(2)
    with pytest.raises(InvalidInput, match=r"Q0 has shape \(3, 3\), expected \(2, 3\)"):
        batch.reset(np.zeros((3, 3)))
    with pytest.raises(InvalidInput, match=r"mask has shape \(3,\), expected \(2,\)"):
        batch.keep([True, True, False])
    batch.reset(np.zeros(3))  # one configuration for every row


# ---------------------------------------------------------------- invalid input
def _cases():
    """(allocator, what, call(robot, alloc) -> None, error, match)."""
    q0 = np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3])
    u = np.array([0.1, 0.0])
    rows = []
    for name in ALLOCATORS:
        rows += [
            (name, "ydot_d shape", lambda r, a: a.step(q0, np.zeros(3)), InvalidInput,
             r"ydot_d has shape \(3,\), expected \(2,\)"),
            (name, "q shape", lambda r, a: a.step(np.zeros(2), u), InvalidInput,
             r"q has shape \(2,\), expected \(3,\)"),
            (name, "ydot_d NaN", lambda r, a: a.step(q0, np.array([np.nan, 0.0])),
             InvalidInput, r"ydot_d contains non-finite values"),
            (name, "q inf", lambda r, a: a.step(np.array([0.0, np.inf, 0.0]), u), InvalidInput,
             r"q contains non-finite values"),
            (name, "q0 shape", lambda r, a: a.reset(np.zeros(4)), InvalidInput,
             r"q0 has shape \(4,\), expected \(3,\)"),
            (name, "unknown parameter", lambda r, a, n=name: make_allocator(n, r, bogus=1),
             UnknownName, rf"unknown parameter\(s\) \['bogus'\] for the '{name}' allocator"),
            (name, "m > n", lambda r, a, n=name: make_allocator(n, Robot.from_urdf(
                URDF_2R, "tip", "position", load_geometry=False)), InvalidInput,
             rf"'arm2r' has m = 3 outputs and n = 2 joints; the '{name}' allocator needs m <= n"),
            (name, "ts", lambda r, a, n=name: make_allocator(n, r, ts=0.0), InvalidInput,
             r"ts = 0\.0, expected a finite value > 0"),
            (name, "params type", lambda r, a, n=name: make_allocator(
                n, r, params=EKFParams() if n != "ekf" else None, damping=1.0),
             (InvalidInput, UnknownName), r"expected \w+Params for the|unknown parameter"),
        ]
    rows += [
        ("ekf", "non-positive Q", lambda r, a: make_allocator("ekf", r, qd=[1e-4] * 7 + [-1.0]),
         InvalidInput, r"qd\[7\] = -1\.0, expected every entry > 0"),
        ("ekf", "zero R", lambda r, a: make_allocator("ekf", r, rd=[0.0] * 8), InvalidInput,
         r"rd\[0\] = 0\.0, expected every entry > 0"),
        ("dls", "variant", lambda r, a: make_allocator("dls", r, variant="wampler"),
         InvalidInput, r"variant = 'wampler', expected one of \['constant', 'nakamura'\]"),
        ("dls", "damping", lambda r, a: make_allocator("dls", r, damping=-0.1), InvalidInput,
         r"damping = -0\.1, expected a finite value > 0"),
        ("gradient_projection", "gain", lambda r, a: make_allocator(
            "gradient_projection", r, gain=np.nan), InvalidInput, r"gain = nan"),
        ("pinv", "rcond", lambda r, a: make_allocator("pinv", r, rcond=0), InvalidInput,
         r"rcond = 0, expected a finite value > 0"),
        ("qp", "qdot_max sign", lambda r, a: make_allocator("qp", r, qdot_max=(1.0, -1.0, 1.0)),
         InvalidInput, r"qdot_max\[1\] = -1\.0, expected every entry > 0"),
        ("qp", "qdot_max size", lambda r, a: make_allocator("qp", r, qdot_max=(1.0, 1.0)),
         InvalidInput, r"qdot_max has 2 entries, expected n = 3"),
    ]
    return rows


@pytest.mark.parametrize("name, what, call, error, match", _cases(),
                         ids=[f"{c[0]}-{c[1]}" for c in _cases()])
def test_invalid_input(planar, name, what, call, error, match):
    alloc = make_allocator(name, planar)
    with pytest.raises(error, match=match) as info:
        call(planar, alloc)
    assert isinstance(info.value, OveractError)


def test_checked_vector_fast_path_and_fallback():
    x = np.array([1.0, 2.0])
    assert checked_vector(x, "x", 2) is x  # no copy on the hot path
    np.testing.assert_array_equal(checked_vector([1, 2], "x", 2), x)  # converted
    big = np.array([1e308, 1e308])  # the sum overflows, the vector is finite: accepted
    assert checked_vector(big, "x", 2) is not None
    with pytest.raises(InvalidInput, match=r"x contains non-finite"):
        checked_vector(np.array([np.inf, -np.inf]), "x", 2)


@pytest.mark.parametrize("name", ALLOCATORS)
def test_pickle_keeps_state_and_rebuilds_buffers(planar, q0, name):
    """A pickled allocator (or batch) continues exactly where the original is (for worker
    processes); its preallocated buffers and their views are rebuilt, not copied."""
    import pickle

    alloc = make_allocator(name, planar)
    alloc.reset(q0)
    u = np.array([0.3, -0.2])
    q = q0.copy()
    for _ in range(5):
        q = q + alloc.ts * alloc.step(q, u)
    twin = pickle.loads(pickle.dumps(alloc))
    batch = alloc.batched(2)
    Q = np.tile(q, (2, 1))
    batch.reset(Q)
    batch.step(Q, np.tile(u, (2, 1)), planar.kinematics_batch(Q))
    batch_twin = pickle.loads(pickle.dumps(batch))
    for _ in range(5):
        a, b = alloc.step(q, u), twin.step(q, u)
        np.testing.assert_array_equal(a, b)
        kin = planar.kinematics_batch(Q)
        np.testing.assert_array_equal(batch.step(Q, np.tile(u, (2, 1)), kin),
                                      batch_twin.step(Q, np.tile(u, (2, 1)), kin))
        q = q + alloc.ts * a


# ---------------------------------------------------------------------- one resolver
def test_every_entry_point_accepts_the_same_allocator_forms(planar, q0):
    """A name, a parameter dataclass and an instance mean the same allocator everywhere."""
    from overact_pin.allocators import EKFParams, resolve_allocator
    from overact_pin.closed_loop import simulate_closed_loop
    from overact_pin.kinematic import simulate_kinematic
    from overact_pin.references import Ramp

    forms = ["ekf", EKFParams(), make_allocator("ekf", planar)]
    for form in forms:
        assert resolve_allocator(planar, form).name == "ekf"
    kin = [simulate_kinematic(planar, f, q0, ydot_d_fn=np.array([0.2, 0.1]), duration=0.1).q
           for f in forms]
    cl = [simulate_closed_loop(planar, f, None, Ramp.from_angle(0.3), 0.05).q for f in forms]
    for runs in (kin, cl):
        for other in runs[1:]:
            np.testing.assert_array_equal(other, runs[0])


def test_resolver_rejects_with_one_message(planar, panda):
    from overact_pin.allocators import resolve_allocator

    with pytest.raises(InvalidInput, match=r"allocator = 3, expected an Allocator"):
        resolve_allocator(planar, 3)
    with pytest.raises(InvalidInput, match=r"built for a robot with n = 7, m = 3"):
        resolve_allocator(planar, make_allocator("pinv", panda))
    with pytest.raises(InvalidInput, match=r"ts = 0.02 s differs"):
        resolve_allocator(planar, make_allocator("pinv", planar, ts=0.02), ts=0.01)
    with pytest.raises(UnknownName, match=r"valid names: dls, ekf"):
        resolve_allocator(planar, "ekff")
    duck = type("Duck", (), {"ts": 0.01, "reset": lambda s, q: None, "step": lambda s, q, u: q})()
    with pytest.raises(InvalidInput, match="expected an Allocator"):
        resolve_allocator(planar, duck)
    assert resolve_allocator(planar, duck, protocol=True) is duck


@pytest.mark.parametrize("module", ["base", "params", "batch", "linalg", "derived", "ekf",
                                    "ekf_params", "ekf_batch", "resolve"])
def test_module_examples_run(module):
    import doctest
    import importlib

    mod = importlib.import_module(f"overact_pin.allocators.{module}")
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0 and result.attempted >= 1


def test_moved_names_keep_their_old_import_paths():
    """base.py and ekf.py were split; what they exported is still importable from them."""
    from overact_pin.allocators import base, batch, ekf, ekf_batch, ekf_params, linalg, params

    for name in ("AllocatorParams", "NoParams", "make_params"):
        assert getattr(base, name) is getattr(params, name)
    for name in ("BatchAllocator", "LoopBatch", "Kinematics"):
        assert getattr(base, name) is getattr(batch, name)
    for name in ("det_small", "det_rows", "solve_spd"):
        assert getattr(base, name) is getattr(linalg, name)
    assert ekf.BatchEKF is ekf_batch.BatchEKF and ekf.EKFParams is ekf_params.EKFParams
    assert ekf.DEFAULT_QD_BLOCKS == ekf_params.DEFAULT_QD_BLOCKS
