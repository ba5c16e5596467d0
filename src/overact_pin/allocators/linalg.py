"""Small dense linear algebra of the allocators: batched Cholesky, small determinants, SPD solves.

The determinants and the SPD solve are shared by the single and batched allocators (so both
compute the same numbers): :func:`det_small` (closed forms for k ≤ 3 on arrays),
:func:`det_rows` (the same forms on nested lists, for single steps) and :func:`solve_spd`.

``numpy.linalg.cholesky`` factorises a stack (B, N, N) in one call but raises for the whole stack
when one matrix is not positive definite. The EKF's stability certificate
(:func:`~overact_pin.allocators.ekf.certify_covariances`) needs the per-row answer, so this
module holds a vectorised Cholesky–Banachiewicz factorisation over the batch (a Python loop over
the N ≤ 20 columns, numpy over the B rows).

Example
-------
>>> import numpy as np
>>> M = np.stack([np.eye(2), -np.eye(2), [[4.0, 2.0], [2.0, 5.0]]])
>>> cholesky_flags(M).tolist()
[True, False, True]
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import lapack

from .._validation import FloatArray

BoolArray = NDArray[np.bool_]

__all__ = ["BISECT_BUDGET", "cholesky_flags", "cholesky_lower", "det_rows", "det_small",
           "solve_spd"]


def cholesky_lower(M: FloatArray) -> tuple[FloatArray, BoolArray]:
    """Lower Cholesky factors of a stack of symmetric matrices and which rows succeeded.

    Reads only the lower triangle of each matrix (like LAPACK ``dpotrf`` with ``uplo="L"`` and
    ``numpy.linalg.cholesky``). A matrix is factorised when every pivot is positive and finite;
    the factor of a failed row is NaN.

    Parameters
    ----------
    M
        Symmetric matrices (B, N, N).

    Returns
    -------
    L, ok
        Lower-triangular factors (B, N, N) with ``L Lᵀ = M`` where ``ok``; ``ok`` (B,) bool.

    Examples
    --------
    >>> import numpy as np
    >>> L, ok = cholesky_lower(np.array([[[4.0, 2.0], [2.0, 5.0]]]))
    >>> L[0].tolist(), ok.tolist()
    ([[2.0, 0.0], [1.0, 2.0]], [True])
    """
    M = np.asarray(M, dtype=float)
    B, N = M.shape[0], M.shape[-1]
    L = np.zeros_like(M)
    ok = np.ones(B, dtype=bool)
    with np.errstate(all="ignore"):
        for j in range(N):
            row = L[:, j, :j]  # (B, j)
            d = M[:, j, j] - np.einsum("bk,bk->b", row, row)
            ok &= d > 0.0  # False for NaN too
            ok &= np.isfinite(d)
            ljj = np.sqrt(np.where(ok, d, 1.0))
            L[:, j, j] = ljj
            if j + 1 < N:
                below = M[:, j + 1:, j] - np.einsum("bik,bk->bi", L[:, j + 1:, :j], row)
                L[:, j + 1:, j] = below / ljj[:, None]
    L[~ok] = np.nan
    return L, ok


#: Failed sub-stacks :func:`cholesky_flags` splits in two before it factorises the rest with
#: :func:`cholesky_lower` (bisection isolates a few failing rows in ~2 log2(B) LAPACK calls).
BISECT_BUDGET = 24


def cholesky_flags(M: FloatArray) -> BoolArray:
    """Per-row success (B,) of the Cholesky factorisation of a stack of symmetric matrices.

    One ``numpy.linalg.cholesky`` call when every row is positive definite (the common case).
    Otherwise the failing sub-stacks are bisected with further ``numpy.linalg.cholesky`` calls
    (the answer of LAPACK itself; few failing rows cost a few calls), and what is left after
    :data:`BISECT_BUDGET` splits is factorised by :func:`cholesky_lower`.

    Parameters
    ----------
    M
        Symmetric matrices (B, N, N); only the lower triangle is read.

    Returns
    -------
    numpy.ndarray
        (B,) bool: True where the matrix is finite and (numerically) positive definite.

    Examples
    --------
    >>> import numpy as np
    >>> cholesky_flags(np.stack([np.eye(3), np.diag([1.0, -1.0, 1.0])])).tolist()
    [True, False]
    """
    B = M.shape[0]
    finite = np.isfinite(M).all(axis=(-2, -1))  # LAPACK "factorises" an infinite diagonal
    ok = np.zeros(B, dtype=bool)
    pending = [(0, B)]
    rest: list[tuple[int, int]] = []
    splits = 0
    while pending:
        a, b = pending.pop()
        try:
            np.linalg.cholesky(M[a:b])
            ok[a:b] = True
            continue
        except np.linalg.LinAlgError:
            pass
        if b - a == 1:
            continue
        if splits >= BISECT_BUDGET:
            rest.append((a, b))
            continue
        splits += 1
        mid = (a + b) // 2
        pending += [(mid, b), (a, mid)]
    if rest:
        idx = np.concatenate([np.arange(a, b) for a, b in rest])
        ok[idx] = cholesky_lower(M[idx])[1]
    return ok & finite


def det_small(M: FloatArray) -> Any:
    """Return the determinants of (..., k, k) matrices, closed forms for k ≤ 3.

    Shared by the single and batched allocators, so both compute the same numbers.
    """
    k = M.shape[-1]
    if k == 1:
        return M[..., 0, 0]
    if k == 2:
        return M[..., 0, 0] * M[..., 1, 1] - M[..., 0, 1] * M[..., 1, 0]
    if k == 3:
        return (M[..., 0, 0] * (M[..., 1, 1] * M[..., 2, 2] - M[..., 1, 2] * M[..., 2, 1])
                - M[..., 0, 1] * (M[..., 1, 0] * M[..., 2, 2] - M[..., 1, 2] * M[..., 2, 0])
                + M[..., 0, 2] * (M[..., 1, 0] * M[..., 2, 1] - M[..., 1, 1] * M[..., 2, 0]))
    return np.linalg.det(M)


def det_rows(M: list[list[float]]) -> float:
    """Return the determinant of a small matrix given as nested lists (single-step paths).

    Python floats: the same closed forms, in the same order (hence the same numbers), as
    :func:`det_small` on arrays, at a fraction of the cost for one small matrix.
    """
    k = len(M)
    if k == 1:
        return M[0][0]
    if k == 2:
        return M[0][0] * M[1][1] - M[0][1] * M[1][0]
    if k == 3:
        return (M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1])
                - M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0])
                + M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]))
    return float(np.linalg.det(np.array(M)))


def solve_spd(M: FloatArray, b: FloatArray) -> FloatArray:
    """Solve ``M x = b`` for symmetric positive definite ``M`` (..., k, k), ``b`` (..., k).

    One system: Cholesky (LAPACK ``dposv``, ~1.5 µs); a stack: LU (``numpy.linalg.solve``,
    backward stable on SPD matrices; the two agree to round-off).
    """
    if M.ndim == 2:
        _, x, info = lapack.dposv(M, b)
        if info == 0:
            return cast(FloatArray, x)
        return cast(FloatArray, np.linalg.solve(M, b))  # not positive definite to round-off: LU
    return cast(FloatArray, np.linalg.solve(M, b[..., None])[..., 0])
