"""Gradient projection on the manipulability (Yoshikawa): analytic gradient, null-space
motion, and the gain in manipulability over the pseudo-inverse."""

from __future__ import annotations

import numpy as np

from overact_pin.allocators import make_allocator
from overact_pin.allocators.gradient_projection import manipulability_gradient
from overact_pin.kinematic import simulate_kinematic


def test_gradient_matches_finite_differences(robots):
    """∂w/∂q_k = w tr((J Jᵀ)⁻¹ J (∂J/∂q_k)ᵀ) from the Hessian vs central differences of w
    (h = 1e-6: truncation ~1e-12, round-off ~1e-10 relative)."""
    rng = np.random.default_rng(4)
    h = 1e-6
    for _ in range(10):
        q = rng.uniform(-2, 2, robots.n)
        _, J, H = robots.kinematics(q)
        g = manipulability_gradient(J, H)
        fd = np.array([(robots.manipulability(q + h * e) - robots.manipulability(q - h * e))
                       / (2 * h) for e in np.eye(robots.n)])
        np.testing.assert_allclose(g, fd, rtol=1e-6, atol=1e-9)
        # the trace formula of the module docstring, computed directly
        M_inv = np.linalg.inv(J @ J.T)
        w = np.sqrt(np.linalg.det(J @ J.T))
        trace = np.array([w * np.trace(M_inv @ J @ H[:, :, k].T) for k in range(robots.n)])
        np.testing.assert_allclose(g, trace, rtol=1e-9, atol=1e-12)


def test_gradient_at_exact_singularity_is_finite_ascent(planar):
    """At w = 0 (stretched) the gradient is finite and a step along it increases w."""
    q = np.zeros(3)
    _, J, H = planar.kinematics(q)
    g = manipulability_gradient(J, H)
    assert np.isfinite(g).all() and np.linalg.norm(g) > 0.1
    assert planar.manipulability(q + 1e-3 * g) > planar.manipulability(q) + 1e-5
    # with two vanishing singular values the gradient is 0 (no ascent direction defined)
    assert np.array_equal(manipulability_gradient(np.zeros((2, 3)), np.zeros((2, 3, 3))),
                          np.zeros(3))


def test_null_space_motion_does_not_disturb_the_output(planar):
    q = np.array([0.3, 0.4, 1.6])
    gp = make_allocator("gradient_projection", planar, gain=5.0)
    pinv = make_allocator("pinv", planar)
    u = np.array([0.2, 0.1])
    a, b = gp.step(q, u), pinv.step(q, u)
    assert np.linalg.norm(a - b) > 0.01  # a real self-motion
    J = planar.jacobian(q)
    np.testing.assert_allclose(J @ a, u, atol=1e-12)
    np.testing.assert_allclose(make_allocator("gradient_projection", planar, gain=0.0)
                               .step(q, u), b, atol=1e-14)


def test_raises_manipulability_over_pinv(robots):
    """On the same commanded path (the output paths coincide to second order), from a start
    whose self-motion can improve w, the gradient projection ends with a higher manipulability
    than the pseudo-inverse and is never below it. The gain is per robot: w has units m^m."""
    robot = robots
    if robot.n == 3:
        q_start, u, gain, factor = np.array([-0.71, 0.36, -0.89]), [0.1, 0.05], 5.0, 1.15
    else:
        q_start = np.array([-1.06, 0.3, 0.27, -0.53, 0.3, 0.71, -0.44])
        u, gain, factor = [0.05, 0.05, -0.05], 50.0, 1.8
    runs = {name: simulate_kinematic(robot, make_allocator(name, robot, **kw), q_start,
                                     ydot_d_fn=np.array(u), duration=1.0)
            for name, kw in (("pinv", {}), ("gradient_projection", {"gain": gain}))}
    w = {name: np.array([robot.manipulability(q) for q in r.q]) for name, r in runs.items()}
    assert w["gradient_projection"][-1] > w["pinv"][-1] * factor
    assert np.all(w["gradient_projection"] >= w["pinv"] - 1e-9)
    np.testing.assert_allclose(runs["gradient_projection"].y, runs["pinv"].y, atol=3e-3)
