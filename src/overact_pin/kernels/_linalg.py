"""Small dense linear algebra for the compiled kernels (no allocation, no LAPACK call).

Plain loops: for the 2–17-dimensional matrices of the allocators they are faster than a LAPACK
call from inside a kernel and keep every kernel free of Python objects (``nogil``-safe).
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb


@nb.njit(cache=True, error_model="numpy")
def cholesky_lower(A: Any, F: Any) -> bool:  # pragma: no cover - jit
    """Lower Cholesky factor F of symmetric A (k, k) (reads the lower triangle); False if not PD.

    The strict upper triangle of F is set to 0. On failure F is incomplete.
    """
    k = A.shape[0]
    for j in range(k):
        d = A[j, j]
        for p in range(j):
            d -= F[j, p] * F[j, p]
        if not d > 0.0:  # also catches NaN
            return False
        d = math.sqrt(d)
        F[j, j] = d
        for i in range(j + 1, k):
            s = A[i, j]
            for p in range(j):
                s -= F[i, p] * F[j, p]
            F[i, j] = s / d
        for i in range(j):
            F[i, j] = 0.0
    return True


@nb.njit(cache=True, error_model="numpy")
def lu_solve_inplace(A: Any, b: Any) -> bool:  # pragma: no cover - jit
    """Solve A x = b (k, k), (k,) by LU with partial pivoting; A and b are overwritten (b = x).

    Returns False if a pivot is exactly 0 or not finite.
    """
    k = A.shape[0]
    for j in range(k):
        p = j
        best = abs(A[j, j])
        for i in range(j + 1, k):
            if abs(A[i, j]) > best:
                best = abs(A[i, j])
                p = i
        if not (best > 0.0 and best < math.inf):
            return False
        if p != j:
            for c in range(k):
                t = A[j, c]
                A[j, c] = A[p, c]
                A[p, c] = t
            t = b[j]
            b[j] = b[p]
            b[p] = t
        for i in range(j + 1, k):
            f = A[i, j] / A[j, j]
            A[i, j] = f
            for c in range(j + 1, k):
                A[i, c] -= f * A[j, c]
            b[i] -= f * b[j]
    for i in range(k - 1, -1, -1):
        s = b[i]
        for c in range(i + 1, k):
            s -= A[i, c] * b[c]
        b[i] = s / A[i, i]
    return True


@nb.njit(cache=True, error_model="numpy")
def det_small(M: Any, work: Any) -> float:  # pragma: no cover - jit
    """Return det M for M (k, k): the closed forms of ``allocators.base.det_small`` for k ≤ 3.

    Same operations in the same order (hence the same numbers) for k ≤ 3; for k > 3 an LU with
    partial pivoting in ``work`` (k, k) (round-off level agreement with ``numpy.linalg.det``).
    """
    k = M.shape[0]
    if k == 1:
        return M[0, 0]
    if k == 2:
        return M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
    if k == 3:
        return (M[0, 0] * (M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1])
                - M[0, 1] * (M[1, 0] * M[2, 2] - M[1, 2] * M[2, 0])
                + M[0, 2] * (M[1, 0] * M[2, 1] - M[1, 1] * M[2, 0]))
    for i in range(k):
        for j in range(k):
            work[i, j] = M[i, j]
    det = 1.0
    for j in range(k):
        p = j
        best = abs(work[j, j])
        for i in range(j + 1, k):
            if abs(work[i, j]) > best:
                best = abs(work[i, j])
                p = i
        if best == 0.0:
            return 0.0
        if p != j:
            det = -det
            for c in range(k):
                t = work[j, c]
                work[j, c] = work[p, c]
                work[p, c] = t
        det *= work[j, j]
        for i in range(j + 1, k):
            f = work[i, j] / work[j, j]
            for c in range(j + 1, k):
                work[i, c] -= f * work[j, c]
    return det
