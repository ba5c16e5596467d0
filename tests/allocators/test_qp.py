"""The joint-rate-limited QP allocator (qpsolvers + DAQP)."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from overact_pin.allocators import available_allocators, make_allocator
from overact_pin.allocators.box_qp import kkt_residual
from overact_pin.exceptions import SolverError, UnknownName
from overact_pin.robot.limits import rate_bounds


def test_equals_dls_when_limits_inactive(planar, q0):
    rho = 1e-4
    qp = make_allocator("qp", planar, damping=rho)
    dls = make_allocator("dls", planar, damping=np.sqrt(rho))
    u = np.array([0.1, -0.05])
    np.testing.assert_allclose(qp.step(q0, u), dls.step(q0, u), atol=1e-9)
    assert qp.params.qdot_max == tuple(planar.velocity_limits)  # default from the robot


def test_never_exceeds_limits_and_degrades_gracefully(robots):
    """Infeasible commands (10 m/s with 0.5 rad/s limits) at 2000 configurations: every rate
    within its limit, and the result is the optimum of the bounded least-squares problem
    (checked against scipy's lsq_linear on [J; √ρ I] q̇ ≈ [ẏ_d; 0])."""
    robot = robots
    rng = np.random.default_rng(8)
    qmax = np.full(robot.n, 0.5)
    rho = 1e-4
    qp = make_allocator("qp", robot, qdot_max=tuple(qmax), damping=rho)
    lim = robot.q_limits  # configurations within the joint limits (and [-2, 2] rad)
    Q = rng.uniform(np.maximum(-2, lim[:, 0]), np.minimum(2, lim[:, 1]), size=(2000, robot.n))
    U = rng.normal(size=(2000, robot.m))
    U *= 10.0 / np.linalg.norm(U, axis=1, keepdims=True)
    batch = qp.batched(len(Q))
    kin = robot.kinematics_batch(Q)
    out = batch.step(Q, U, kin)
    assert np.all(np.abs(out) <= qmax)
    assert np.mean(np.isclose(np.abs(out), qmax).any(axis=1)) > 0.9  # really saturated
    for b in range(0, 2000, 100):
        J = kin[1][b]
        A = np.vstack([J, np.sqrt(rho) * np.eye(robot.n)])
        # the box: the rate limits and, over one Ts, the position limits (issue 10 item 4;
        # the Panda's limits are narrower than the sampled [-2, 2] rad on some joints)
        lo, hi = rate_bounds(robot.q_limits, qmax, Q[b], qp.ts)
        ref = lsq_linear(A, np.concatenate([U[b], np.zeros(robot.n)]), bounds=(lo, hi),
                         tol=1e-12).x
        cost = lambda x, J=J, b=b: np.sum((J @ x - U[b]) ** 2) + rho * np.sum(x**2)  # noqa: E731
        assert cost(out[b]) <= cost(ref) + 1e-9
        assert (J @ out[b]) @ U[b] > 0  # still moves towards the command


def test_single_step_respects_limits_along_a_run(planar, q0):
    qp = make_allocator("qp", planar, qdot_max=(1.0, 2.0, 0.5))
    q = q0.copy()
    for _ in range(100):
        qdot = qp.step(q, np.array([3.0, 1.0]))
        assert np.all(np.abs(qdot) <= [1.0, 2.0, 0.5])
        q = q + qp.ts * qdot


def test_missing_dependency_names_the_extra(planar, monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "daqp" else real(name, *a))
    with pytest.raises(SolverError, match=r"needs daqp, which is not installed: "
                                          r"pip install overact_pin\[qp\]"):
        make_allocator("qp", planar)
    assert "qp" in available_allocators()
    make_allocator("ekf", planar).step(np.zeros(3), np.zeros(2))  # the others still work


@pytest.mark.parametrize("qmax", [0.5, 3.0])
def test_batched_box_solver_agrees_with_daqp_row_by_row(robots, qmax):
    """The default batch (batched box-QP) against the reference batch (one DAQP call per row):
    within 1e-7 rad/s, at 600 configurations with commands up to 10 m/s (most rows with active
    rate or position bounds), and with a proven optimum (KKT residual at round-off)."""
    robot = robots
    rng = np.random.default_rng(11)
    lim = robot.q_limits
    Q = rng.uniform(np.maximum(-2, lim[:, 0]), np.minimum(2, lim[:, 1]), size=(600, robot.n))
    U = rng.normal(size=(600, robot.m)) * rng.uniform(0.01, 10.0, size=(600, 1))
    qp = make_allocator("qp", robot, qdot_max=(qmax,) * robot.n)
    kin = robot.kinematics_batch(Q)
    fast, ref = qp.batched(600), qp.batched(600, solver="daqp")
    assert fast.solver == "box" and ref.solver == "daqp"
    a, b = fast.step(Q, U, kin), ref.step(Q, U, kin)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-7)
    lo, hi = rate_bounds(robot.q_limits, np.full(robot.n, qmax), Q, qp.ts)
    assert np.all((a >= lo) & (a <= hi))
    active = np.isclose(a, lo, rtol=0, atol=1e-12) | np.isclose(a, hi, rtol=0, atol=1e-12)
    assert active.any(axis=1).mean() > 0.3
    J = kin[1]
    P = np.einsum("bki,bkj->bij", J, J) + qp.params.damping * np.eye(robot.n)
    c = -np.einsum("bki,bk->bi", J, U)
    assert np.all(kkt_residual(P, c, lo, hi, a) < 1e-10)


def test_reference_batch_is_the_single_step(planar, q0):
    """solver="daqp" is the single step row by row (to the round-off between the batched
    Jacobians and the single ones: DAQP stops on the same active set)."""
    rng = np.random.default_rng(5)
    Q = q0 + rng.normal(scale=0.3, size=(20, 3))
    U = rng.normal(scale=5.0, size=(20, 2))
    qp = make_allocator("qp", planar, qdot_max=(1.0, 1.0, 1.0))
    ref = qp.batched(20, solver="daqp").step(Q, U, planar.kinematics_batch(Q))
    single = np.array([qp.step(Q[b], U[b]) for b in range(20)])
    np.testing.assert_allclose(ref, single, rtol=0, atol=1e-9)


def test_unproven_rows_fall_back_to_daqp(planar, q0, monkeypatch):
    """A row the box solver does not prove optimal (here: no iteration allowed) is solved by
    DAQP: the batch then equals the reference batch exactly on those rows."""
    from overact_pin.allocators import box_qp
    from overact_pin.allocators import qp as qp_module

    rng = np.random.default_rng(6)
    Q = q0 + rng.normal(scale=0.3, size=(30, 3))
    U = rng.normal(size=(30, 2)) * np.geomspace(0.01, 10.0, 30)[:, None]
    qp = make_allocator("qp", planar, qdot_max=(1.0, 1.0, 1.0))
    kin = planar.kinematics_batch(Q)
    ref = qp.batched(30, solver="daqp").step(Q, U, kin)
    monkeypatch.setattr(qp_module, "solve_box_qp",
                        lambda *a, **k: box_qp.solve_box_qp(*a, max_iter=0))
    capped = qp.batched(30).step(Q, U, kin)
    saturated = np.isclose(np.abs(ref), 1.0).any(axis=1)
    assert saturated.any() and (~saturated).any()
    np.testing.assert_array_equal(capped[saturated], ref[saturated])
    np.testing.assert_allclose(capped, ref, atol=1e-7)


def test_unknown_batch_solver(planar):
    with pytest.raises(UnknownName, match=r"solver = 'osqp', expected one of \['box', 'daqp'\]"):
        make_allocator("qp", planar).batched(2, solver="osqp")


@pytest.mark.parametrize("solver", ["box", "daqp"])
def test_non_finite_command_raises_solver_error_in_both_batches(planar, q0, solver):
    Q = np.tile(q0, (3, 1))
    U = np.array([[0.1, 0.0], [np.nan, 0.0], [0.0, 0.1]])
    batch = make_allocator("qp", planar).batched(3, solver=solver)
    with pytest.raises(SolverError, match="no solution of the rate-limited QP"):
        batch.step(Q, U, planar.kinematics_batch(Q))
