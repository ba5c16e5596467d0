"""Compiled EKF step against the numpy EKF (single and batch), 200 steps, planar arm and Panda.

Both implementations get the same configurations (the numpy filter's trajectory) and each
carries its own state and covariance; the state, the rates and the covariance are compared at
every step. Bounds: state and rates to 1e-12 relative to max(1, |value|∞); the covariance to
1e-12 relative to its largest entry (it is O(1e-4) for the default covariances).

Where S = C P⁻ Cᵀ + R is ill-conditioned (the "planar-tuned" case: R spans 5e-8 … 1e-2) the
two numpy implementations themselves (Cholesky in the single filter, LU in the batch) differ
by more than 1e-12 (2.5e-11 on the rates): the round-off of the gain solve, amplified by
cond(S). There the bound is 4 × that spread of the numpy implementations, measured in the test
(the spread itself must stay ≤ 1e-10).

The reference single filter is the numpy backend's (``backend="numpy"``: the default, numba,
would compare the kernel with itself). Measured, kernel against numpy: ≤ 6.2e-15 on the rates
and ≤ 1.3e-15 on the covariance in every case but "planar-tuned", where it is 3.8e-11 (rates)
and 1.7e-11 (covariance) against a numpy spread of 2.5e-11 and 1.1e-11.
"""

from __future__ import annotations

import numpy as np
import pytest

from overact_pin import Robot
from overact_pin.allocators import EKFParams, make_allocator
from overact_pin.allocators.ekf import BatchEKF
from overact_pin.kernels.ekf import (
    ekf_batch,
    ekf_step,
    ekf_step_planar,
    ekf_step_planar_into,
    planar_step_context,
)
from overact_pin.kernels.planar import planar_geometry

TS = 0.01
STEPS = 200


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(1.0, float(np.abs(b).max())))


def _kappa(p: EKFParams, robot: Robot) -> np.ndarray:
    """The kernel's ``(g / d_ref, e, on)``: the scale-free κ's effective gain."""
    return np.array([p.kappa_gain / robot.kappa_reference, p.kappa_exponent,
                     1.0 if p.kappa else 0.0])


CASES = {
    # stretched (singular) start, inward command: κ → 1 drives the escape
    "planar-stretched": ("planar", np.zeros(3), np.array([-1.0, 0.0]), {}),
    "planar-stretched-no-kappa": ("planar", np.zeros(3), np.array([-1.0, 0.0]),
                                  {"kappa": False}),
    # the paper's q0, outward to the stretched boundary and through it
    "planar-q0-outward": ("planar", np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3]),
                          np.array([0.0, 1.0]), {}),
    "planar-tuned": ("planar", np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3]),
                     np.array([0.6, -0.8]),
                     {"qd": (3e-3,) * 3 + (2e-5,) * 3 + (4e-6,) * 2,
                      "rd": (1e-7,) * 2 + (5e-8,) * 3 + (1e-2,) * 3, "kappa_exponent": 3.0}),
    "panda": ("panda", np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8]),
              np.array([0.1, 0.0, 0.05]), {}),
    "panda-stretched": ("panda", np.zeros(7), np.array([0.0, 0.0, 1.0]), {}),
}


@pytest.mark.parametrize("case", list(CASES))
def test_single_filter_200_steps(case: str, request: pytest.FixtureRequest) -> None:
    rname, q, u, kw = CASES[case]
    robot: Robot = request.getfixturevalue(rname)
    ekf = make_allocator("ekf", robot, ts=TS, backend="numpy", **kw)  # not the default numba
    assert ekf.backend == "numpy"
    ekf.reset(q)
    p = ekf.params
    numpy_batch = BatchEKF(robot, TS, [p])
    assert numpy_batch.backend == "numpy"
    numpy_batch.reset(q[None])
    qd, rd, kap = np.array(p.qd), np.array(p.rd), _kappa(p, robot)
    v, P = np.zeros(len(qd)), np.diag(np.array(p.p0_diagonal))
    worst = np.zeros(3)  # kernel vs numpy single filter: state, rates, covariance
    spread = np.zeros(3)  # numpy batch vs numpy single filter
    for _ in range(STEPS):
        kin = robot.kinematics(q)
        _, J, H = kin
        v, P, _, ok = ekf_step(v, P, J, np.ascontiguousarray(H), u * TS, qd, rd, kap)
        assert ok
        qdot_b = numpy_batch.step(q[None], u[None], tuple(a[None] for a in kin))[0]
        qdot = ekf.step(q, u)
        Pref = ekf.covariance
        scale = np.abs(Pref).max()
        worst = np.maximum(worst, [_rel(v, ekf.state), _rel(v[:robot.n] / TS, qdot),
                                   float(np.abs(P - Pref).max() / scale)])
        spread = np.maximum(spread, [_rel(numpy_batch.state[0], ekf.state), _rel(qdot_b, qdot),
                                     float(np.abs(numpy_batch.covariance[0] - Pref).max()
                                           / scale)])
        np.testing.assert_array_equal(P, P.T)  # exactly symmetric
        q = q + TS * qdot
    assert (spread <= 1e-10).all(), spread  # numpy's own two forms: 2.5e-11 at most (tuned)
    bound = np.maximum(1e-12, 4.0 * spread)
    assert (worst <= bound).all(), (worst, spread)
    if case != "planar-tuned":
        assert (worst <= 1e-12).all(), worst


def test_planar_fused_step_equals_step(planar: Robot) -> None:
    geom = planar_geometry(planar)
    p = EKFParams.default(3, 2)
    qd, rd, kap = np.array(p.qd), np.array(p.rd), _kappa(p, planar)
    rng = np.random.default_rng(5)
    v, P = np.zeros(8), np.diag(qd)
    for q in np.vstack([np.zeros(3), rng.uniform(-3, 3, (20, 3))]):
        w = rng.normal(size=2) * TS
        _, J, H = planar.kinematics(q)
        a = ekf_step(v, P, J, np.ascontiguousarray(H), w, qd, rd, kap)
        b = ekf_step_planar(q, w, v, P, qd, rd, kap, geom)
        assert _rel(a[0], b[0]) <= 1e-13 and _rel(a[1], b[1]) <= 1e-13
        v, P = a[0], a[1]


def test_planar_step_into_buffers_equals_planar_step_bit_for_bit(planar: Robot) -> None:
    # the EKF object's step (state in (2, N, N) buffers, scratch in ctx) is ekf_step_planar's
    geom = planar_geometry(planar)
    p = EKFParams.default(3, 2)
    qd, rd, kap = np.array(p.qd), np.array(p.rd), _kappa(p, planar)
    ctx = planar_step_context(qd, rd, kap, TS, geom)
    rng = np.random.default_rng(6)
    v, P = np.zeros(8), np.diag(qd)
    state = np.zeros((2, 8, 8))
    state[1] = P
    for q in np.vstack([np.zeros(3), rng.uniform(-3, 3, (20, 3))]):
        ydot = rng.normal(size=2)
        out = np.full((2, 8, 8), np.nan)
        ok = ekf_step_planar_into(q, ydot, state, out, ctx)
        v, P, k, ok_ref = ekf_step_planar(q, ydot * TS, v, P, qd, rd, kap, geom)
        assert ok == ok_ref
        assert np.array_equal(out[0, 0], v) and np.array_equal(out[1], P)
        assert np.array_equal(out[0, 1, :3], v[:3] * (1.0 / TS)) and out[0, 2, 0] == k
        state = out


def test_compiled_filter_rebuilds_its_buffer_after_continue_and_pickle(planar: Robot) -> None:
    import pickle

    q = np.array([0.3, 0.5, 0.4])
    u = np.array([-0.2, 0.1])
    a = make_allocator("ekf", planar, backend="numba")
    b = make_allocator("ekf", planar, backend="numba")
    e = make_allocator("ekf", planar, backend="numpy")
    for f in (a, b, e):
        f.reset(q)
    for _ in range(5):
        a.step(q, u)
        b.step(q, u)
    c = pickle.loads(pickle.dumps(a))
    # another state than the buffer's: the next step must start from it
    v, P = 0.5 * b.state, 2.0 * b.covariance
    none = {"covariances": np.empty((0, 8, 8)), "kappas": np.empty(0)}
    b.continue_from(v, P, **none)
    e.continue_from(v, P, **none)
    for _ in range(5):
        ra, rb, rc, re = a.step(q, u), b.step(q, u), c.step(q, u), e.step(q, u)
        assert np.array_equal(ra, rc)
        assert _rel(rb, re) <= 1e-12
    assert np.array_equal(a.covariance, c.covariance)
    assert _rel(b.covariance, e.covariance) <= 1e-12


@pytest.mark.parametrize("rname", ["planar", pytest.param("panda", marks=pytest.mark.slow)])
def test_batch_200_steps_against_batch_ekf(rname: str, request: pytest.FixtureRequest) -> None:
    robot: Robot = request.getfixturevalue(rname)
    n, m = robot.n, robot.m
    rng = np.random.default_rng(11)
    B = 12
    params = [EKFParams.tied(*(10.0 ** rng.uniform(-7, -3, 3)), *(10.0 ** rng.uniform(-9, -2, 3)),
                             n=n, m=m, kappa=bool(i % 3)) for i in range(B)]
    q0 = np.zeros(n) if rname == "planar" else np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8])
    Q = np.tile(q0, (B, 1)) + 0.05 * rng.normal(size=(B, n))
    Q[0] = 0.0  # one row exactly at the singularity
    U = rng.normal(size=(B, m))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    ref = BatchEKF(robot, TS, params, eigenvalues_every_step=False)
    ref.reset(Q)
    V = np.zeros((B, 2 * n + m))
    P = np.stack([np.diag(np.array(p.p0_diagonal)) for p in params])
    QD = np.array([p.qd for p in params])
    RD = np.array([p.rd for p in params])
    KA = np.array([_kappa(p, robot) for p in params])
    worst_v = worst_p = 0.0
    for _ in range(STEPS):
        kin = robot.kinematics_batch(Q)
        V, P, kap, ok = ekf_batch(V, P, kin[1], kin[2], U * TS, QD, RD, KA)
        assert ok.all()
        Qdot = ref.step(Q, U, kin)
        worst_v = max(worst_v, max(_rel(V[b], ref.state[b]) for b in range(B)))
        Pr = ref.covariance
        worst_p = max(worst_p, max(float(np.abs(P[b] - Pr[b]).max() / np.abs(Pr[b]).max())
                                   for b in range(B)))
        Q = Q + TS * Qdot
    assert worst_v <= 1e-12 and worst_p <= 1e-12, (worst_v, worst_p)


def test_broken_filter_is_flagged(planar: Robot) -> None:
    p = EKFParams.default(3, 2)
    qd, rd, kap = np.array(p.qd), np.array(p.rd), _kappa(p, planar)
    _, J, H = planar.kinematics(np.zeros(3))
    P = -np.eye(8)  # not positive definite: P⁻ is not either
    v, P2, _, ok = ekf_step(np.zeros(8), P, J, np.ascontiguousarray(H), np.zeros(2), qd, rd, kap)
    assert not ok and np.isnan(v).all() and np.isnan(P2).all()
