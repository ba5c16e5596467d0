"""The batched Cholesky factorisation against numpy's, row by row."""

from __future__ import annotations

import numpy as np
import pytest

from overact_pin.allocators import linalg
from overact_pin.allocators.linalg import cholesky_flags, cholesky_lower


def random_stack(rng: np.random.Generator, B: int, N: int) -> np.ndarray:
    """Symmetric matrices: SPD, indefinite, singular, NaN and badly conditioned rows mixed."""
    A = rng.standard_normal((B, N, N))
    M = A @ np.swapaxes(A, 1, 2)
    shift = rng.choice([-2.0, -0.5, 0.0, 0.5, 1e-3], size=B) * np.einsum("bii->b", M) / N
    M += shift[:, None, None] * np.eye(N)
    M[::7] = np.diag(np.r_[1.0, 1e-14 * np.ones(N - 1)])  # tiny but positive pivots
    M[3::11, 0, 0] = np.nan
    M[5::13, -1, 0] = M[5::13, 0, -1] = np.inf
    return M


def per_row(M: np.ndarray) -> np.ndarray:
    ok = np.zeros(M.shape[0], dtype=bool)
    for b in range(M.shape[0]):
        try:
            np.linalg.cholesky(M[b])
            ok[b] = True
        except np.linalg.LinAlgError:
            pass
    return ok


@pytest.mark.parametrize("N", [1, 2, 8, 17])
def test_flags_and_factors_match_numpy_row_by_row(N: int) -> None:
    rng = np.random.default_rng(N)
    M = random_stack(rng, 300, N)
    expected = per_row(M)
    assert 0 < expected.sum() < M.shape[0]  # both outcomes are exercised
    L, ok = cholesky_lower(M)
    np.testing.assert_array_equal(ok, expected & np.isfinite(M).all(axis=(1, 2)))
    np.testing.assert_array_equal(cholesky_flags(M), ok)
    good = ok.nonzero()[0]
    np.testing.assert_allclose(L[good], np.linalg.cholesky(M[good]), rtol=1e-10, atol=1e-12)
    assert np.isnan(L[~ok]).all()


def test_only_the_lower_triangle_is_read() -> None:
    M = np.array([[[4.0, 99.0], [2.0, 5.0]], [[1.0, -99.0], [0.0, 1.0]]])
    L, ok = cholesky_lower(M)
    assert ok.all()
    np.testing.assert_allclose(L[0], [[2.0, 0.0], [1.0, 2.0]])
    np.testing.assert_allclose(L[1], np.eye(2))


def test_all_positive_definite_uses_one_call_and_agrees() -> None:
    rng = np.random.default_rng(0)
    A = rng.standard_normal((50, 5, 5))
    M = A @ np.swapaxes(A, 1, 2) + np.eye(5)
    assert cholesky_flags(M).all()
    assert cholesky_lower(M)[1].all()


@pytest.mark.parametrize("budget", [0, 3, 1000])
def test_bisection_and_the_own_factorisation_agree_at_any_budget(monkeypatch, budget):
    rng = np.random.default_rng(budget)
    M = random_stack(rng, 257, 8)
    monkeypatch.setattr(linalg, "BISECT_BUDGET", budget)
    np.testing.assert_array_equal(cholesky_flags(M), per_row(M) & np.isfinite(M).all(axis=(1, 2)))
