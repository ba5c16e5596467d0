"""Compiled classical allocators against numpy (single and batch), 200 steps, through singularities.

The references are the numpy backend's allocators (``backend="numpy"``; the default backend is
numba, which would compare the kernels with themselves): the kernels' single step against the
numpy single step, the kernels' batch against the numpy allocator's ``batched()``, like with
like. Each step every form gets the same configuration (the numpy single allocator's
trajectory), through the planar arm's exactly singular stretched start (σ_min(J) = 0) and the
Panda's near-singular zero start (σ_min(J) down to 1e-3). Bound: 1e-12 relative to
max(1, |q̇|∞); measured at most 1.3e-13 (Panda, DLS batch), 5e-15 on the planar arm.

The singularity-robust inverse with dither (a clock t = k·ts: the kernels take t) on the CMG
cluster (``Robot.cmg_pyramid()``) from a regular start and from an exactly singular one (an
internal singularity, :func:`~overact_pin.systems.cmg.singular_gimbal_angles`), and on the
planar arm stretched; same bound, measured at most 6.2e-15 (CMG internal; batch 4.0e-15),
1.7e-15 on the planar arm stretched, 8.3e-17 at the regular CMG start.

Single against batch is not compared: at an exact rank deficiency gradient projection's
manipulability gradient is not unique (the SVD's null vector is arbitrary), and the numpy
single and batch forms themselves differ by 0.43 there.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from overact_pin import Robot
from overact_pin.allocators import make_allocator
from overact_pin.kernels import classical as kc
from overact_pin.systems.cmg import singular_gimbal_angles

TS = 0.01
STEPS = 200


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(1.0, float(np.abs(b).max())))


def _single(name: str, p: Any) -> Callable[..., np.ndarray]:
    if name == "pinv":
        return lambda J, H, u: kc.pinv_step(J, u, p.rcond)
    if name == "dls":
        return lambda J, H, u: kc.dls_step(J, u, p.damping, p.variant == "nakamura", p.w0)
    return lambda J, H, u: kc.gp_step(J, np.ascontiguousarray(H), u, p.gain, p.rcond)


def _batch(name: str, p: Any, B: int) -> Callable[..., np.ndarray]:
    ones = np.ones(B)
    if name == "pinv":
        return lambda J, H, U: kc.pinv_batch(J, U, p.rcond * ones)
    if name == "dls":
        nak = np.full(B, p.variant == "nakamura")
        return lambda J, H, U: kc.dls_batch(J, U, p.damping * ones, nak, p.w0 * ones)
    return lambda J, H, U: kc.gp_batch(J, H, U, p.gain * ones, p.rcond * ones)


ALLOCATORS = [("pinv", {}), ("dls", {}), ("dls", {"variant": "nakamura"}),
              ("gradient_projection", {})]
STARTS = {
    "planar": [(np.zeros(3), np.array([-1.0, 0.3])),  # stretched: exactly singular
               (np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3]), np.array([0.0, 1.0]))],
    "panda": [(np.zeros(7), np.array([0.0, 0.3, 1.0])),
              (np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8]), np.array([0.1, 0.0, 0.05]))],
}


@pytest.mark.parametrize("rname", ["planar", "panda"])
@pytest.mark.parametrize(("name", "kw"), ALLOCATORS, ids=["pinv", "dls", "dls-nakamura", "gp"])
def test_single_and_batch_200_steps(name: str, kw: dict[str, Any], rname: str,
                                    request: pytest.FixtureRequest) -> None:
    robot: Robot = request.getfixturevalue(rname)
    for q, u in STARTS[rname]:
        alloc = make_allocator(name, robot, ts=TS, backend="numpy", **kw)
        assert alloc.backend == "numpy"
        alloc.reset(q)
        ref_batch = alloc.batched(1)
        assert ref_batch.backend == "numpy"
        ref_batch.reset(q[None])
        single, batch = _single(name, alloc.params), _batch(name, alloc.params, 1)
        worst = np.zeros(2)  # kernel vs numpy: single step, batch
        for _ in range(STEPS):
            _, J, H = robot.kinematics(q)
            kin = robot.kinematics_batch(q[None])
            qdot = alloc.step(q, u)
            qdot_b = ref_batch.step(q[None], u[None], kin)[0]
            worst = np.maximum(worst, [_rel(single(J, H, u), qdot),
                                       _rel(batch(kin[1], kin[2], u[None])[0], qdot_b)])
            q = q + TS * qdot
        assert (worst <= 1e-12).all(), worst


@pytest.mark.parametrize(("name", "kw"), ALLOCATORS, ids=["pinv", "dls", "dls-nakamura", "gp"])
def test_batch_rows_are_independent(name: str, kw: dict[str, Any], planar: Robot) -> None:
    rng = np.random.default_rng(2)
    Q = np.vstack([np.zeros(3), rng.uniform(-3, 3, (30, 3))])
    U = rng.normal(size=(31, 2))
    alloc = make_allocator(name, planar, ts=TS, backend="numpy", **kw)  # the numpy reference
    kin = planar.kinematics_batch(Q)
    out = _batch(name, alloc.params, 31)(kin[1], kin[2], U)
    ref = alloc.batched(31)
    ref.reset(Q)
    expected = ref.step(Q, U, kin)
    assert max(_rel(out[b], expected[b]) for b in range(31)) <= 1e-12
    single = _single(name, alloc.params)
    for b in (0, 7):
        np.testing.assert_array_equal(out[b], single(kin[1][b], kin[2][b], U[b]))


def test_pinv_stuck_at_the_stretched_singularity(planar: Robot) -> None:
    J = planar.jacobian(np.zeros(3))
    np.testing.assert_array_equal(kc.pinv_step(J, np.array([-1.0, 0.0]), 1e-12), np.zeros(3))


@pytest.fixture(scope="module")
def cmg() -> Robot:
    return Robot.cmg_pyramid()


SR_STARTS = {
    "cmg-regular": ("cmg", lambda: np.full(4, 0.3), np.array([0.2, -0.1, 0.05])),
    "cmg-internal": ("cmg", lambda: singular_gimbal_angles([1, 0, 0], [1, -1, 1, 1]),
                     np.array([0.2, -0.1, 0.05])),
    "planar-stretched": ("planar", lambda: np.zeros(3), np.array([-1.0, 0.3])),
}


def _sr_args(p: Any) -> tuple[Any, ...]:
    return (p.lambda0, p.mu, p.eps0, p.omega, np.array(p.phases, dtype=float))


@pytest.mark.parametrize("start", list(SR_STARTS))
def test_sr_dither_single_and_batch_200_steps(start: str, request: pytest.FixtureRequest) -> None:
    """sr_dither_step against the numpy single step, sr_dither_batch against numpy's batch, at
    t = k·ts, on the numpy single allocator's trajectory."""
    rname, make_q0, u = SR_STARTS[start]
    robot: Robot = request.getfixturevalue(rname)
    q = make_q0()
    if start != "cmg-regular":
        assert np.linalg.svd(robot.jacobian(q), compute_uv=False)[-1] < 1e-15  # singular
    alloc = make_allocator("sr_dither", robot, ts=TS, backend="numpy")
    assert alloc.backend == "numpy"
    alloc.reset(q)
    ref_batch = alloc.batched(1)
    assert ref_batch.backend == "numpy"
    ref_batch.reset(q[None])
    lam0, mu, eps0, omega, ph = _sr_args(alloc.params)
    one = np.ones(1)
    worst = np.zeros(2)  # kernel vs numpy: single step, batch
    for k in range(STEPS):
        t = k * TS
        J = robot.jacobian(q)
        kin = robot.kinematics_batch(q[None])
        qdot = alloc.step(q, u)
        qdot_b = ref_batch.step(q[None], u[None], kin)[0]
        got = kc.sr_dither_step(J, u, t, lam0, mu, eps0, omega, ph)
        got_b = kc.sr_dither_batch(np.ascontiguousarray(kin[1]), u[None], t, lam0 * one,
                                   mu * one, eps0 * one, omega * one, ph[None])[0]
        worst = np.maximum(worst, [_rel(got, qdot), _rel(got_b, qdot_b)])
        q = q + TS * qdot
    assert (worst <= 1e-12).all(), worst


def test_sr_dither_batch_rows_have_their_own_parameters(cmg: Robot) -> None:
    """Per-row λ0, μ, ε0, ω and phases (B, p): the batch kernel against numpy's batch with the
    same rows, and each row equal bit for bit to the single kernel with that row's values."""
    from overact_pin.allocators.sr_dither import SRDitherParams

    rng = np.random.default_rng(3)
    B = 17
    Q = np.vstack([singular_gimbal_angles([1, 0, 0], [1, -1, 1, 1]),
                   rng.uniform(-3, 3, (B - 1, 4))])
    U = rng.normal(size=(B, 3))
    params = [SRDitherParams(lambda0=float(rng.uniform(0.005, 0.05)),
                             mu=float(rng.uniform(0.0, 20.0)), eps0=float(rng.uniform(0.0, 0.3)),
                             omega=float(rng.uniform(0.0, 6.0)),
                             phases=tuple(float(x) for x in rng.uniform(0, 2 * np.pi, 3)))
              for _ in range(B)]
    alloc = make_allocator("sr_dither", cmg, ts=TS, backend="numpy")
    ref = alloc.batched(B, params=params)
    ref.reset(Q)
    arrays = [np.array([getattr(p, f) for p in params]) for f in
              ("lambda0", "mu", "eps0", "omega", "phases")]
    kin = cmg.kinematics_batch(Q)
    J = np.ascontiguousarray(kin[1])
    for k in range(3):  # the clock advances: t = k ts
        expected = ref.step(Q, U, kin)
        out = kc.sr_dither_batch(J, U, k * TS, *arrays)
        assert max(_rel(out[b], expected[b]) for b in range(B)) <= 1e-12
        for b in (0, 5):
            np.testing.assert_array_equal(
                out[b], kc.sr_dither_step(J[b], U[b], k * TS, *_sr_args(params[b])))
