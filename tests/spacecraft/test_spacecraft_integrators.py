"""The interval integrator: RK4's order, the solve_ivp path, bad names."""

from __future__ import annotations

import numpy as np
import pytest

from overact_pin.dopri import dopri5
from overact_pin.exceptions import InvalidInput, UnknownName
from overact_pin.spacecraft.integrators import (
    DEFAULT_ATOL,
    DEFAULT_RTOL,
    INTEGRATORS,
    integrate_interval,
)


def oscillator(t, z):
    return np.array([z[1], -4.0 * z[0]])


def exact(t):
    return np.array([np.cos(2 * t), -2 * np.sin(2 * t)])


def test_rk4_is_fourth_order():
    errs = [np.linalg.norm(integrate_interval(oscillator, np.array([1.0, 0.0]), 1.0,
                                              method="rk4", substeps=n)[0] - exact(1.0))
            for n in (8, 16)]
    assert 14.0 < errs[0] / errs[1] < 18.0


def test_default_is_the_packages_dopri5():
    """The default integrator is overact_pin.dopri.dopri5 over the interval, bit for bit, and
    meets its tolerance on the oscillator."""
    z0 = np.array([1.0, 0.0])
    z1, nfev = integrate_interval(oscillator, z0, 1.0)
    ref, ref_nfev = dopri5(oscillator, z0, 0.0, 1.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL)
    np.testing.assert_array_equal(z1, ref)
    assert nfev == ref_nfev
    np.testing.assert_allclose(z1, exact(1.0), atol=100 * DEFAULT_RTOL)
    tight, _ = integrate_interval(oscillator, z0, 1.0, rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(tight, exact(1.0), atol=1e-9)


@pytest.mark.parametrize("method", [m for m in INTEGRATORS if m not in ("rk4", "dopri5")])
def test_solve_ivp_methods(method):
    z1, nfev = integrate_interval(oscillator, np.array([1.0, 0.0]), 1.0, method=method,
                                  rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(z1, exact(1.0), atol=1e-6)
    assert nfev > 0


def test_bad_input():
    with pytest.raises(UnknownName, match="'euler'.*expected one of"):
        integrate_interval(oscillator, np.ones(2), 1.0, method="euler")
    with pytest.raises(InvalidInput, match="ts"):
        integrate_interval(oscillator, np.ones(2), 0.0)
    with pytest.raises(InvalidInput, match="substeps"):
        integrate_interval(oscillator, np.ones(2), 1.0, method="rk4", substeps=0)
    with pytest.raises(InvalidInput, match="rtol"):
        integrate_interval(oscillator, np.ones(2), 1.0, rtol=0.0)
