"""Compiled closed-loop steps of the engine for scalar loops, bit for bit numpy's arithmetic.

When every block input and output and every gain requirement of a problem is scalar (one PI or
PID on one loop: :func:`~overact_pin.hinf.synthesize_pi`, the spacecraft's attitude design),
every product of the engine's closed loop T = Zw + Zu K (1 - Eu K)^-1 Yw (:func:`.lft.lft`) is
a 1 x 1 matrix product. numpy computes one as a single complex product without fused
multiply-add, added to zero (0 + (ar br - ai bi), 0 + (ar bi + ai br)), and a complex quotient
by Smith's method; the kernels below do the same operations in the same order, element by
element, in one compiled pass instead of about fifteen numpy calls of ~10 µs each on these
small arrays. Everything numpy computes with other algorithms stays numpy's: magnitudes (its
SIMD hypot), exp and log, and every LAPACK or BLAS call (solves, eigenvalues, products over an
inner dimension above 1). tests/structured/test_siso.py compares the two paths bit for bit.

The engine uses these kernels when the compute backend is numba
(:mod:`overact_pin.kernels.backend`); the numpy backend keeps :func:`.lft.lft`, the reference.

Example
-------
>>> import numpy as np
>>> one = np.ones(1, dtype=complex)
>>> T = lft_flat(one, 0.5 * one, 0 * one, one, one, one, one, False)
>>> complex(T[0])
(2+0j)
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray

ComplexArray = NDArray[np.complex128]
FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


@nb.njit(cache=True, error_model="numpy", inline="always")
def _quotient(ar: float, ai: float, br: float, bi: float) -> complex:  # pragma: no cover
    """Divide (ar + i ai) / (br + i bi) as numpy does (Smith's method)."""
    bra, bia = abs(br), abs(bi)
    if bra >= bia:
        if bra == 0.0 and bia == 0.0:
            return complex(ar / bra, ai / bra)
        rat = bi / br
        scl = 1.0 / (br + bi * rat)
        return complex((ar + ai * rat) * scl, (ai - ar * rat) * scl)
    rat = br / bi
    scl = 1.0 / (bi + br * rat)
    return complex((ar * rat + ai) * scl, (ai * rat - ar) * scl)


@nb.njit(cache=True, error_model="numpy", inline="always")
def _product(a: complex, b: complex) -> complex:  # pragma: no cover
    """Multiply as numpy's 1 x 1 matmul does: the product added to a zero sum."""
    acc = 0j
    acc += a * b
    return acc


@nb.njit(cache=True, error_model="numpy", inline="always")
def _fro2(a: complex) -> float:  # pragma: no cover
    return a.real * a.real + a.imag * a.imag


@nb.njit(cache=True, error_model="numpy", inline="always")
def _close(k: complex, eu: complex, zw: complex, zu: complex, yw: complex, zl: complex,
           z0: complex, has_l: bool) -> complex:  # pragma: no cover
    """Close one scalar pair as :func:`.lft.lft` with M = inv_small(1 - Eu K)."""
    d = 1.0 - _product(eu, k)
    m = _quotient(1.0, 0.0, d.real, d.imag)
    my = _product(m, yw)
    cd = _product(zu, _product(k, my))
    td = zw + cd
    if not has_l:
        return td
    cl = _product(zl, my)
    tl = z0 + cl
    if (_fro2(z0) + _fro2(cl)) < (_fro2(zw) + _fro2(cd)):
        return tl
    return td


@nb.njit(cache=True, error_model="numpy")
def lft_flat(K: ComplexArray, Eu: ComplexArray, Zw: ComplexArray, Zu: ComplexArray,
             Yw: ComplexArray, Zl: ComplexArray, Z0: ComplexArray,
             has_l: bool) -> ComplexArray:  # pragma: no cover
    """Return T (n,) of n scalar pairs: K, Eu and the fixed data all (n,).

    Zl and Z0 are not read without ``has_l``.
    """
    n = K.size
    out = np.empty(n, dtype=np.complex128)
    for c in range(n):
        zl = Zl[c] if has_l else 0j
        z0 = Z0[c] if has_l else 0j
        out[c] = _close(K[c], Eu[c], Zw[c], Zu[c], Yw[c], zl, z0, has_l)
    return out


@nb.njit(cache=True, error_model="numpy")
def lft_grid(K: ComplexArray, Eu: ComplexArray, Zw: ComplexArray, Zu: ComplexArray,
             Yw: ComplexArray, Zl: ComplexArray, Z0: ComplexArray,
             has_l: bool) -> ComplexArray:  # pragma: no cover
    """Return T (M, F) on a grid: K (F,), the rest (M, F)."""
    M, F = Eu.shape
    out = np.empty((M, F), dtype=np.complex128)
    for j in range(M):
        for f in range(F):
            zl = Zl[j, f] if has_l else 0j
            z0 = Z0[j, f] if has_l else 0j
            out[j, f] = _close(K[f], Eu[j, f], Zw[j, f], Zu[j, f], Yw[j, f], zl, z0, has_l)
    return out


@nb.njit(cache=True, error_model="numpy")
def lft_gather(K: ComplexArray, mods: IntArray, idx: IntArray, Eu: ComplexArray,
               Zw: ComplexArray, Zu: ComplexArray, Yw: ComplexArray, Zl: ComplexArray,
               Z0: ComplexArray, has_l: bool) -> ComplexArray:  # pragma: no cover
    """Return T (c, S) at the grid points (mods[c], idx[c, s]) of (M, F) data; K (c, S)."""
    C, S = idx.shape
    out = np.empty((C, S), dtype=np.complex128)
    for c in range(C):
        j = mods[c]
        for s in range(S):
            f = idx[c, s]
            zl = Zl[j, f] if has_l else 0j
            z0 = Z0[j, f] if has_l else 0j
            out[c, s] = _close(K[c, s], Eu[j, f], Zw[j, f], Zu[j, f], Yw[j, f], zl, z0, has_l)
    return out




@nb.njit(cache=True, error_model="numpy")
def k_scalar(omega: FloatArray, a: float, cb: float, d: float) -> ComplexArray:  # pragma: no cover
    """K(j w) (F,) of one first-order scalar block d + cb / (j w - a), as numpy computes it.

    (``Interconnection.k_frequency``: j w is exactly (0, w), j w - a is (0 - a, w - 0), the
    quotient is Smith's and d is added to its real part and 0 to its imaginary part.)
    """
    n = omega.size
    out = np.empty(n, dtype=np.complex128)
    for f in range(n):
        q = _quotient(cb, 0.0, 0.0 - a, omega[f] - 0.0)
        out[f] = complex(d + q.real, 0.0 + q.imag)
    return out


@nb.njit(cache=True, error_model="numpy")
def candidates(sv: FloatArray, rel: float, most: int
               ) -> tuple[IntArray, IntArray, FloatArray]:  # pragma: no cover
    """Local maxima of sv (M, F) within ``rel`` of its maximum, the ``most`` largest first.

    As ``Engine._candidates``: row-major order of the maxima, a stable sort by decreasing
    value; nothing when the maximum is not finite.
    """
    M, F = sv.shape
    top = -np.inf
    for j in range(M):
        for f in range(F):
            if sv[j, f] > top or np.isnan(sv[j, f]):
                top = sv[j, f]
    if not np.isfinite(top):
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp), np.zeros(0)
    thr = (1.0 - rel) * top
    jj = np.empty(M * F, dtype=np.intp)
    kk = np.empty(M * F, dtype=np.intp)
    n = 0
    for j in range(M):
        for f in range(F):
            v = sv[j, f]
            if (v >= thr and (f == 0 or v >= sv[j, f - 1])
                    and (f == F - 1 or v >= sv[j, f + 1])):
                jj[n], kk[n] = j, f
                n += 1
    vals = np.empty(n)
    for c in range(n):
        vals[c] = -sv[jj[c], kk[c]]
    order = np.argsort(vals, kind="mergesort")[:most]
    out = np.empty(order.size)
    for c in range(order.size):
        out[c] = sv[jj[order[c]], kk[order[c]]]
    return jj[:n][order], kk[:n][order], out


@nb.njit(cache=True, error_model="numpy")
def parabola(f: FloatArray, best: FloatArray, idx: IntArray, lf: FloatArray,
             lw: FloatArray) -> tuple[FloatArray, FloatArray, IntArray, FloatArray,
                                      NDArray[np.bool_]]:  # pragma: no cover
    """Search the fine samples and take the parabolic step of ``Engine._refine``.

    Returns the best value and its log frequency, the fine index it came from (-1: the
    grid), the parabola's vertex and where it is a maximum; ``f`` (c, S) is overwritten with
    -inf where it is not finite.
    """
    C, S = f.shape
    bw = np.empty(C)
    src = np.empty(C, dtype=np.intp)
    up = np.empty(C)
    ok = np.zeros(C, dtype=np.bool_)
    b = best.copy()
    for c in range(C):
        for s in range(S):
            if not np.isfinite(f[c, s]):
                f[c, s] = -np.inf
        jb = 0
        for s in range(1, S):
            if f[c, s] > f[c, jb]:
                jb = s
        if f[c, jb] > b[c]:
            b[c] = f[c, jb]
            bw[c] = lf[idx[c, jb]]
            src[c] = idx[c, jb]
        else:
            bw[c] = lw[c]
            src[c] = -1
        jc = min(max(jb, 1), S - 2)
        y0, y1, y2 = f[c, jc - 1], f[c, jc], f[c, jc + 1]
        l0, l1, l2 = lf[idx[c, jc - 1]], lf[idx[c, jc]], lf[idx[c, jc + 1]]
        d1 = (y1 - y0) / ((l1 - l0) if l1 > l0 else 1.0)
        d2 = (y2 - y1) / ((l2 - l1) if l2 > l1 else 1.0)
        curv = (d2 - d1) / ((l2 - l0) if l2 > l0 else 1.0)
        ok[c] = curv < 0 and np.isfinite(curv) and l2 > l1 and l1 > l0
        u = 0.5 * (l0 + l1) - d1 / (2 * curv) if ok[c] else l1
        up[c] = min(max(u, l0), l2)
    return b, bw, src, up, ok


@nb.njit(cache=True, error_model="numpy")
def loop_matrix(A: FloatArray, Bu: FloatArray, Ce: FloatArray, Deu: FloatArray, ak: float,
                bk: float, ck: float, dk: float) -> FloatArray:  # pragma: no cover
    """Return the closed-loop A (m, n + 1, n + 1) as ``Interconnection.closed_loop`` does.

    Of P's (A, Bu, Ce, Deu) on m models and a scalar first-order block (ak, bk, ck, dk):
    every product there has inner dimension 1, one rounded product added to a zero sum.
    """
    m, n = A.shape[0], A.shape[1]
    out = np.empty((m, n + 1, n + 1))
    for j in range(m):
        deu = Deu[j, 0, 0]
        r = 1.0 / (1.0 - (0.0 + dk * deu))
        rdk = 0.0 + r * dk
        for a in range(n):
            bu = Bu[j, a, 0]
            for b in range(n):
                out[j, a, b] = A[j, a, b] + (0.0 + (0.0 + bu * rdk) * Ce[j, 0, b])
            out[j, a, n] = 0.0 + (0.0 + bu * r) * ck
        dr = 0.0 + deu * rdk
        for b in range(n):
            ce = Ce[j, 0, b]
            out[j, n, b] = 0.0 + bk * (ce + (0.0 + dr * ce))
        out[j, n, n] = ak + (0.0 + (0.0 + (0.0 + bk * deu) * r) * ck)
    return out


__all__ = ["candidates", "k_scalar", "lft_flat", "lft_gather", "lft_grid", "loop_matrix",
           "parabola"]
