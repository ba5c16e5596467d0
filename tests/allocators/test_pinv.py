"""The pseudo-inverse baseline."""

from __future__ import annotations

import numpy as np

from overact_pin.allocators import make_allocator
from overact_pin.allocators.pinv import pinv_rates


def test_equals_numpy_pinv(robots):
    rng = np.random.default_rng(2)
    for _ in range(20):
        q = rng.uniform(-2, 2, robots.n)
        u = rng.normal(size=robots.m)
        qdot = make_allocator("pinv", robots).step(q, u)
        np.testing.assert_allclose(qdot, np.linalg.pinv(robots.jacobian(q)) @ u, atol=1e-10)


def test_minimum_norm(planar, q0):
    """J⁺ẏ has no null-space component: adding one keeps J q̇ but increases the norm."""
    qdot = make_allocator("pinv", planar).step(q0, np.array([0.3, -0.2]))
    J = planar.jacobian(q0)
    null = np.linalg.svd(J)[2][-1]
    assert abs(null @ qdot) < 1e-12
    np.testing.assert_allclose(J @ (qdot + 0.1 * null), J @ qdot, atol=1e-12)


def test_stuck_at_the_stretched_singularity_and_thrown_near_it(planar):
    """Exactly stretched, the inward command has no component in the range of J: no motion;
    at q = (0, 1e-3, 1e-3) the same command asks for huge rates (spec §2)."""
    pinv = make_allocator("pinv", planar)
    np.testing.assert_array_equal(pinv.step(np.zeros(3), np.array([-1.0, 0.0])), np.zeros(3))
    near = pinv.step(np.array([0.0, 1e-3, 1e-3]), np.array([-1.0, 0.0]))
    assert np.abs(near).max() > 1e3


def test_rcond_per_row_in_batch(planar):
    """A singular value between two rows' cut-offs is kept by one row and dropped by the other."""
    J = np.array([[[1.0, 0.0, 0.0], [0.0, 1e-6, 0.0]]] * 2)
    u = np.array([[0.0, 1.0]] * 2)
    out = pinv_rates(J, u, np.array([1e-8, 1e-4]))
    np.testing.assert_allclose(out[0], [0.0, 1e6, 0.0])
    np.testing.assert_array_equal(out[1], np.zeros(3))
