"""The compiled EKF step of :func:`.ekf.ekf_core` on :data:`LANES` independent filters at once.

The manoeuvre batch (:mod:`.maneuver`) steps many small filters (N = 2n + m = 8 on the planar
arm). One filter's step is a chain of 8 × 8 products, two Cholesky factorisations and
substitutions, too short for the compiler to vectorise (its loops run 8 times and depend on
each other). Here the filters of :data:`LANES` manoeuvres are stored side by side along a last
"lane" axis: every arithmetic statement of :func:`.ekf.ekf_core` becomes a loop over the
lanes, which the compiler turns into vector instructions (a constant trip count, contiguous,
independent), and the latency chains of the factorisations overlap across the lanes.

Each lane performs **exactly** the floating-point operations of :func:`.ekf.ekf_core` in the
same order (IEEE arithmetic, no fast-math, no reassociation; the κ power stays a scalar
``**`` per lane), so a lane's numbers equal the single filter's bit for bit (tested, and by the
replay test of the manoeuvre kernel). A lane whose S or P⁻ is not positive definite gets
``ok = False`` and NaN state and covariance, as :func:`.ekf.ekf_core`; the other lanes are not
affected (its NaNs stay in its lane).

m ≤ 3 (κ's determinant by the closed forms of :func:`._linalg.det_small`). Layouts (float64,
C-contiguous, lane axis last, L = :data:`LANES`): ``V`` (N, L), ``P``
(N, N, L), ``J`` (m, n, L), ``H`` (m, n, n, L), ``w`` (m, L), ``qd``, ``rd`` (N, L),
``kappa`` (3, L), work arrays from :func:`lane_work`. ``V`` and ``P`` are updated in place
(the step reads the previous posterior only in its prediction).

Example
-------
>>> import numpy as np
>>> from overact_pin.kernels.ekf_lanes import LANES, ekf_lanes, lane_work
>>> n, m = 3, 2
>>> N = 2 * n + m
>>> V, P = np.zeros((N, LANES)), np.zeros((N, N, LANES))
>>> for i in range(N):
...     P[i, i] = 1e-3
>>> J = np.zeros((m, n, LANES)); J[0, 0] = J[1, 1] = 1.0
>>> H = np.zeros((m, n, n, LANES))
>>> w = np.full((m, LANES), 1e-3)
>>> qd, rd = np.full((N, LANES), 1e-4), np.full((N, LANES), 1e-3)
>>> kappa = np.zeros((3, LANES))
>>> W, X, T = lane_work(N)
>>> kap, ok = np.empty(LANES), np.empty(LANES, dtype=np.bool_)
>>> ekf_lanes(n, m, V, P, J, H, w, qd, rd, kappa, W, X, T, kap, ok)
>>> bool(ok.all()), bool(np.all(P == P.transpose(1, 0, 2)))
(True, True)
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np

from .ekf import A1, A2, A3

#: Filters stepped together: two 256-bit vectors of float64 per statement (8 also leaves the
#: work arrays of an N = 8 filter in the first-level cache).
LANES = 8

# planes of the work array W (5, N, N, L)
_PM, _U, _KT, _F, _LC = 0, 1, 2, 3, 4
# S shares the plane of L (S is dead once factored, L is formed after)
_S = _LC
# planes of T (10, N, L): e, v1, √Rd, K e; then per-lane scalars (row 0 of planes 4–8) and
# J Jᵀ (m² ≤ N entries in column 0 of plane 9)
_E, _V1, _SQ, _ACC = 0, 1, 2, 3
_TS, _TQ, _TT, _TD, _TC, _JJ = 4, 5, 6, 7, 8, 9


@nb.njit(cache=True, error_model="numpy")
def lane_work(N: int) -> Any:  # pragma: no cover - jit
    """Work arrays ``(W (5, N, N, L), X (2N, N, L), T (10, N, L))`` of :func:`ekf_lanes`."""
    return (np.empty((5, N, N, LANES)), np.empty((2 * N, N, LANES)),
            np.empty((10, N, LANES)))


@nb.njit(cache=True, error_model="numpy")
def chol_lanes(W: Any, a: int, f: int, k: int, T: Any, ok: Any) -> None:  # pragma: no cover
    """``W[f]`` = lower Cholesky factor of ``W[a]`` (k, k) per lane; ``ok[l] &= PD``.

    The operations of :func:`._linalg.cholesky_lower` in the same order; a lane that is not
    positive definite goes on with NaN/inf (its result is discarded by the caller).
    """
    d = T[_TC, 0]
    for j in range(k):
        for lane in range(LANES):
            d[lane] = W[a, j, j, lane]
        for p in range(j):
            for lane in range(LANES):
                d[lane] -= W[f, j, p, lane] * W[f, j, p, lane]
        for lane in range(LANES):
            if not d[lane] > 0.0:  # also catches NaN
                ok[lane] = False
        for lane in range(LANES):
            d[lane] = math.sqrt(d[lane])
            W[f, j, j, lane] = d[lane]
        for i in range(j + 1, k):
            for lane in range(LANES):
                W[f, i, j, lane] = W[a, i, j, lane]
            for p in range(j):
                for lane in range(LANES):
                    W[f, i, j, lane] -= W[f, i, p, lane] * W[f, j, p, lane]
            for lane in range(LANES):
                W[f, i, j, lane] = W[f, i, j, lane] / d[lane]
        for i in range(j):
            for lane in range(LANES):
                W[f, i, j, lane] = 0.0


@nb.njit(cache=True, error_model="numpy")
def _solve_lanes(W: Any, f: int, b: int, k: int, T: Any) -> None:  # pragma: no cover - jit
    """``W[b] ← A⁻¹ W[b]`` per lane, A = F Fᵀ (:func:`._linalg.cholesky_solve`'s operations)."""
    d = T[_TC, 0]
    for i in range(k):
        for p in range(i):
            for c in range(k):
                for lane in range(LANES):
                    W[b, i, c, lane] -= W[f, i, p, lane] * W[b, p, c, lane]
        for lane in range(LANES):
            d[lane] = 1.0 / W[f, i, i, lane]
        for c in range(k):
            for lane in range(LANES):
                W[b, i, c, lane] *= d[lane]
    for i in range(k - 1, -1, -1):
        for p in range(i + 1, k):
            for c in range(k):
                for lane in range(LANES):
                    W[b, i, c, lane] -= W[f, p, i, lane] * W[b, p, c, lane]
        for lane in range(LANES):
            d[lane] = 1.0 / W[f, i, i, lane]
        for c in range(k):
            for lane in range(LANES):
                W[b, i, c, lane] *= d[lane]


@nb.njit(cache=True, error_model="numpy")
def ekf_lanes(n: int, m: int, V: Any, P: Any, J: Any, H: Any, w: Any, qd: Any, rd: Any,
              kappa: Any, W: Any, X: Any, T: Any, kap: Any,
              ok: Any) -> None:  # pragma: no cover - jit
    """One EKF step of every lane, in place on ``V``, ``P``; κ into ``kap``, verdicts into ``ok``.

    ``W``, ``X``, ``T`` from :func:`lane_work` (any content). Layouts in the module docstring.
    """
    N = 2 * n + m
    for lane in range(LANES):
        ok[lane] = True
    # prediction: v⁻ = a∘v + [0; 0; ½ w] (in V), P⁻ = (a aᵀ)∘P + diag(Qd)
    for i in range(N):
        ai = A1 if i < n else (A2 if i < 2 * n else A3)
        for lane in range(LANES):
            V[i, lane] = ai * V[i, lane]
        for j in range(N):
            b = ai * (A1 if j < n else (A2 if j < 2 * n else A3))
            for lane in range(LANES):
                W[_PM, i, j, lane] = b * P[i, j, lane]
        for lane in range(LANES):
            W[_PM, i, i, lane] += qd[i, lane]
    for r in range(m):
        for lane in range(LANES):
            V[2 * n + r, lane] += 0.5 * w[r, lane]
    for k in range(n):
        for lane in range(LANES):
            T[_V1, k, lane] = V[k, lane]
    # κ (eq 9): det(J Jᵀ) per lane, in a scalar loop (the power is not vectorised)
    # m ≤ 3: the m² ≤ N entries of J Jᵀ in column 0 of T[_JJ]
    for lane in range(LANES):
        for a in range(m):
            for b in range(m):
                s = 0.0
                for k in range(n):
                    s += J[a, k, lane] * J[b, k, lane]
                T[_JJ, a * m + b, 0] = s
        M = T[_JJ]
        if m == 1:
            det = M[0, 0]
        elif m == 2:  # det_small's closed forms, same operations
            det = M[0, 0] * M[3, 0] - M[1, 0] * M[2, 0]
        else:
            det = (M[0, 0] * (M[4, 0] * M[8, 0] - M[5, 0] * M[7, 0])
                   - M[1, 0] * (M[3, 0] * M[8, 0] - M[5, 0] * M[6, 0])
                   + M[2, 0] * (M[3, 0] * M[7, 0] - M[4, 0] * M[6, 0]))
        kap[lane] = kappa[2, lane] * (1.0 + kappa[0, lane] * det) ** (-kappa[1, lane])
    # innovation e = z − h(v⁻) (T[_E]; per-lane sums s, quad, t, diag of ekf_core)
    s_ = T[_TS, 0]
    q_ = T[_TQ, 0]
    t_ = T[_TT, 0]
    d_ = T[_TD, 0]
    for r in range(m):
        for lane in range(LANES):
            s_[lane] = 0.0
        for k in range(n):
            for lane in range(LANES):
                s_[lane] -= J[r, k, lane] * V[k, lane]
        for k in range(n):
            for lane in range(LANES):
                s_[lane] -= 0.5 * H[r, k, k, lane] * V[n + k, lane]
        for lane in range(LANES):
            s_[lane] += V[2 * n + r, lane]
            q_[lane] = 0.0
        for j in range(n):
            for lane in range(LANES):
                t_[lane] = 0.0
            for k in range(n):
                for lane in range(LANES):
                    t_[lane] += H[r, j, k, lane] * T[_V1, k, lane]
            for lane in range(LANES):
                q_[lane] += t_[lane] * T[_V1, j, lane]
        for lane in range(LANES):
            d_[lane] = 0.0
        for k in range(n):
            for lane in range(LANES):
                d_[lane] += H[r, k, k, lane] * (T[_V1, k, lane] * T[_V1, k, lane])
        for lane in range(LANES):
            T[_E, r, lane] = -s_[lane] + 0.5 * (q_[lane] - d_[lane])
    for k in range(n):
        for lane in range(LANES):
            v1 = T[_V1, k, lane]
            T[_E, m + k, lane] = -(-2.0 * v1 * V[k, lane] + V[n + k, lane]) - v1 * v1
            T[_E, m + n + k, lane] = -V[k, lane] + kap[lane]
    # U = C P⁻
    for r in range(m):
        for c in range(N):
            for lane in range(LANES):
                W[_U, r, c, lane] = 0.0
            for k in range(n):
                for lane in range(LANES):
                    W[_U, r, c, lane] -= J[r, k, lane] * W[_PM, k, c, lane]
            for k in range(n):
                for lane in range(LANES):
                    W[_U, r, c, lane] -= (0.5 * H[r, k, k, lane]) * W[_PM, n + k, c, lane]
            for lane in range(LANES):
                W[_U, r, c, lane] = W[_U, r, c, lane] + W[_PM, 2 * n + r, c, lane]
    for k in range(n):
        for c in range(N):
            for lane in range(LANES):
                W[_U, m + k, c, lane] = (-2.0 * T[_V1, k, lane] * W[_PM, k, c, lane]
                                         + W[_PM, n + k, c, lane])
                W[_U, m + n + k, c, lane] = W[_PM, k, c, lane]
    # S = C Uᵀ + diag(Rd), lower triangle (the factorisation reads only that)
    for r in range(m):
        for j in range(r + 1):
            for lane in range(LANES):
                W[_S, r, j, lane] = 0.0
            for k in range(n):
                for lane in range(LANES):
                    W[_S, r, j, lane] -= J[r, k, lane] * W[_U, j, k, lane]
            for k in range(n):
                for lane in range(LANES):
                    W[_S, r, j, lane] -= (0.5 * H[r, k, k, lane]) * W[_U, j, n + k, lane]
            for lane in range(LANES):
                W[_S, r, j, lane] = W[_S, r, j, lane] + W[_U, j, 2 * n + r, lane]
    for k in range(n):
        for j in range(m + k + 1):
            for lane in range(LANES):
                W[_S, m + k, j, lane] = (-2.0 * T[_V1, k, lane] * W[_U, j, k, lane]
                                         + W[_U, j, n + k, lane])
        for j in range(m + n + k + 1):
            for lane in range(LANES):
                W[_S, m + n + k, j, lane] = W[_U, j, k, lane]
    for i in range(N):
        for lane in range(LANES):
            W[_S, i, i, lane] += rd[i, lane]
    # Kᵀ = S⁻¹ U (Cholesky), then F = chol(P⁻) in the same plane as S's factor
    chol_lanes(W, _S, _F, N, T, ok)
    for i in range(N):
        for j in range(N):
            for lane in range(LANES):
                W[_KT, i, j, lane] = W[_U, i, j, lane]
    _solve_lanes(W, _F, _KT, N, T)
    chol_lanes(W, _PM, _F, N, T, ok)
    # v = v⁻ + K e
    for j in range(N):
        for lane in range(LANES):
            T[_ACC, j, lane] = 0.0
    for r in range(N):
        for j in range(N):
            for lane in range(LANES):
                T[_ACC, j, lane] += T[_E, r, lane] * W[_KT, r, j, lane]
    for j in range(N):
        for lane in range(LANES):
            V[j, lane] += T[_ACC, j, lane]
    # L = I − K C = I − (Cᵀ Kᵀ)ᵀ
    for c in range(N):
        for k in range(n):
            for lane in range(LANES):
                s_[lane] = 0.0
                t_[lane] = 0.0
            for r in range(m):
                for lane in range(LANES):
                    s_[lane] -= J[r, k, lane] * W[_KT, r, c, lane]
                    t_[lane] -= 0.5 * H[r, k, k, lane] * W[_KT, r, c, lane]
            for lane in range(LANES):
                W[_LC, c, k, lane] = (1.0 if c == k else 0.0) - (
                    s_[lane] - 2.0 * T[_V1, k, lane] * W[_KT, m + k, c, lane]
                    + W[_KT, m + n + k, c, lane])
                W[_LC, c, n + k, lane] = ((1.0 if c == n + k else 0.0)
                                          - (t_[lane] + W[_KT, m + k, c, lane]))
        for r in range(m):
            for lane in range(LANES):
                W[_LC, c, 2 * n + r, lane] = (1.0 if c == 2 * n + r else 0.0) - W[_KT, r, c, lane]
    # Xᵀ (2N, N): [(L F)ᵀ; (K √Rd)ᵀ], (L F)[i, j] = Σ_{p ≥ j} L[i, p] F[p, j], p ascending
    for j in range(N):
        for lane in range(LANES):
            T[_SQ, j, lane] = math.sqrt(rd[j, lane])
    for i in range(N):
        for j in range(N):
            for lane in range(LANES):
                X[j, i, lane] = 0.0
            for p in range(j, N):
                for lane in range(LANES):
                    X[j, i, lane] += W[_LC, i, p, lane] * W[_F, p, j, lane]
            for lane in range(LANES):
                X[N + j, i, lane] = W[_KT, j, i, lane] * T[_SQ, j, lane]
    # P = X Xᵀ, lower triangle (p ascending), mirrored
    for i in range(N):
        for j in range(i + 1):
            for lane in range(LANES):
                P[i, j, lane] = 0.0
            for p in range(2 * N):
                for lane in range(LANES):
                    P[i, j, lane] += X[p, i, lane] * X[p, j, lane]
        for j in range(i):
            for lane in range(LANES):
                P[j, i, lane] = P[i, j, lane]
    for lane in range(LANES):
        if not ok[lane]:
            for i in range(N):
                V[i, lane] = math.nan
                for j in range(N):
                    P[i, j, lane] = math.nan
