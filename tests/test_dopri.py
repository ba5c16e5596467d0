"""The Dormand–Prince 5(4) integrator against closed forms and against scipy's RK45."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from overact_pin.dopri import TABLEAU_A, TABLEAU_B, TABLEAU_C, TABLEAU_E, dopri5
from overact_pin.exceptions import SolverError

# (rhs, y0, t1, exact solution at t1)
PROBLEMS = {
    "decay": (lambda t, y: -2.0 * y, np.array([1.0, -3.0]), 1.5,
              lambda: np.array([1.0, -3.0]) * np.exp(-3.0)),
    "oscillator": (lambda t, y: np.array([y[1], -y[0]]), np.array([0.0, 1.0]), 2 * np.pi,
                   lambda: np.array([0.0, 1.0])),
    "logistic": (lambda t, y: y * (1 - y), np.array([0.1]), 5.0,
                 lambda: np.array([1 / (1 + 9 * np.exp(-5.0))])),
    "forced": (lambda t, y: np.array([np.cos(t) - y[0]]), np.array([0.0]), 3.0,
               lambda: np.array([0.5 * (np.cos(3.0) + np.sin(3.0) - np.exp(-3.0))])),
}


def test_tableau_is_consistent() -> None:
    # row sums of A equal the nodes; the weights sum to 1; the error weights sum to 0
    np.testing.assert_allclose(TABLEAU_A.sum(axis=1), TABLEAU_C, atol=1e-15)
    assert TABLEAU_B.sum() == pytest.approx(1.0, abs=1e-15)
    assert TABLEAU_E.sum() == pytest.approx(0.0, abs=1e-15)
    # 5th-order conditions Σ b_i c_i^k = 1/(k+1), k = 0..4
    for k in range(5):
        assert TABLEAU_B @ TABLEAU_C**k == pytest.approx(1 / (k + 1), abs=1e-14)
    # the embedded weights b̂ = b + e are of order 4: Σ b̂_i c_i^k = 1/(k+1), k = 0..3
    b_hat = np.append(TABLEAU_B, 0.0) + TABLEAU_E
    c7 = np.append(TABLEAU_C, 1.0)
    for k in range(4):
        assert b_hat @ c7**k == pytest.approx(1 / (k + 1), abs=1e-14)


@pytest.mark.parametrize("name", sorted(PROBLEMS))
def test_matches_the_closed_form(name: str) -> None:
    rhs, y0, t1, exact = PROBLEMS[name]
    y, nfev = dopri5(rhs, y0, 0.0, t1, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(y, exact(), rtol=0, atol=1e-8)
    assert nfev > 7


@pytest.mark.parametrize("name", sorted(PROBLEMS))
@pytest.mark.parametrize("tol", [(1e-4, 1e-7), (1e-10, 1e-12)])
def test_takes_the_steps_of_solve_ivp_rk45(name: str, tol: tuple[float, float]) -> None:
    rhs, y0, t1, _ = PROBLEMS[name]
    rtol, atol = tol
    y, nfev = dopri5(rhs, y0, 0.0, t1, rtol=rtol, atol=atol, first_step=t1)
    ref = solve_ivp(rhs, (0.0, t1), y0, method="RK45", rtol=rtol, atol=atol, first_step=t1)
    assert nfev == ref.nfev
    np.testing.assert_allclose(y, ref.y[:, -1], rtol=0, atol=1e-14)


def test_error_is_controlled_by_the_tolerance() -> None:
    rhs, y0, t1, exact = PROBLEMS["oscillator"]
    errs = [np.abs(dopri5(rhs, y0, 0.0, t1, rtol=r, atol=r * 1e-3)[0] - exact()).max()
            for r in (1e-4, 1e-6, 1e-8)]
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 1e-6


def test_divergence_raises() -> None:
    with pytest.raises(SolverError, match="diverged"):
        dopri5(lambda t, y: np.full_like(y, np.nan), np.zeros(2), 0.0, 0.01, rtol=1e-4,
               atol=1e-7)
    with pytest.raises(SolverError, match="step size fell below"):
        # a derivative that is noise: no step, however short, meets the tolerance
        rng = np.random.default_rng(0)
        dopri5(lambda t, y: 1e10 * rng.standard_normal(y.shape), np.zeros(1), 1.0, 2.0,
               rtol=1e-10, atol=1e-10)
