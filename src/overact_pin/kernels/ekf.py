"""Compiled EKF allocator step (spec §2, paper eqs 7–9): one filter, a batch, and the planar arm.

The same equations as :func:`overact_pin.allocators.ekf.ekf_update`, arranged for plain loops:

- A and Q diagonal: ``v⁻ = a∘v + [0; 0; ½ w]``, ``P⁻ = (a aᵀ)∘P + diag(Qd)``;
- C = [[−J, −½H_d, I], [−2 diag(v1⁻), I, 0], [I, 0, 0]] is never formed: products with C and Cᵀ
  use its block structure (``U = C P⁻``, ``S = C Uᵀ + diag(Rd)``, ``L = I − K C``);
- κ = on·(1 + g det(J Jᵀ))^(−e) with the same closed-form determinant for m ≤ 3;
- ``Kᵀ = S⁻¹ U`` by Cholesky (the numpy batch uses LU, the numpy single filter Cholesky);
- Joseph form in factored form ``P = X Xᵀ``, X = [(I − K C) F, K diag(√Rd)], P⁻ = F Fᵀ, with
  only the lower triangle computed and mirrored (exactly symmetric).

A filter whose S or P⁻ is not positive definite gets ``ok = False`` and NaN state and
covariance (the numpy batch's "broken row", flagged by its monitor).

Argument layouts (float64, C-contiguous): ``v`` (N,), ``P`` (N, N), ``J`` (m, n), ``H``
(m, n, n), ``w = ẏ_d Ts`` (m,) [m], ``qd``, ``rd`` (N,), ``kappa = (g, e, on)`` (3,), with
N = 2n + m; the batch takes a leading row axis (B, ...) on every one of them.

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot
>>> from overact_pin.allocators import EKFParams
>>> from overact_pin.kernels.ekf import ekf_step
>>> robot = Robot.planar_3r()
>>> p = EKFParams.default(3, 2)
>>> qd, rd = np.array(p.qd), np.array(p.rd)
>>> _, J, H = robot.kinematics(np.zeros(3))
>>> v, P, kap, ok = ekf_step(np.zeros(8), np.diag(qd), J, np.ascontiguousarray(H),
...                          np.array([-0.01, 0.0]), qd, rd, np.array([1000.0, 5.0, 1.0]))
>>> bool(ok), float(kap)
(True, 1.0)
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np

from ._linalg import cholesky_lower, cholesky_solve, det_small
from .planar import planar_row
from .threads import run_in_threads, thread_count

A1, A2, A3 = 2.0 / 3.0, 4.0 / 9.0, 0.5  # diagonal blocks of A (spec §2, eq 7)


@nb.njit(cache=True, error_model="numpy")
def _c_left(J: Any, Hd: Any, v1: Any, A: Any, out: Any) -> None:  # pragma: no cover - jit
    """Out = C A for A (N, K), C of the current step (structure only, see the module)."""
    m, n = J.shape
    K = A.shape[1]
    # loops ordered so that the innermost one updates independent entries (no dependency
    # chain); every entry still sums its terms in the order of the formula
    for r in range(m):
        for c in range(K):
            out[r, c] = 0.0
        for k in range(n):
            f = J[r, k]
            for c in range(K):
                out[r, c] -= f * A[k, c]
        for k in range(n):
            h = 0.5 * Hd[r, k]
            for c in range(K):
                out[r, c] -= h * A[n + k, c]
        for c in range(K):
            out[r, c] = out[r, c] + A[2 * n + r, c]
    for k in range(n):
        for c in range(K):
            out[m + k, c] = -2.0 * v1[k] * A[k, c] + A[n + k, c]
            out[m + n + k, c] = A[k, c]


@nb.njit(cache=True, error_model="numpy")
def _ct_left(J: Any, Hd: Any, v1: Any, A: Any, out: Any) -> None:  # pragma: no cover - jit
    """Out = Cᵀ A for A (N, K)."""
    m, n = J.shape
    K = A.shape[1]
    for c in range(K):
        for k in range(n):
            s = 0.0
            t = 0.0
            for r in range(m):
                s -= J[r, k] * A[r, c]
                t -= 0.5 * Hd[r, k] * A[r, c]
            out[k, c] = s - 2.0 * v1[k] * A[m + k, c] + A[m + n + k, c]
            out[n + k, c] = t + A[m + k, c]
        for r in range(m):
            out[2 * n + r, c] = A[r, c]


@nb.njit(cache=True, error_model="numpy")
def ekf_core(v: Any, P: Any, J: Any, H: Any, w: Any, qd: Any, rd: Any, kappa: Any,
             v_out: Any, P_out: Any, W: Any, X: Any, wv: Any) -> Any:  # pragma: no cover - jit
    """One EKF step into ``v_out`` (N,), ``P_out`` (N, N); returns ``(κ, ok)``.

    ``W`` (8, N, N), ``X`` (2N, N) and ``wv`` (4, N) are work arrays (any content; see
    :func:`work_arrays`): the step allocates nothing. ``v_out``/``P_out`` may not alias
    ``v``/``P``.
    """
    m, n = J.shape
    N = 2 * n + m
    Pm, U, S, Kt, F, L, Ut = W[0], W[1], W[2], W[3], W[4], W[5], W[6]
    Hd = W[7, :m, :n]
    JJ = Ut[:m, :m]  # free until Uᵀ is formed
    e = wv[0]
    v1 = wv[1, :n]  # the prior's v1 (vm becomes the posterior below)
    sqrt_rd = wv[2]
    vm = v_out  # the prior is built in v_out, the posterior added to it
    for i in range(N):
        ai = A1 if i < n else (A2 if i < 2 * n else A3)
        vm[i] = ai * v[i]
        for j in range(N):
            aj = A1 if j < n else (A2 if j < 2 * n else A3)
            Pm[i, j] = (ai * aj) * P[i, j]
        Pm[i, i] += qd[i]
    for r in range(m):
        vm[2 * n + r] += 0.5 * w[r]
    for k in range(n):
        v1[k] = vm[k]
    for r in range(m):
        for k in range(n):
            Hd[r, k] = H[r, k, k]
    # κ (eq 9)
    for a in range(m):
        for b in range(m):
            s = 0.0
            for k in range(n):
                s += J[a, k] * J[b, k]
            JJ[a, b] = s
    kap = kappa[2] * (1.0 + kappa[0] * det_small(JJ, F)) ** (-kappa[1])
    # innovation e = z − h(v⁻) = [½ (v1ᵀ H_r v1 − H_d,r v1∘v1); −v1∘v1; κ 1] − C v⁻
    for r in range(m):
        s = 0.0
        for k in range(n):
            s -= J[r, k] * vm[k]
        for k in range(n):
            s -= 0.5 * Hd[r, k] * vm[n + k]
        s += vm[2 * n + r]
        quad = 0.0
        for j in range(n):
            t = 0.0
            for k in range(n):
                t += H[r, j, k] * v1[k]
            quad += t * v1[j]
        diag = 0.0
        for k in range(n):
            diag += Hd[r, k] * (v1[k] * v1[k])
        e[r] = -s + 0.5 * (quad - diag)
    for k in range(n):
        sq = v1[k] * v1[k]
        e[m + k] = -(-2.0 * v1[k] * vm[k] + vm[n + k]) - sq
        e[m + n + k] = -vm[k] + kap
    # gain: S Kᵀ = U, U = C P⁻, S = C P⁻ Cᵀ + R = C Uᵀ + R
    _c_left(J, Hd, v1, Pm, U)
    for i in range(N):
        for j in range(N):
            Ut[i, j] = U[j, i]
    _c_left(J, Hd, v1, Ut, S)
    for i in range(N):
        S[i, i] += rd[i]
    ok_s = cholesky_lower(S, F)
    if ok_s:
        for i in range(N):
            for j in range(N):
                Kt[i, j] = U[i, j]
        cholesky_solve(F, Kt)
    ok_p = cholesky_lower(Pm, F)
    if not (ok_s and ok_p):
        for i in range(N):
            v_out[i] = math.nan
            for j in range(N):
                P_out[i, j] = math.nan
        return kap, False
    # v = v⁻ + K e (Kᵀ rows: v_j += Σ_r e_r Kᵀ[r, j])
    acc = wv[3]
    for j in range(N):
        acc[j] = 0.0
    for r in range(N):
        er = e[r]
        for j in range(N):
            acc[j] += er * Kt[r, j]
    for j in range(N):
        vm[j] += acc[j]
    # L = I − K C = I − (Cᵀ Kᵀ)ᵀ
    _ct_left(J, Hd, v1, Kt, U)  # U = Cᵀ Kᵀ
    for i in range(N):
        for j in range(N):
            L[i, j] = (1.0 if i == j else 0.0) - U[j, i]
    # X = [L F, K √Rd]
    for j in range(N):
        sqrt_rd[j] = math.sqrt(rd[j])
    Xt = X  # stored transposed: Xt (2N, N) = Xᵀ
    for i in range(N):
        for j in range(N):
            acc[j] = 0.0
        for p in range(N):  # (L F)[i, j] = Σ_{p ≥ j} L[i, p] F[p, j], p ascending
            li = L[i, p]
            for j in range(p + 1):
                acc[j] += li * F[p, j]
        for j in range(N):
            Xt[j, i] = acc[j]
            Xt[N + j, i] = Kt[j, i] * sqrt_rd[j]
    # P = X Xᵀ, lower triangle (p ascending), mirrored
    for i in range(N):
        for j in range(i + 1):
            P_out[i, j] = 0.0
        for p in range(2 * N):
            xi = Xt[p, i]
            for j in range(i + 1):
                P_out[i, j] += xi * Xt[p, j]
        for j in range(i):
            P_out[j, i] = P_out[i, j]
    return kap, True


@nb.njit(cache=True, error_model="numpy")
def work_arrays(N: int) -> Any:  # pragma: no cover - jit
    """Work arrays ``(W (8, N, N), X (2N, N), wv (4, N))`` of :func:`ekf_core`."""
    return np.empty((8, N, N)), np.empty((2 * N, N)), np.empty((4, N))


@nb.njit(cache=True, error_model="numpy")
def ekf_step(v: Any, P: Any, J: Any, H: Any, w: Any, qd: Any, rd: Any,
             kappa: Any) -> Any:  # pragma: no cover - jit
    """One EKF step: ``(v (N,), P (N, N), κ, ok)`` (layouts in the module docstring)."""
    N = v.shape[0]
    v_out = np.empty(N)
    P_out = np.empty((N, N))
    W, X, wv = work_arrays(N)
    kap, ok = ekf_core(v, P, J, H, w, qd, rd, kappa, v_out, P_out, W, X, wv)
    return v_out, P_out, kap, ok


@nb.njit(cache=True, error_model="numpy", nogil=True)
def ekf_rows(r0: int, r1: int, V: Any, P: Any, J: Any, H: Any, W: Any, QD: Any, RD: Any,
             KAPPA: Any, V_out: Any, P_out: Any, kap: Any,
             ok: Any) -> None:  # pragma: no cover - jit
    """EKF steps of rows ``r0 … r1 − 1`` into the outputs (GIL released: threads may share)."""
    N = V.shape[1]
    Wb, Xb, wvb = work_arrays(N)
    for b in range(r0, r1):
        kb, okb = ekf_core(V[b], P[b], J[b], H[b], W[b], QD[b], RD[b], KAPPA[b], V_out[b],
                           P_out[b], Wb, Xb, wvb)
        kap[b] = kb
        ok[b] = okb


#: Rows per thread below which :func:`ekf_batch` stays in the calling thread (a thread hand-off
#: costs ≈ 50–100 µs, ≈ 10–30 rows of a 17-state filter).
THREAD_MIN_ROWS = 128


def ekf_batch(V: Any, P: Any, J: Any, H: Any, W: Any, QD: Any, RD: Any, KAPPA: Any, *,
              workers: int | None = None) -> Any:
    """B EKF steps: ``(V (B, N), P (B, N, N), κ (B,), ok (B,))`` (layouts in the module).

    Rows are split over ``workers`` threads (default: numba's thread count) when there are at
    least :data:`THREAD_MIN_ROWS` per thread; the numbers do not depend on the split.
    """
    B, N = V.shape
    out = (np.empty((B, N)), np.empty((B, N, N)), np.empty(B), np.empty(B, dtype=np.bool_))
    use = max(1, min(thread_count(workers), B // THREAD_MIN_ROWS))

    def run(bounds: tuple[int, int]) -> None:
        ekf_rows(bounds[0], bounds[1], V, P, J, H, W, QD, RD, KAPPA, *out)

    run_in_threads(run, B, use)
    return out


@nb.njit(cache=True, error_model="numpy")
def ekf_step_planar(q: Any, w: Any, v: Any, P: Any, qd: Any, rd: Any, kappa: Any,
                    geom: Any) -> Any:  # pragma: no cover - jit
    """Planar-arm kinematics at ``q`` (n,) and one EKF step, one call: ``(v, P, κ, ok)``.

    ``geom`` (n + 1, 3) from :func:`overact_pin.kernels.planar.planar_geometry`.
    """
    n = q.shape[0]
    y = np.empty(2)
    J = np.empty((2, n))
    H = np.empty((2, n, n))
    planar_row(q, geom, y, J, H)
    return ekf_step(v, P, J, H, w, qd, rd, kappa)
