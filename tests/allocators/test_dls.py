"""Damped least squares (paper eq 6): constant and Nakamura–Hanafusa damping."""

from __future__ import annotations

import numpy as np
import pytest

from overact_pin.allocators import make_allocator
from overact_pin.allocators.dls import damping_squared, dls_rates


def test_constant_damping_closed_form(planar, q0):
    lam = 0.05
    u = np.array([0.4, -0.3])
    qdot = make_allocator("dls", planar, damping=lam).step(q0, u)
    J = planar.jacobian(q0)
    np.testing.assert_allclose(qdot, J.T @ np.linalg.solve(J @ J.T + lam**2 * np.eye(2), u),
                               atol=1e-14)
    # it minimises ‖J q̇ − u‖² + λ²‖q̇‖²: the gradient vanishes
    grad = J.T @ (J @ qdot - u) + lam**2 * qdot
    np.testing.assert_allclose(grad, 0.0, atol=1e-14)


def test_bounded_rates_at_and_near_singularities(planar):
    """‖q̇‖ ≤ ‖ẏ_d‖ / (2λ) for any J (the damped inverse's gain is σ/(σ² + λ²))."""
    lam = 0.01
    dls = make_allocator("dls", planar, damping=lam)
    for q in (np.zeros(3), np.array([0.0, 1e-3, 1e-3]), np.array([0.3, np.pi, 0.0])):
        qdot = dls.step(q, np.array([-1.0, 0.5]))
        assert np.linalg.norm(qdot) <= np.linalg.norm([-1.0, 0.5]) / (2 * lam) + 1e-9


def test_nakamura_variant(planar, q0):
    """w ≥ w0: no damping (= pseudo-inverse); w = 0: the full damping λ²."""
    nh = make_allocator("dls", planar, variant="nakamura", damping=0.05, w0=0.05)
    u = np.array([0.4, -0.3])
    np.testing.assert_allclose(nh.step(q0, u), np.linalg.pinv(planar.jacobian(q0)) @ u,
                               atol=1e-12)  # w(q0) = 0.139 ≥ w0
    const = make_allocator("dls", planar, damping=0.05)
    np.testing.assert_allclose(nh.step(np.zeros(3), u), const.step(np.zeros(3), u), atol=1e-15)
    # in between: λ² = λ0² (1 − w/w0)²
    J = planar.jacobian(np.array([0.0, 0.05, 0.05]))
    w = np.sqrt(np.linalg.det(J @ J.T))
    assert 0 < w < 0.05
    assert damping_squared(J @ J.T, 0.05, True, 0.05) == pytest.approx(
        0.05**2 * (1 - w / 0.05) ** 2, rel=1e-12)


def test_mixed_variants_in_one_batch(planar):
    J = np.stack([planar.jacobian(np.zeros(3))] * 2)
    u = np.array([[0.0, 1.0]] * 2)
    out = dls_rates(J, u, np.array([0.1, 0.1]), np.array([False, True]), np.array([0.05, 1e-9]))
    # row 1: w = 0 < w0, full damping = row 0's
    np.testing.assert_allclose(out[0], out[1], atol=1e-15)
