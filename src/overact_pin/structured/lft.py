"""The closed loop of a gain requirement at (model, frequency) pairs, from its fixed data.

The engine (:mod:`.engine`) precomputes, per requirement, the parts of the closed loop that do
not depend on the parameters; :func:`lft` closes the loop with K(jw), choosing per pair the
form with the smaller rounding error, and :func:`inv_small` inverts the return differences.
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


#: Fixed data of one gain requirement at (model, frequency) pairs: Zw, Zu, Yw of the LFT
#: T = Zw + Zu K (I - Eu K)^-1 Yw and, when the outputs are combinations of the blocks'
#: inputs, Zl, Z0 of the same T = Zl (I - Eu K)^-1 Yw + Z0 (else None).
SpecData = tuple[ComplexArray, ComplexArray, ComplexArray, ComplexArray | None,
                 ComplexArray | None]


def _reshape(d: SpecData, M: int, F: int) -> SpecData:
    return cast(SpecData, tuple(None if a is None else a.reshape(M, F, *a.shape[1:])
                                for a in d))


def _take(d: SpecData, *index: Any) -> SpecData:
    return cast(SpecData, tuple(None if a is None else a[index] for a in d))


def _fro2(a: ComplexArray) -> FloatArray:
    if a.shape[-2:] == (1, 1):
        v = a[..., 0, 0]
        return np.asarray(v.real**2 + v.imag**2, dtype=float)
    return np.asarray(np.sum(a.real**2 + a.imag**2, axis=(-2, -1)), dtype=float)


def inv_small(A: NDArray[Any]) -> ComplexArray:
    """Inverse of a stack of square matrices (..., n, n): closed forms for n <= 2.

    The batched LAPACK call costs a few microseconds per matrix and its Python overhead;
    for the 1 x 1 and 2 x 2 return differences of SISO and two-channel loops the elementwise
    closed forms (1 / a, the adjugate over the determinant) are several times faster.
    """
    n = A.shape[-1]
    if n == 1:
        return cast(ComplexArray, 1.0 / A)
    if n == 2:
        a, b, c, d = A[..., 0, 0], A[..., 0, 1], A[..., 1, 0], A[..., 1, 1]
        det = a * d - b * c
        out = np.empty(A.shape, dtype=complex)
        out[..., 0, 0], out[..., 0, 1] = d / det, -b / det
        out[..., 1, 0], out[..., 1, 1] = -c / det, a / det
        return cast(ComplexArray, out)
    return cast(ComplexArray, np.linalg.inv(A))


def lft(data: SpecData | tuple[ComplexArray | None, ...], K: NDArray[Any], M: NDArray[Any]
        ) -> ComplexArray:
    """T(jw) of a gain requirement from its fixed data, K(jw) and M = (I - Eu K)^-1.

    Two exact forms of the same T: the LFT Zw + Zu K M Yw, and, when available,
    Zl M Yw + Z0 (:meth:`~.interconnect.Interconnection.as_block_inputs`). Each pair takes
    the form with the smaller rounding-error bound (sum of the magnitudes of its two
    terms): where the loop gain is large, e.g. the sensitivity S ~ 1/(K G) at low frequency
    with integrators, the LFT is a difference of two nearly equal terms of size 1 (for
    ``||S / S_des||`` with ``|K G| ~ 1e10`` at 1e-5 rad/s it loses 6 digits) and the second
    form is accurate; where the loop gain is small, the other way round.
    """
    Zw, Zu, Yw = (cast(ComplexArray, a) for a in data[:3])
    MY = M @ Yw
    cd = Zu @ (K @ MY)
    Td = Zw + cd
    if len(data) < 5 or data[3] is None or data[4] is None:
        return cast(ComplexArray, Td)
    Zl, Z0 = data[3], data[4]
    cl = Zl @ MY
    Tl = Z0 + cl
    use = (_fro2(Z0) + _fro2(cl)) < (_fro2(Zw) + _fro2(cd))
    return cast(ComplexArray, np.where(use[..., None, None], Tl, Td))


__all__ = ["SpecData", "inv_small", "lft"]
