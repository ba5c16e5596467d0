"""The joint-rate-limited QP allocator (qpsolvers + DAQP)."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from overact_pin.allocators import available_allocators, make_allocator
from overact_pin.exceptions import SolverError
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
