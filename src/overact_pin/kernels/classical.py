"""Compiled classical allocators: pseudo-inverse, DLS, SR inverse with dither, gradient projection.

Row functions of the formulas of :mod:`overact_pin.allocators.pinv`, :mod:`~.dls`,
:mod:`~.sr_dither` and :mod:`~.gradient_projection` (same operations; the thin SVD is
``numpy.linalg.svd`` inside the kernel, i.e. LAPACK ``gesdd`` as in numpy; the SPD solves are
Cholesky with an LU fallback, as the numpy single steps' ``lapack.dposv``), each with a single
form (one ``J``) and a batch form (a leading row axis B; a serial loop: a row costs a few µs,
and numba's ``parallel=True`` lowering would multiply the compile time).

Layouts (float64, C-contiguous): ``J`` (m, n), ``H`` (m, n, n), ``ydot`` (m,) [m/s]; the
parameters are floats (single) or (B,) arrays (batch), the SR inverse's ``phases`` (p,) or
(B, p) and its clock ``t`` [s] a float (one clock for the batch); the result is q̇ (n,) or
(B, n) [rad/s].

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot
>>> from overact_pin.kernels.classical import pinv_step
>>> robot = Robot.planar_3r()
>>> pinv_step(robot.jacobian(np.zeros(3)), np.array([-1.0, 0.0]), 1e-12)  # stretched: stuck
array([0., 0., 0.])
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np

from ._linalg import cholesky_lower, det_small, lu_solve_inplace


@nb.njit(cache=True, error_model="numpy")
def _svd_parts(J: Any, rcond: float) -> Any:  # pragma: no cover - jit
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    m = s.shape[0]
    s_inv = np.zeros(m)
    kept = np.zeros(m)
    for i in range(m):
        if s[i] > rcond * s[0]:
            s_inv[i] = 1.0 / s[i]
            kept[i] = 1.0
    return U, s, Vt, s_inv, kept


@nb.njit(cache=True, error_model="numpy")
def _pinv_apply(U: Any, Vt: Any, s_inv: Any, ydot: Any, out: Any) -> None:  # pragma: no cover
    m, n = Vt.shape
    t = np.empty(m)
    for i in range(m):
        s = 0.0
        for a in range(U.shape[0]):
            s += U[a, i] * ydot[a]
        t[i] = s_inv[i] * s
    for k in range(n):
        s = 0.0
        for i in range(m):
            s += Vt[i, k] * t[i]
        out[k] = s


@nb.njit(cache=True, error_model="numpy")
def pinv_row(J: Any, ydot: Any, rcond: float, out: Any) -> None:  # pragma: no cover - jit
    """q̇ = J⁺ ẏ into ``out`` (n,) (singular values ≤ rcond·s_max dropped)."""
    U, _, Vt, s_inv, _ = _svd_parts(J, rcond)
    _pinv_apply(U, Vt, s_inv, ydot, out)


@nb.njit(cache=True, error_model="numpy")
def _gram(J: Any) -> Any:  # pragma: no cover - jit
    """J Jᵀ (m, m) of J (m, n)."""
    m, n = J.shape
    M = np.empty((m, m))
    for a in range(m):
        for b in range(m):
            s = 0.0
            for k in range(n):
                s += J[a, k] * J[b, k]
            M[a, b] = s
    return M


@nb.njit(cache=True, error_model="numpy")
def _normal_solve_apply(J: Any, A: Any, ydot: Any, out: Any) -> None:  # pragma: no cover - jit
    """``out`` (n,) = Jᵀ A⁻¹ ẏ for symmetric A (m, m): Cholesky, LU if A is not PD to round-off.

    The numpy single steps' ``lapack.dposv`` with its ``numpy.linalg.solve`` fallback. A is
    overwritten when the LU fallback runs.
    """
    m, n = J.shape
    F = np.empty((m, m))
    x = np.empty(m)
    if cholesky_lower(A, F):
        for i in range(m):
            s = ydot[i]
            for p in range(i):
                s -= F[i, p] * x[p]
            x[i] = s / F[i, i]
        for i in range(m - 1, -1, -1):
            s = x[i]
            for p in range(i + 1, m):
                s -= F[p, i] * x[p]
            x[i] = s / F[i, i]
    else:  # not positive definite to round-off (undamped, singular): LU
        x[:] = ydot
        if not lu_solve_inplace(A, x):
            x[:] = math.nan
    for k in range(n):
        s = 0.0
        for a in range(m):
            s += J[a, k] * x[a]
        out[k] = s


@nb.njit(cache=True, error_model="numpy")
def dls_row(J: Any, ydot: Any, damping: float, nakamura: bool, w0: float,
            out: Any) -> None:  # pragma: no cover - jit
    """q̇ = Jᵀ (J Jᵀ + λ² I)⁻¹ ẏ into ``out`` (n,), constant or Nakamura–Hanafusa λ²."""
    m = J.shape[0]
    M = _gram(J)
    lam2 = damping ** 2
    if nakamura:
        work = np.empty((m, m))
        w = math.sqrt(max(det_small(M, work), 0.0))
        lam2 = lam2 * (1.0 - w / w0) ** 2 if w < w0 else 0.0
    for a in range(m):
        M[a, a] += lam2
    _normal_solve_apply(J, M, ydot, out)


@nb.njit(cache=True, error_model="numpy")
def sr_dither_row(J: Any, ydot: Any, t: float, lambda0: float, mu: float, eps0: float,
                  omega: float, phases: Any, out: Any) -> None:  # pragma: no cover - jit
    """q̇ = Jᵀ (J Jᵀ + λ E(t))⁻¹ ẏ into ``out`` (n,), λ = λ0 exp(−μ det J Jᵀ).

    E(t): ones on the diagonal, ε_i = ε0 sin(ω t + φ_i) at ``offdiagonal_pairs(m)`` (ε_1 at
    (m−2, m−1), …, ε_p at (0, 1): the row-major upper triangle, numbered from its end);
    ``phases`` (p,), p = m(m − 1)/2.
    """
    m = J.shape[0]
    M = _gram(J)
    work = np.empty((m, m))
    lam = lambda0 * math.exp(-mu * det_small(M, work))
    for a in range(m):
        M[a, a] += lam  # λ · 1
    i = m * (m - 1) // 2 - 1
    for r in range(m):
        for c in range(r + 1, m):
            e = lam * (eps0 * math.sin(omega * t + phases[i]))
            M[r, c] += e
            M[c, r] += e
            i -= 1
    _normal_solve_apply(J, M, ydot, out)


@nb.njit(cache=True, error_model="numpy")
def gp_row(J: Any, H: Any, ydot: Any, gain: float, rcond: float,
           out: Any) -> None:  # pragma: no cover - jit
    """q̇ = J⁺ẏ + (I − J⁺J) k ∇w, w = √det(J Jᵀ), into ``out`` (n,)."""
    m, n = J.shape
    U, s, Vt, s_inv, kept = _svd_parts(J, rcond)
    _pinv_apply(U, Vt, s_inv, ydot, out)
    # ∂w/∂q_k = Σ_i (Π_{j≠i} s_j) u_iᵀ H[:, :, k] v_i
    c = np.empty(m)
    for i in range(m):
        p = 1.0
        for j in range(m):
            p *= 1.0 if j == i else s[j]
        c[i] = p
    g = np.empty(n)
    for k in range(n):
        tot = 0.0
        for i in range(m):
            uJv = 0.0
            for j in range(n):
                uh = 0.0
                for a in range(m):
                    uh += U[a, i] * H[a, j, k]
                uJv += uh * Vt[i, j]
            tot += c[i] * uJv
        g[k] = gain * tot
    # (I − J⁺J) g = g − V diag(kept) Vᵀ g
    t = np.empty(m)
    for i in range(m):
        acc = 0.0
        for k in range(n):
            acc += Vt[i, k] * g[k]
        t[i] = kept[i] * acc
    for k in range(n):
        acc = 0.0
        for i in range(m):
            acc += Vt[i, k] * t[i]
        out[k] = out[k] + g[k] - acc


@nb.njit(cache=True, error_model="numpy")
def pinv_step(J: Any, ydot: Any, rcond: float) -> Any:  # pragma: no cover - jit
    """Pseudo-inverse rates (n,) for one ``J`` (m, n), ``ydot`` (m,)."""
    out = np.empty(J.shape[1])
    pinv_row(J, ydot, rcond, out)
    return out


@nb.njit(cache=True, error_model="numpy")
def dls_step(J: Any, ydot: Any, damping: float, nakamura: bool,
             w0: float) -> Any:  # pragma: no cover - jit
    """Damped least-squares rates (n,) for one ``J`` (m, n), ``ydot`` (m,)."""
    out = np.empty(J.shape[1])
    dls_row(J, ydot, damping, nakamura, w0, out)
    return out


@nb.njit(cache=True, error_model="numpy")
def sr_dither_step(J: Any, ydot: Any, t: float, lambda0: float, mu: float, eps0: float,
                   omega: float, phases: Any) -> Any:  # pragma: no cover - jit
    """Singularity-robust inverse with dither, rates (n,) for one ``J`` (m, n) at time t [s]."""
    out = np.empty(J.shape[1])
    sr_dither_row(J, ydot, t, lambda0, mu, eps0, omega, phases, out)
    return out


@nb.njit(cache=True, error_model="numpy")
def gp_step(J: Any, H: Any, ydot: Any, gain: float, rcond: float) -> Any:  # pragma: no cover
    """Gradient-projection rates (n,) for one ``J`` (m, n), ``H`` (m, n, n), ``ydot`` (m,)."""
    out = np.empty(J.shape[1])
    gp_row(J, H, ydot, gain, rcond, out)
    return out


@nb.njit(cache=True, error_model="numpy", nogil=True)
def pinv_batch(J: Any, Ydot: Any, rcond: Any) -> Any:  # pragma: no cover - jit
    """Pseudo-inverse rates (B, n) for ``J`` (B, m, n), ``Ydot`` (B, m), ``rcond`` (B,)."""
    B, _, n = J.shape
    out = np.empty((B, n))
    for b in range(B):
        pinv_row(J[b], Ydot[b], rcond[b], out[b])
    return out


@nb.njit(cache=True, error_model="numpy", nogil=True)
def dls_batch(J: Any, Ydot: Any, damping: Any, nakamura: Any,
              w0: Any) -> Any:  # pragma: no cover - jit
    """DLS rates (B, n); ``damping``, ``w0`` (B,) floats, ``nakamura`` (B,) bool."""
    B, _, n = J.shape
    out = np.empty((B, n))
    for b in range(B):
        dls_row(J[b], Ydot[b], damping[b], nakamura[b], w0[b], out[b])
    return out


@nb.njit(cache=True, error_model="numpy", nogil=True)
def gp_batch(J: Any, H: Any, Ydot: Any, gain: Any, rcond: Any) -> Any:  # pragma: no cover
    """Gradient-projection rates (B, n); ``gain``, ``rcond`` (B,)."""
    B, _, n = J.shape
    out = np.empty((B, n))
    for b in range(B):
        gp_row(J[b], H[b], Ydot[b], gain[b], rcond[b], out[b])
    return out


@nb.njit(cache=True, error_model="numpy", nogil=True)
def sr_dither_batch(J: Any, Ydot: Any, t: float, lambda0: Any, mu: Any, eps0: Any, omega: Any,
                    phases: Any) -> Any:  # pragma: no cover - jit
    """SR-dither rates (B, n) at one clock t [s]; ``lambda0``, ``mu``, ``eps0``, ``omega`` (B,).

    ``phases`` (B, p): row b's φ_i.
    """
    B, _, n = J.shape
    out = np.empty((B, n))
    for b in range(B):
        sr_dither_row(J[b], Ydot[b], t, lambda0[b], mu[b], eps0[b], omega[b], phases[b], out[b])
    return out
