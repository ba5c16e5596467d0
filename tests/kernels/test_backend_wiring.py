"""The ``backend`` option threaded through the allocators and the batched evaluation.

numba and numpy trajectories, step by step with the configuration fed back (200 steps), from a
stretched (singular) start and from a generic one, on the planar arm and the Panda: the EKF to
1e-12 (relative to max(1, |q̇|∞); the Panda's 5e-12: see :data:`EKF_FED_BACK`). Every
allocator with a compiled kernel on the planar arm, the Panda and the CMG cluster, from
generic and from exactly singular starts (planar and Panda stretched, CMG internal and
saturation singularities): 200 single steps on the numpy backend's trajectory, each backend
with its own internal state. Bounds, per step: the EKF 1e-12; the classical allocators
1e-13 × the conditioning that amplifies their round-off (:func:`_amplifier`: for pinv and
gradient projection s_max over the smallest kept singular value, for DLS cond(J Jᵀ + λ² I),
for sr_dither cond(J Jᵀ + λ E(t)), the systems they solve). Measured maxima of error /
amplifier: pinv 1.8e-16, gradient projection 1.1e-16, DLS 1.7e-16, sr_dither 1.1e-16; the
EKF's error 2.2e-13. Their fed-back trajectories through the singular boundary are not a
meaningful 1e-12 test. qp has no kernel: the numba backend runs its numpy code, checked as
such, not as a numeric comparison. On the
planar arm the compiled single step and the compiled manoeuvre kernel are one step function:
replay and batch agree bit for bit.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from overact_pin import Robot
from overact_pin.allocators import (
    Allocator,
    available_allocators,
    make_allocator,
    qp_available,
)
from overact_pin.allocators.base import det_small
from overact_pin.allocators.dls import damping_squared
from overact_pin.allocators.sr_dither import dither_matrix
from overact_pin.exceptions import UnknownName
from overact_pin.maneuvers import ManeuverSuite
from overact_pin.open_loop import evaluate_batch, evaluate_open_loop
from overact_pin.systems.cmg import singular_gimbal_angles
from overact_pin.tuning import SearchSpace

STARTS = {"stretched": 0.0, "generic": 0.3}


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(1.0, float(np.abs(b).max())))


#: Bound of the fed-back EKF trajectories. The Panda's from its stretched (singular) start
#: amplifies round-off about 5000-fold: on the numpy backend alone, one ulp on q after the
#: first step moves the rates by 1.1e-12 at step 143 (measured with the output-scaled default
#: covariances of issue 17; 1.1e-12 between the backends then, 6.4e-13 before by luck).
EKF_FED_BACK = {"planar": 1e-12, "panda": 5e-12}


@pytest.mark.parametrize("start", list(STARTS))
@pytest.mark.parametrize("rname", ["planar", "panda"])
def test_ekf_trajectories_agree(rname: str, start: str, request: pytest.FixtureRequest) -> None:
    robot: Robot = request.getfixturevalue(rname)
    q0 = np.full(robot.n, STARTS[start])
    u = np.r_[-1.0, np.zeros(robot.m - 1)] if start == "stretched" else np.full(robot.m, 0.2)
    a = make_allocator("ekf", robot, backend="numpy")
    b = make_allocator("ekf", robot, backend="numba")
    assert (a.backend, b.backend) == ("numpy", "numba")
    a.reset(q0)
    b.reset(q0)
    qa, qb = q0.copy(), q0.copy()
    ba, bb = a.batched(3), b.batched(3)
    assert bb.backend == "numba"
    Qa = np.tile(q0, (3, 1))
    Qb = Qa.copy()
    U = np.tile(u, (3, 1)) * np.array([[1.0], [0.5], [-0.3]])
    for _ in range(200):
        da, db = a.step(qa, u), b.step(qb, u)
        assert _rel(db, da) <= EKF_FED_BACK[rname]
        qa, qb = qa + 0.01 * da, qb + 0.01 * db
        Da = ba.step(Qa, U, robot.kinematics_batch(Qa))
        Db = bb.step(Qb, U, robot.kinematics_batch(Qb))
        assert _rel(Db, Da) <= EKF_FED_BACK[rname]
        Qa, Qb = Qa + 0.01 * Da, Qb + 0.01 * Db
    np.testing.assert_allclose(b.covariance, a.covariance, rtol=0,
                               atol=1e-12 * np.abs(a.covariance).max())


@pytest.mark.parametrize("name", ["pinv", "dls", "gradient_projection", "sr_dither"])
def test_classical_same_configurations(name: str, planar: Robot) -> None:
    a = make_allocator(name, planar, backend="numpy")
    b = make_allocator(name, planar, backend="numba")
    ba, bb = a.batched(2), b.batched(2)
    q = np.full(3, 0.3)
    u = np.full(2, 0.2)
    for k in range(200):
        da = a.step(q, u)
        Q = np.stack([q, q + 0.01])
        amp = max(1.0, *(_amplifier(a, planar.jacobian(x), k * a.ts) for x in Q))
        assert _rel(b.step(q, u), da) <= 1e-13 * amp
        kin = planar.kinematics_batch(Q)
        Y = np.stack([u, -u])
        assert _rel(bb.step(Q, Y, kin), ba.step(Q, Y, kin)) <= 1e-13 * amp
        q = q + 0.01 * da


def test_unknown_backend_is_refused(planar: Robot) -> None:
    with pytest.raises(UnknownName, match="valid backends"):
        make_allocator("ekf", planar, backend="cuda")


def test_evaluate_batch_backends_agree_on_well_posed_rows(planar: Robot) -> None:
    suite = ManeuverSuite(n_directions=8)
    space = SearchSpace.default(planar)
    params = [space.to_params(space.center), space.to_params(space.center - 0.5)]
    a = evaluate_batch(planar, params, suite, backend="numpy")
    b = evaluate_batch(planar, params, suite, backend="numba", workers=1)
    np.testing.assert_allclose(b.criteria, a.criteria, rtol=1e-10, atol=1e-10)
    assert (a.feasible == b.feasible).all()


def test_tuning_identical_between_backends(planar: Robot,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    """Same seed, both backends: the same individuals, the same chosen one, criteria to 1e-10
    except on chaotic individuals, where numpy's own two paths (batched and per-manoeuvre
    reference) disagree by more than 1e-10 as well; there numba's distance from numpy's batch
    is at most 10 × numpy's own spread + 1e-10 (measured: rows 9 and 18 of 24, 2.6e-8 against
    a spread of 8.7e-8 and 1.2e-3 against 1.4e-3)."""
    from overact_pin.open_loop import evaluate_open_loop
    from overact_pin.tuning import tune_allocator

    suite = ManeuverSuite(n_directions=8)
    a = tune_allocator(planar, suite, generations=3, population=8, rng=1, backend="numpy")
    b = tune_allocator(planar, suite, generations=3, population=8, rng=1, backend="numba")
    np.testing.assert_array_equal(b.individuals.genes, a.individuals.genes)
    np.testing.assert_array_equal(b.individuals.feasible, a.individuals.feasible)
    assert b.chosen_index == a.chosen_index
    ca, cb = a.individuals.criteria, b.individuals.criteria
    off = np.flatnonzero((np.abs(cb - ca) > 1e-10 * np.maximum(1.0, np.abs(ca))).any(axis=1))
    assert off.size <= len(ca) // 8, off
    monkeypatch.setenv("OVERACT_PIN_BACKEND", "numpy")  # the reference path's allocator
    for i in off:  # each is a row where numpy disagrees with itself, by as much
        p = a.space.to_params(a.individuals.genes[i])
        ref = evaluate_open_loop(planar, p, suite, method="reference")
        assert abs(ref.max_deviation_deg - ca[i, 0]) > 1e-10, i
        spread = np.abs(ref.criteria - ca[i])
        assert (np.abs(cb[i] - ca[i]) <= 10.0 * spread + 1e-10).all(), (i, cb[i] - ca[i], spread)


@pytest.fixture(scope="module")
def cmg() -> Robot:
    return Robot.cmg_pyramid()


#: Panda, output the TCP position: the elbow stretched (q4 aligns the shoulder, the 0.0825 m
#: elbow offsets and the wrist) and q6 putting the TCP (0.088 m, 0.2104 m from the wrist) on
#: that line, so the TCP is at its maximal distance from the shoulder: σ_min(J) = 7e-17.
PANDA_STRETCHED = np.array([0.0, 0.0, 0.0, -(np.arctan(0.0825 / 0.316) + np.arctan(0.0825 / 0.384)),
                            0.0, np.pi - np.arctan(0.088 / 0.2104) + np.arctan(0.0825 / 0.384),
                            0.0])
#: Starts of the 200-step test: a generic one per system (σ_min(J) ≥ 0.8 on the CMG and ≥ 0.16
#: on the Panda along it) and exactly singular ones: the planar arm stretched, the Panda
#: stretched, the CMG at an internal singularity and on its saturation surface (u = x).
SINGLE_STEP_STARTS = {
    "planar-generic": ("planar", lambda: np.full(3, 0.3)),
    "planar-stretched": ("planar", lambda: np.zeros(3)),
    "panda-generic": ("panda", lambda: np.full(7, 0.3)),
    "panda-stretched": ("panda", lambda: PANDA_STRETCHED),
    "cmg-generic": ("cmg", lambda: np.full(4, 0.3)),
    "cmg-internal": ("cmg", lambda: singular_gimbal_angles([1, 0, 0], [1, -1, 1, 1])),
    "cmg-saturation": ("cmg", lambda: singular_gimbal_angles([1, 0, 0], [1, 1, 1, 1])),
}
#: Allocators with compiled kernels on the numba backend, and those without (numpy code on both
#: backends: a numeric comparison of the two would compare one function with itself).
KERNEL_ALLOCATORS = ("dls", "ekf", "gradient_projection", "pinv", "sr_dither")
NUMPY_ONLY_ALLOCATORS = ("qp",)


def _amplifier(alloc: Allocator, J: np.ndarray, t: float = 0.0) -> float:
    """The conditioning that amplifies the round-off of one classical step (1 for the EKF).

    Pseudo-inverse and gradient projection: s_max over the smallest singular value they keep
    (> rcond · s_max); cond(J) itself is infinite at an exact singularity and would void the
    bound there. DLS solves J Jᵀ + λ² I: its condition number (≈ cond(J)² away from
    singularities, where the normal equations square it; measured errors reach 0.5 ε of it).
    sr_dither solves J Jᵀ + λ E(t) (λ = λ0 exp(−μ det J Jᵀ), E(t) at the step's time ``t``):
    its condition number, in the same way.
    """
    s = np.linalg.svd(J, compute_uv=False)
    if alloc.name in ("pinv", "gradient_projection"):
        kept = s[s > alloc.params.rcond * s[0]]  # type: ignore[attr-defined]
        return float(s[0] / kept[-1]) if kept.size else 1.0
    if alloc.name == "dls":
        p = alloc.params
        M = J @ J.T
        lam2 = damping_squared(M, p.damping, p.variant == "nakamura", p.w0)  # type: ignore[attr-defined]
        return float(np.linalg.cond(M + lam2 * np.eye(len(M))))
    if alloc.name == "sr_dither":
        p = alloc.params
        M = J @ J.T
        lam = p.lambda0 * np.exp(-p.mu * det_small(M))  # type: ignore[attr-defined]
        E = dither_matrix(t, len(M), eps0=p.eps0, omega=p.omega,  # type: ignore[attr-defined]
                          phases=p.phases)  # type: ignore[attr-defined]
        return float(np.linalg.cond(M + lam * E))
    return 1.0


def test_every_allocator_is_classified() -> None:
    assert sorted(KERNEL_ALLOCATORS + NUMPY_ONLY_ALLOCATORS) == sorted(available_allocators())


@pytest.mark.parametrize("name", KERNEL_ALLOCATORS)
@pytest.mark.parametrize("start", list(SINGLE_STEP_STARTS))
def test_every_allocator_200_single_steps(name: str, start: str,
                                          request: pytest.FixtureRequest) -> None:
    """Issue 16's check: numba vs numpy, step by step, every compiled allocator and shipped
    system, generic and exactly singular starts.

    Bound per step: 1e-13 × max(1, :func:`_amplifier`) relative to max(1, |q̇|∞) (the EKF:
    1e-12). Measured maxima of error / amplifier: pinv 1.8e-16, gradient projection 1.1e-16,
    DLS 1.7e-16 (its largest raw error 1.7e-12, planar generic, cond(J Jᵀ + λ² I) = 1.7e4),
    sr_dither 1.1e-16 (Panda generic; its largest raw error 6.2e-15, CMG internal, where
    cond(J Jᵀ + λ E) reaches 2.7e2; 7.8e-16 CMG saturation, 8.3e-17 CMG generic); the EKF
    2.2e-13 (planar generic; 2.1e-13 Panda stretched, 2.5e-14 CMG internal).
    """
    rname, make_q0 = SINGLE_STEP_STARTS[start]
    robot: Robot = request.getfixturevalue(rname)
    q = make_q0()
    if start.endswith(("stretched", "internal", "saturation")):
        assert np.linalg.svd(robot.jacobian(q), compute_uv=False)[-1] < 1e-15  # singular
    a = make_allocator(name, robot, backend="numpy")
    b = make_allocator(name, robot, backend="numba")
    u = np.r_[0.2, -0.1, 0.05][:robot.m]
    a.reset(q)
    b.reset(q)
    worst = 0.0
    for k in range(200):
        da, db = a.step(q, u), b.step(q, u)
        amp = _amplifier(a, robot.jacobian(q), k * a.ts)
        bound = 1e-12 if name == "ekf" else 1e-13 * max(1.0, amp)
        worst = max(worst, _rel(db, da) / bound)
        q = q + 0.01 * da
    assert worst <= 1.0, worst


def _block_kernels(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make every compiled-kernel module unimportable (``import`` raises ImportError)."""
    import pkgutil

    import overact_pin.kernels

    for mod in pkgutil.iter_modules(overact_pin.kernels.__path__):
        if mod.name != "backend":
            monkeypatch.setitem(sys.modules, f"overact_pin.kernels.{mod.name}", None)


@pytest.mark.parametrize("name", NUMPY_ONLY_ALLOCATORS)
@pytest.mark.parametrize("start", ["planar-generic", "panda-stretched", "cmg-internal"])
def test_allocators_without_a_kernel_take_the_numpy_path(name: str, start: str,
                                                         request: pytest.FixtureRequest,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    """qp has no compiled kernel: on the numba backend it runs the numpy code.

    Not a numba-vs-numpy comparison (there is nothing compiled to compare): the numba-backend
    allocator builds, steps and batches with every kernel module unimportable (a kernel
    allocator cannot: checked with pinv), and so gives the numpy backend's numbers bit for bit.
    """
    if name == "qp" and not qp_available():
        pytest.skip("the qp extra is not installed")
    rname, make_q0 = SINGLE_STEP_STARTS[start]
    robot: Robot = request.getfixturevalue(rname)
    _block_kernels(monkeypatch)
    with pytest.raises(ImportError):
        make_allocator("pinv", robot, backend="numba")  # the block works
    a = make_allocator(name, robot, backend="numpy")
    b = make_allocator(name, robot, backend="numba")
    assert b.backend == "numba"
    q = make_q0()
    u = np.r_[0.2, -0.1, 0.05][:robot.m]
    a.reset(q)
    b.reset(q)
    ba, bb = a.batched(2), b.batched(2)
    assert bb.backend == "numba"
    Q = np.stack([q, q + 0.01])
    ba.reset(Q)
    bb.reset(Q)
    for _ in range(200):
        da = a.step(q, u)
        np.testing.assert_array_equal(b.step(q, u), da)
        kin = robot.kinematics_batch(Q)
        Da = ba.step(Q, np.stack([u, -u]), kin)
        np.testing.assert_array_equal(bb.step(Q, np.stack([u, -u]), kin), Da)
        q, Q = q + 0.01 * da, Q + 0.01 * Da


@pytest.mark.parametrize("rname", ["planar", "cmg"])
def test_sr_dither_numba_backend_runs_the_kernels(rname: str, request: pytest.FixtureRequest,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """The numba backend's sr_dither calls sr_dither_step / sr_dither_batch (so the 200-step
    comparisons compare the kernels with numpy), with the clock t = k·ts; numpy calls neither."""
    from overact_pin.kernels import classical

    robot: Robot = request.getfixturevalue(rname)
    calls: list[tuple[str, float]] = []

    def spy(kernel_name: str) -> object:
        kernel = getattr(classical, kernel_name)

        def wrapped(J: np.ndarray, ydot: np.ndarray, t: float, *args: object) -> np.ndarray:
            calls.append((kernel_name, t))
            return kernel(J, ydot, t, *args)  # type: ignore[no-any-return]
        return wrapped

    for kernel_name in ("sr_dither_step", "sr_dither_batch"):
        monkeypatch.setattr(classical, kernel_name, spy(kernel_name))
    q = np.full(robot.n, 0.3)
    u = np.r_[0.2, -0.1, 0.05][:robot.m]
    Q = np.stack([q, q + 0.01])
    kin = robot.kinematics_batch(Q)
    for backend in ("numpy", "numba"):
        alloc = make_allocator("sr_dither", robot, ts=0.02, backend=backend)
        batch = alloc.batched(2)
        for _ in range(3):
            alloc.step(q, u)
            batch.step(Q, np.stack([u, -u]), kin)
    assert calls == [(f"sr_dither_{form}", k * 0.02) for k in range(3)
                     for form in ("step", "batch")]


def test_replay_equals_the_manoeuvre_kernel_bit_for_bit(planar: Robot) -> None:
    """One step function (kernels.ekf.ekf_core) and one q update: the compiled single step
    replayed manoeuvre by manoeuvre, the recorded batch and the tuning's kernel agree exactly."""
    suite = ManeuverSuite(n_directions=6, t_max=2.0)
    space = SearchSpace.default(planar)
    p = space.to_params(space.center - 0.3)
    batch = evaluate_batch(planar, [p, p], suite, backend="numba", workers=2)
    replay = evaluate_open_loop(planar, p, suite, backend="numba")
    single = evaluate_open_loop(planar, make_allocator("ekf", planar, params=p, backend="numba"),
                                suite, method="reference")
    np.testing.assert_array_equal(replay.criteria, batch.criteria[0])
    np.testing.assert_array_equal(replay.deviation_deg, batch.deviation_deg[1])
    np.testing.assert_array_equal(replay.n_steps, single.n_steps)
    np.testing.assert_array_equal(replay.q, single.q)  # the trajectories, bit for bit
    # the reference's outputs are Pinocchio's (the kernel's the closed form): round-off
    np.testing.assert_allclose(replay.criteria, single.criteria, rtol=1e-12, atol=0)
    np.testing.assert_allclose(replay.p_eig_max, single.p_eig_max, rtol=1e-10)
