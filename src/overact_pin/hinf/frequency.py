"""The closed-loop family on a frequency grid: (candidates x models x frequencies) at once.

``|S/S_des|^2`` and ``|T_c|^2`` are ratios of polynomials in omega^2, so each is one matrix
product of their coefficients with the powers of omega^2; the largest peaks are refined by a
vectorised section search in log omega and a parabolic step (see :mod:`overact_pin.hinf`, step 2).
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray
from .structure import ControllerStructure

# Peak refinement (_Family._refine): peaks refined per response, block size of the peak search
# [grid points], samples of each peak's bracket (spacing 1/16 of the grid's).
_REFINE_POINTS = 33
_REFINE_PEAKS = 3
_REFINE_BLOCK = 40


def _asc(p: ArrayLike) -> FloatArray:
    """Descending -> ascending coefficients."""
    return np.asarray(p, dtype=np.float64)[..., ::-1]


class _Family:
    """Precomputed closed loops of one structure over a set of models and a frequency grid.

    Ascending coefficient arrays of length L = q + 2 (q = len(dK)):
    E = s^2 dK; F_m = t2 s dK; A_m = (s + t2) (dK / s) P_des; for gains g,
    N_tc = F_m + t1 g @ B (numerator of T_c) and chi = E + N_tc. Magnitudes are evaluated as
    |p(j w)|^2, a polynomial in w^2 (:func:`_abs2`), so each response on the grid costs one
    matrix product (rows, L) @ (L, F) with the powers of w^2.
    """

    def __init__(self, structure: ControllerStructure, models: FloatArray, xi: float, wd: float,
                 omega: FloatArray) -> None:
        den = _asc(structure.den)  # (q,)
        q = den.size
        L = q + 2
        self.t1 = models[:, 0]
        t2 = models[:, 1]
        self.E = np.concatenate([[0.0, 0.0], den])  # (L,)
        self.F = t2[:, None] * np.concatenate([[0.0], den, [0.0]])[None, :]  # (m, L)
        self.B = np.concatenate([_asc(structure.num_basis), np.zeros((structure.n_gains, 2))], 1)
        pdes = np.array([wd * wd, 2.0 * xi * wd, 1.0])
        a = np.convolve(np.convolve(den[1:], pdes), [0.0, 1.0])  # s (dK / s) P_des, length L
        b = np.convolve(den[1:], pdes)  # (dK / s) P_des, length L - 1
        self.A = a[None, :] + t2[:, None] * np.concatenate([b, [0.0]])[None, :]  # (m, L)
        self.W2 = omega[None, :] ** (2 * np.arange(L)[:, None])  # (L, F): w^(2m)
        self.A2c = _abs2(self.A)  # (m, L): |A_m(j w)|^2 in powers of w^2
        self.A2 = self.A2c @ self.W2  # (m, F)
        self.logw = np.log(omega)
        self.t_refine = np.linspace(0.0, 1.0, _REFINE_POINTS)

    # coefficient arrays for a batch of gains (c, p)
    def _coefs(self, gains: FloatArray) -> tuple[FloatArray, FloatArray]:
        num = gains @ self.B  # (c, L)
        ntc = self.F[None] + self.t1[None, :, None] * num[:, None, :]  # (c, m, L)
        return ntc, ntc + self.E

    def stability(self, gains: FloatArray) -> FloatArray:
        """Largest real part of the closed-loop poles, (c, m) [rad/s]."""
        _, chi = self._coefs(gains)
        lead = chi[..., -1:]
        n = chi.shape[-1] - 1
        comp = np.zeros(chi.shape[:-1] + (n, n))
        comp[..., 0, :] = -chi[..., -2::-1] / lead
        comp[..., np.arange(1, n), np.arange(n - 1)] = 1.0
        return np.linalg.eigvals(comp).real.max(axis=-1)

    def magnitudes(self, gains: FloatArray) -> tuple[FloatArray, FloatArray]:
        """|S/S_des| and |T_c| on the frequency grid, each (c, m, F)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            both = self._squared(*self._abs2_coefs(gains))
        return np.sqrt(both[0]), np.sqrt(both[1])

    def _abs2_coefs(self, gains: FloatArray) -> tuple[FloatArray, FloatArray]:
        """|N_tc(j w)|^2 and |chi(j w)|^2 as polynomials in w^2, each (c, m, L)."""
        ntc, chi = self._coefs(gains)
        return _abs2(ntc), _abs2(chi)

    def _squared(self, ntc2: FloatArray, chi2: FloatArray) -> FloatArray:
        """|S/S_des|^2 and |T_c|^2 on the grid, stacked: (2, c, m, F)."""
        out = np.empty((2, *chi2.shape[:-1], self.W2.shape[1]))
        inv = 1.0 / (chi2 @ self.W2)
        np.multiply(self.A2, inv, out=out[0])
        np.matmul(ntc2, self.W2, out=out[1])
        out[1] *= inv
        return out

    def peaks(self, gains: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Sup over omega in [0, inf] of |S/S_des| and |T_c|, each (c, m).

        Grid maximum, refined in log omega (:meth:`_refine`), and compared with the analytic
        values at omega = 0 and omega -> inf. Meaningful only for stable candidates.
        """
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            return self._peaks(gains)

    def _peaks(self, gains: FloatArray) -> tuple[FloatArray, FloatArray]:
        ntc2, chi2 = self._abs2_coefs(gains)
        shape, L = ntc2.shape[:-1], ntc2.shape[-1]
        vals = self._squared(ntc2, chi2).reshape(-1, self.W2.shape[1])  # (2 N, F), N = c m
        nums = np.concatenate([np.broadcast_to(self.A2c, ntc2.shape).reshape(-1, L),
                               ntc2.reshape(-1, L)])  # (2 N, L)
        dens = np.concatenate([chi2.reshape(-1, L)] * 2)
        ends = np.fmax(nums[:, 0] / dens[:, 0], nums[:, -1] / dens[:, -1])
        out = np.sqrt(np.fmax(self._refine(vals, nums, dens), ends))
        n = out.size // 2
        return out[:n].reshape(shape), out[n:].reshape(shape)

    def _refine(self, vals: FloatArray, nums: FloatArray, dens: FloatArray) -> FloatArray:
        """Refine the grid maxima of rows num/den (R, F) in log omega; return (R,).

        ``nums`` and ``dens`` (R, L) are the squared magnitudes as polynomials in w^2. The grid
        is cut into blocks of ``_REFINE_BLOCK`` points; the block maxima that are local maxima of
        the row (not the edge of a monotone stretch) are the candidate peaks, and the
        ``_REFINE_PEAKS`` highest of each row are refined. One is not enough: at a nonsmooth
        optimum two peaks are equal (e.g. the DC plateau of S/S_des and a resonance), and the
        optimiser would otherwise hide the true one between samples. Two peaks closer than a
        block (0.15 decade by default) are not separated. The bracket of a peak, its two grid
        neighbours, is sampled at ``_REFINE_POINTS`` points at once (a one-level, many-point
        section search: the vectorised counterpart of golden section) and a parabolic step
        through the best sample and its neighbours ends it; the result is the best value seen.
        """
        R, F = vals.shape
        bs = _REFINE_BLOCK
        B = -(-F // bs)
        padded = vals if B * bs == F else np.pad(vals, ((0, 0), (0, B * bs - F)),
                                                 constant_values=-np.inf)
        pos = padded.reshape(R, B, bs).argmax(axis=-1) + bs * np.arange(B)  # (R, B)
        r = np.arange(R)[:, None]
        v = vals[r, pos]
        peak = (((v > vals[r, np.maximum(pos - 1, 0)]) | (pos == 0))
                & (v >= vals[r, np.minimum(pos + 1, F - 1)]))
        cand = np.where(peak, v, -np.inf)
        K = min(_REFINE_PEAKS, B)
        chosen = np.empty((R, K), dtype=np.intp)
        for i in range(K):
            chosen[:, i] = cand.argmax(axis=-1)
            cand[r[:, 0], chosen[:, i]] = -np.inf
        k = pos[r, chosen].ravel()  # (R K,)
        best = vals[r, pos[r, chosen]].ravel()
        nums, dens = np.repeat(nums, K, axis=0), np.repeat(dens, K, axis=0)
        lo = self.logw[np.maximum(k - 1, 0)]
        u = lo[:, None] + (self.logw[np.minimum(k + 1, F - 1)] - lo)[:, None] * self.t_refine
        f = _ratio2(nums, dens, u)  # (R K, P)
        rows = np.arange(R * K)
        j = np.minimum(np.maximum(f.argmax(axis=-1), 1), _REFINE_POINTS - 2)
        y0, y1, y2 = f[rows, j - 1], f[rows, j], f[rows, j + 1]
        curv = y0 - 2.0 * y1 + y2
        step = np.where(curv < 0.0, 0.5 * (y0 - y2) / np.where(curv < 0.0, curv, -1.0), 0.0)
        step = np.minimum(np.maximum(step, -1.0), 1.0)
        us = u[rows, j] + step * (u[:, 1] - u[:, 0])
        best = np.fmax(np.fmax(best, y1), _ratio2(nums, dens, us[:, None])[:, 0])
        return best.reshape(R, K).max(axis=1)


def _ratio2(nums: FloatArray, dens: FloatArray, u: FloatArray) -> FloatArray:
    """num(w^2) / den(w^2) at w = exp(u) (R, P), for polynomials in w^2 (R, L), ascending."""
    x = np.exp(2.0 * u)
    num = np.broadcast_to(nums[:, -1:], x.shape)
    den = np.broadcast_to(dens[:, -1:], x.shape)
    for k in range(nums.shape[1] - 2, -1, -1):  # Horner
        num = num * x + nums[:, k:k + 1]
        den = den * x + dens[:, k:k + 1]
    return num / den


@functools.cache
def _abs2_matrix(L: int) -> FloatArray:
    """M (L^2, L) with |p(j w)|^2 = sum_m (vec(c c^T) @ M)[m] w^(2m), c ascending (L,).

    p(j w) conj(p(j w)) = sum_jk c_j c_k j^(j+k) (-1)^k w^(j+k); the odd j + k cancel and
    j^(2m) = (-1)^m.
    """
    j, k, m = np.ogrid[:L, :L, :L]
    return np.where(j + k == 2 * m, (-1.0) ** ((m + k) % 2), 0.0).reshape(L * L, L)


def _abs2(c: FloatArray) -> FloatArray:
    """Coefficients (..., L) in powers of w^2 of |p(j w)|^2 for ascending real p (..., L)."""
    L = c.shape[-1]
    outer = c[..., :, None] * c[..., None, :]
    return outer.reshape(*c.shape[:-1], L * L) @ _abs2_matrix(L)


