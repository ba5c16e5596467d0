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


__all__ = ["lft_flat", "lft_gather", "lft_grid"]
