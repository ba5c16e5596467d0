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

from ._linalg import det_small
from .planar import planar_row
from .threads import run_in_threads, thread_count

A1, A2, A3 = 2.0 / 3.0, 4.0 / 9.0, 0.5  # diagonal blocks of A (spec §2, eq 7)


# planes of the work array (12, N, N) of ekf_core (indexed directly: a view costs two atomic
# reference-count updates per step, as much as the 8 × 8 products it would hold)
_PM, _U, _S, _KT, _F, _FS, _HD, _JJ, _XL, _XK, _VEC, _ACC = range(12)
_L = _FS  # L = I − K C takes the plane of S's factor once the gain is solved
# rows of the _VEC plane
_E, _V1, _SQ = 0, 1, 2
_BLOCK = 4  # entries accumulated together (independent chains, each in a register)


@nb.njit(cache=True, error_model="numpy")
def _cholesky_pair(W: Any, k: int) -> bool:  # pragma: no cover - jit
    """Factor S (plane _S) into _FS and P⁻ (plane _PM) into _F; False if either is not PD.

    The operations of :func:`._linalg.cholesky_lower` on each matrix, their columns
    interleaved so that the two dependency chains (square root, divisions) overlap.
    """
    for j in range(k):
        for a, f in ((_S, _FS), (_PM, _F)):
            d = W[a, j, j]
            for p in range(j):
                d -= W[f, j, p] * W[f, j, p]
            if not d > 0.0:  # also catches NaN
                return False
            d = math.sqrt(d)
            W[f, j, j] = d
            for i in range(j + 1, k):
                s = W[a, i, j]
                for p in range(j):
                    s -= W[f, i, p] * W[f, j, p]
                W[f, i, j] = s / d
            for i in range(j):
                W[f, i, j] = 0.0
    return True


@nb.njit(cache=True, error_model="numpy")
def _solve_gain(W: Any, k: int) -> None:  # pragma: no cover - jit
    """Plane _KT ← S⁻¹ U (S = F_S F_Sᵀ, F_S in plane _FS): forward, then back substitution.

    Each entry subtracts its terms p ascending, then takes the product with 1 / F_ii;
    :data:`_BLOCK` entries of a row are accumulated together (in registers).
    """
    for i in range(k):
        d = 1.0 / W[_FS, i, i]
        c0 = 0
        while c0 + _BLOCK <= k:
            s0 = W[_U, i, c0]
            s1 = W[_U, i, c0 + 1]
            s2 = W[_U, i, c0 + 2]
            s3 = W[_U, i, c0 + 3]
            for p in range(i):
                f = W[_FS, i, p]
                s0 -= f * W[_KT, p, c0]
                s1 -= f * W[_KT, p, c0 + 1]
                s2 -= f * W[_KT, p, c0 + 2]
                s3 -= f * W[_KT, p, c0 + 3]
            W[_KT, i, c0] = s0 * d
            W[_KT, i, c0 + 1] = s1 * d
            W[_KT, i, c0 + 2] = s2 * d
            W[_KT, i, c0 + 3] = s3 * d
            c0 += _BLOCK
        for c in range(c0, k):
            s0 = W[_U, i, c]
            for p in range(i):
                s0 -= W[_FS, i, p] * W[_KT, p, c]
            W[_KT, i, c] = s0 * d
    for i in range(k - 1, -1, -1):
        d = 1.0 / W[_FS, i, i]
        c0 = 0
        while c0 + _BLOCK <= k:
            s0 = W[_KT, i, c0]
            s1 = W[_KT, i, c0 + 1]
            s2 = W[_KT, i, c0 + 2]
            s3 = W[_KT, i, c0 + 3]
            for p in range(i + 1, k):
                f = W[_FS, p, i]
                s0 -= f * W[_KT, p, c0]
                s1 -= f * W[_KT, p, c0 + 1]
                s2 -= f * W[_KT, p, c0 + 2]
                s3 -= f * W[_KT, p, c0 + 3]
            W[_KT, i, c0] = s0 * d
            W[_KT, i, c0 + 1] = s1 * d
            W[_KT, i, c0 + 2] = s2 * d
            W[_KT, i, c0 + 3] = s3 * d
            c0 += _BLOCK
        for c in range(c0, k):
            s0 = W[_KT, i, c]
            for p in range(i + 1, k):
                s0 -= W[_FS, p, i] * W[_KT, p, c]
            W[_KT, i, c] = s0 * d


@nb.njit(cache=True, error_model="numpy")
def _joseph(W: Any, P_out: Any, k: int) -> None:  # pragma: no cover - jit
    """P = X Xᵀ, X = [L F, K √Rd] (planes _L, _F, _KT; √Rd in row _SQ of _VEC).

    Xᵀ goes to planes _XL ((L F)ᵀ) and _XK ((K √Rd)ᵀ). Each entry sums its terms in ascending
    order from 0 (F[p, j] = 0 for p < j adds exact zeros to a block's first entries); the
    lower triangle is computed, in :data:`_BLOCK` columns at a time, and mirrored.
    """
    for i in range(k):
        j0 = 0
        while j0 + _BLOCK <= k:  # (L F)[i, j] = Σ_{p ≥ j} L[i, p] F[p, j]
            a0 = 0.0
            a1 = 0.0
            a2 = 0.0
            a3 = 0.0
            for p in range(j0, k):
                li = W[_L, i, p]
                a0 += li * W[_F, p, j0]
                a1 += li * W[_F, p, j0 + 1]
                a2 += li * W[_F, p, j0 + 2]
                a3 += li * W[_F, p, j0 + 3]
            W[_XL, j0, i] = a0
            W[_XL, j0 + 1, i] = a1
            W[_XL, j0 + 2, i] = a2
            W[_XL, j0 + 3, i] = a3
            j0 += _BLOCK
        for j in range(j0, k):
            a0 = 0.0
            for p in range(j, k):
                a0 += W[_L, i, p] * W[_F, p, j]
            W[_XL, j, i] = a0
        for j in range(k):
            W[_XK, j, i] = W[_KT, j, i] * W[_VEC, _SQ, j]
    for i in range(k):
        j0 = 0
        while j0 + _BLOCK <= i + 1:
            a0 = 0.0
            a1 = 0.0
            a2 = 0.0
            a3 = 0.0
            for x in (_XL, _XK):
                for p in range(k):
                    xi = W[x, p, i]
                    a0 += xi * W[x, p, j0]
                    a1 += xi * W[x, p, j0 + 1]
                    a2 += xi * W[x, p, j0 + 2]
                    a3 += xi * W[x, p, j0 + 3]
            P_out[i, j0] = a0
            P_out[i, j0 + 1] = a1
            P_out[i, j0 + 2] = a2
            P_out[i, j0 + 3] = a3
            j0 += _BLOCK
        for j in range(j0, i + 1):
            a0 = 0.0
            for x in (_XL, _XK):
                for p in range(k):
                    a0 += W[x, p, i] * W[x, p, j]
            P_out[i, j] = a0
        for j in range(i):
            P_out[j, i] = P_out[i, j]


@nb.njit(cache=True, error_model="numpy")
def ekf_core(v: Any, P: Any, J: Any, H: Any, w: Any, qd: Any, rd: Any, kappa: Any,
             v_out: Any, P_out: Any, W: Any) -> Any:  # pragma: no cover - jit
    """One EKF step into ``v_out`` (N,), ``P_out`` (N, N); returns ``(κ, ok)``.

    ``W`` (12, N, N) is the work array (any content; see :func:`work_arrays`): the step
    allocates nothing. ``v_out``, ``P_out`` may be ``v``, ``P`` (the step reads the previous
    posterior only in its prediction, element by element), for a step in place.
    """
    m, n = J.shape
    N = 2 * n + m
    # prediction: v⁻ = a∘v + [0; 0; ½ w] (built in v_out), P⁻ = (a aᵀ)∘P + diag(Qd)
    for i in range(N):
        ai = A1 if i < n else (A2 if i < 2 * n else A3)
        v_out[i] = ai * v[i]
        b = ai * A1
        for j in range(n):
            W[_PM, i, j] = b * P[i, j]
        b = ai * A2
        for j in range(n, 2 * n):
            W[_PM, i, j] = b * P[i, j]
        b = ai * A3
        for j in range(2 * n, N):
            W[_PM, i, j] = b * P[i, j]
        W[_PM, i, i] += qd[i]
    for r in range(m):
        v_out[2 * n + r] += 0.5 * w[r]
    for k in range(n):
        W[_VEC, _V1, k] = v_out[k]  # the prior's v1 (v_out becomes the posterior below)
    for r in range(m):
        for k in range(n):
            W[_HD, r, k] = H[r, k, k]
    # κ (eq 9)
    for a in range(m):
        for b in range(m):
            s = 0.0
            for k in range(n):
                s += J[a, k] * J[b, k]
            W[_JJ, a, b] = s
    kap = kappa[2] * (1.0 + kappa[0] * det_small(W[_JJ, :m, :m], W[_F])) ** (-kappa[1])
    # innovation e = z − h(v⁻) = [½ (v1ᵀ H_r v1 − H_d,r v1∘v1); −v1∘v1; κ 1] − C v⁻
    for r in range(m):
        s = 0.0
        for k in range(n):
            s -= J[r, k] * v_out[k]
        for k in range(n):
            s -= 0.5 * W[_HD, r, k] * v_out[n + k]
        s += v_out[2 * n + r]
        quad = 0.0
        for j in range(n):
            t = 0.0
            for k in range(n):
                t += H[r, j, k] * W[_VEC, _V1, k]
            quad += t * W[_VEC, _V1, j]
        diag = 0.0
        for k in range(n):
            diag += W[_HD, r, k] * (W[_VEC, _V1, k] * W[_VEC, _V1, k])
        W[_VEC, _E, r] = -s + 0.5 * (quad - diag)
    for k in range(n):
        v1k = W[_VEC, _V1, k]
        W[_VEC, _E, m + k] = -(-2.0 * v1k * v_out[k] + v_out[n + k]) - v1k * v1k
        W[_VEC, _E, m + n + k] = -v_out[k] + kap
    # gain: S Kᵀ = U, U = C P⁻, S = C P⁻ Cᵀ + R = C Uᵀ + R
    for r in range(m):
        for c in range(N):
            s = 0.0
            for k in range(n):
                s -= J[r, k] * W[_PM, k, c]
            for k in range(n):
                s -= (0.5 * W[_HD, r, k]) * W[_PM, n + k, c]
            W[_U, r, c] = s + W[_PM, 2 * n + r, c]
    for k in range(n):
        f = -2.0 * W[_VEC, _V1, k]
        for c in range(N):
            W[_U, m + k, c] = f * W[_PM, k, c] + W[_PM, n + k, c]
            W[_U, m + n + k, c] = W[_PM, k, c]
    for r in range(m):  # S: the lower triangle (the factorisation reads only that)
        for j in range(r + 1):
            s = 0.0
            for k in range(n):
                s -= J[r, k] * W[_U, j, k]
            for k in range(n):
                s -= (0.5 * W[_HD, r, k]) * W[_U, j, n + k]
            W[_S, r, j] = s + W[_U, j, 2 * n + r]
    for k in range(n):
        f = -2.0 * W[_VEC, _V1, k]
        for j in range(m + k + 1):
            W[_S, m + k, j] = f * W[_U, j, k] + W[_U, j, n + k]
        for j in range(m + n + k + 1):
            W[_S, m + n + k, j] = W[_U, j, k]
    for i in range(N):
        W[_S, i, i] += rd[i]
    if not _cholesky_pair(W, N):
        for i in range(N):
            v_out[i] = math.nan
            for j in range(N):
                P_out[i, j] = math.nan
        return kap, False
    _solve_gain(W, N)
    # v = v⁻ + K e (Kᵀ rows: v_j += Σ_r e_r Kᵀ[r, j])
    for j in range(N):
        W[_ACC, 0, j] = 0.0
    for r in range(N):
        er = W[_VEC, _E, r]
        for j in range(N):
            W[_ACC, 0, j] += er * W[_KT, r, j]
    for j in range(N):
        v_out[j] += W[_ACC, 0, j]
    # L = I − K C: L[c, k] = δ − (Cᵀ Kᵀ)[k, c]
    for c in range(N):
        for k in range(n):
            s = 0.0
            t = 0.0
            for r in range(m):
                s -= J[r, k] * W[_KT, r, c]
                t -= 0.5 * W[_HD, r, k] * W[_KT, r, c]
            W[_L, c, k] = (1.0 if c == k else 0.0) - (s - 2.0 * W[_VEC, _V1, k] * W[_KT, m + k, c]
                                                      + W[_KT, m + n + k, c])
            W[_L, c, n + k] = (1.0 if c == n + k else 0.0) - (t + W[_KT, m + k, c])
        for r in range(m):
            W[_L, c, 2 * n + r] = (1.0 if c == 2 * n + r else 0.0) - W[_KT, r, c]
    # Joseph form P = X Xᵀ, X = [L F, K √Rd]
    for j in range(N):
        W[_VEC, _SQ, j] = math.sqrt(rd[j])
    _joseph(W, P_out, N)
    return kap, True


@nb.njit(cache=True, error_model="numpy")
def work_arrays(N: int) -> Any:  # pragma: no cover - jit
    """Return the work array ``(12, N, N)`` of :func:`ekf_core`."""
    return np.empty((12, N, N))


@nb.njit(cache=True, error_model="numpy")
def ekf_step(v: Any, P: Any, J: Any, H: Any, w: Any, qd: Any, rd: Any,
             kappa: Any) -> Any:  # pragma: no cover - jit
    """One EKF step: ``(v (N,), P (N, N), κ, ok)`` (layouts in the module docstring)."""
    N = v.shape[0]
    v_out = np.empty(N)
    P_out = np.empty((N, N))
    kap, ok = ekf_core(v, P, J, H, w, qd, rd, kappa, v_out, P_out, work_arrays(N))
    return v_out, P_out, kap, ok


@nb.njit(cache=True, error_model="numpy", nogil=True)
def ekf_rows(r0: int, r1: int, V: Any, P: Any, J: Any, H: Any, W: Any, QD: Any, RD: Any,
             KAPPA: Any, V_out: Any, P_out: Any, kap: Any,
             ok: Any) -> None:  # pragma: no cover - jit
    """EKF steps of rows ``r0 … r1 − 1`` into the outputs (GIL released: threads may share)."""
    N = V.shape[1]
    work = work_arrays(N)
    for b in range(r0, r1):
        kb, okb = ekf_core(V[b], P[b], J[b], H[b], W[b], QD[b], RD[b], KAPPA[b], V_out[b],
                           P_out[b], work)
        kap[b] = kb
        ok[b] = okb


#: Rows per thread below which :func:`ekf_batch` stays in the calling thread (a thread hand-off
#: costs ≈ 50–100 µs, ≈ 10–30 rows of a 17-state filter).
THREAD_MIN_ROWS = 128


def ekf_batch(V: Any, P: Any, J: Any, H: Any, W: Any, QD: Any, RD: Any, KAPPA: Any, *,
              workers: int | None = None) -> Any:
    """B EKF steps: ``(V (B, N), P (B, N, N), κ (B,), ok (B,))`` (layouts in the module).

    Rows are split over ``workers`` threads (default :func:`.threads.thread_count`: the
    enclosing :func:`.threads.threads_scope`, else numba's thread count) when there are at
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


def planar_step_context(qd: Any, rd: Any, kappa: Any, ts: float, geom: Any) -> Any:
    """Return the ``ctx`` (1-D) of :func:`ekf_step_planar_into`: constants, then its scratch.

    ``(Qd (N), Rd (N), κ = (g, e, on), Ts, 1/Ts, geometry (n + 1, 3))`` followed by room for
    w, y, J, H and the step's work array (the kernel allocates nothing).
    """
    n = geom.shape[0] - 1
    N = qd.shape[0]
    m = N - 2 * n
    scratch = m + 2 + 2 * n + 2 * n * n + 12 * N * N
    return np.concatenate([qd, rd, kappa, [ts, 1.0 / ts], np.ravel(geom), np.zeros(scratch)])


@nb.njit(cache=True, error_model="numpy")
def ekf_step_planar_into(q: Any, ydot_d: Any, state: Any, out: Any,
                         ctx: Any) -> bool:  # pragma: no cover - jit
    """:func:`ekf_step_planar` for one filter object: few arguments, nothing returned but ``ok``.

    The single step's call overhead grows with the arguments passed and the arrays returned
    (≈ 0.2 µs per array argument, ≈ 1 µs per returned array), so the state travels in two
    buffers (2, N, N): ``state[0, 0]`` = v (N,), ``state[1]`` = P (the previous posterior,
    read), the same places of ``out`` (the posterior, written), ``out[0, 1, :n]`` =
    q̇_d = v1 · (1/Ts) [rad/s] and ``out[0, 2, 0]`` = κ; ``ctx`` from
    :func:`planar_step_context` (constants and scratch: one filter object's own), ``ydot_d``
    (m,) [m/s] (``w = ẏ_d Ts`` is formed here).
    """
    n = q.shape[0]
    m = ydot_d.shape[0]
    N = 2 * n + m
    o = 2 * N + 3
    ts = ctx[o]
    inv_ts = ctx[o + 1]
    o += 2
    geom = ctx[o:o + 3 * (n + 1)].reshape((n + 1, 3))
    o += 3 * (n + 1)
    w = ctx[o:o + m]
    o += m
    y = ctx[o:o + 2]
    o += 2
    J = ctx[o:o + 2 * n].reshape((2, n))
    o += 2 * n
    H = ctx[o:o + 2 * n * n].reshape((2, n, n))
    o += 2 * n * n
    work = ctx[o:o + 12 * N * N].reshape((12, N, N))
    for a in range(m):
        w[a] = ydot_d[a] * ts
    planar_row(q, geom, y, J, H)
    kap, ok = ekf_core(state[0, 0], state[1], J, H, w, ctx[:N], ctx[N:2 * N],
                       ctx[2 * N:2 * N + 3], out[0, 0], out[1], work)
    for i in range(n):
        out[0, 1, i] = out[0, 0, i] * inv_ts
    out[0, 2, 0] = kap
    return ok
