"""Exact H-infinity norms against an independent bisection and slycot's known failure."""

from __future__ import annotations

import control
import numpy as np
import pytest
from _bisection import bisection_norm, random_stable

from overact_pin.exceptions import InvalidInput
from overact_pin.structured.norms import certified_norm, hinf_norm, sigma_max


@pytest.mark.parametrize("seed", range(6))
def test_matches_independent_bisection(seed):
    rng = np.random.default_rng(seed)
    n, m, p = rng.integers(1, 7), rng.integers(1, 4), rng.integers(1, 4)
    A, B, C, D = random_stable(rng, int(n), int(p), int(m), strictly_proper=bool(seed % 2))
    r = hinf_norm(A, B, C, D)
    assert r.value == pytest.approx(bisection_norm(A, B, C, D), rel=1e-8)
    assert r.value <= r.upper
    # the value is achieved at the reported frequency
    assert sigma_max(A, B, C, D, np.array([r.omega_peak]))[0] == pytest.approx(r.value,
                                                                               rel=1e-12)


def test_lightly_damped_peak():
    A = np.array([[0.0, 1.0], [-100.0, -0.02]])
    B, C, D = np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]]), np.zeros((1, 1))
    r = hinf_norm(A, B, C, D)
    assert r.value == pytest.approx(bisection_norm(A, B, C, D), rel=1e-8)
    assert r.omega_peak == pytest.approx(10.0, rel=1e-3)


def test_certified_norm_ignores_slycot_high_frequency_answer():
    # slycot's ab13dd returns the feedthrough 1.0 here (tol 1e-10); the norm is 1.23453
    sys = control.ss(control.tf([1, 205.2, 1053, 2649, 1800], [1, 201, 1.491e4, 1.108e5,
                                                                 1.845e5]))
    c = certified_norm(sys.A, sys.B, sys.C, sys.D)
    w = np.logspace(-3, 4, 200001)
    assert c.value == pytest.approx(np.abs(sys(1j * w)).max(), rel=1e-7)
    assert c.value == pytest.approx(bisection_norm(sys.A, sys.B, sys.C, sys.D), rel=1e-8)
    assert c.slycot < c.value - 0.2  # the known slycot failure is detected, not used


def test_unstable_is_refused():
    with pytest.raises(InvalidInput, match="not Hurwitz"):
        hinf_norm(np.array([[0.5]]), np.ones((1, 1)), np.ones((1, 1)), np.zeros((1, 1)))
