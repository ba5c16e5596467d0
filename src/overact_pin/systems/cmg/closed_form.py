"""Wie's closed forms of the momentum h(δ), its Jacobian A and Hessian (the tests' oracle).

Example
-------
>>> (momentum(np.zeros(4)).round(12) + 0.0).tolist()
[0.0, 0.0, 0.0]
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ..._validation import FloatArray, as_array, positive
from ...exceptions import InvalidInput
from .parameters import DEFAULT_BETA, skew_angle


def gimbal_angles(delta: ArrayLike) -> FloatArray:
    """Return ``delta`` as an array (..., 4) of gimbal angles (InvalidInput otherwise)."""
    d = as_array(delta, "delta")
    if d.ndim < 1 or d.shape[-1] != 4:
        raise InvalidInput(f"delta has shape {d.shape}, expected (..., 4) gimbal angles",
                           name="delta", value=d.shape)
    return d


def _terms(delta: ArrayLike, beta: float,
           h0: float) -> tuple[FloatArray, float, float, float, FloatArray, FloatArray]:
    """Return the checked δ, h0 and the trigonometric terms every closed form is written in.

    Returns ``(δ, h0, cos β, sin β, sin δ, cos δ)``, the last two with the CMG axis first
    (shape (4, ...)) so that they unpack into the four CMGs' terms.
    """
    d = gimbal_angles(delta)
    b, h = skew_angle(beta), positive(h0, "h0")
    return (d, h, math.cos(b), math.sin(b), np.moveaxis(np.sin(d), -1, 0),
            np.moveaxis(np.cos(d), -1, 0))


def momentum(delta: ArrayLike, *, beta: float = DEFAULT_BETA, h0: float = 1.0) -> FloatArray:
    """Wie's closed form h(δ) (..., 3) [N·m·s] for gimbal angles δ (..., 4) [rad].

    Example
    -------
    >>> (momentum(np.zeros(4)).round(12) + 0.0).tolist()
    [0.0, 0.0, 0.0]
    """
    d, h, cb, sb, (s1, s2, s3, s4), (c1, c2, c3, c4) = _terms(delta, beta, h0)
    return h * np.stack([-cb * s1 - c2 + cb * s3 + c4,
                         c1 - cb * s2 - c3 + cb * s4,
                         sb * (s1 + s2 + s3 + s4)], axis=-1)


def momentum_jacobian(delta: ArrayLike, *, beta: float = DEFAULT_BETA,
                      h0: float = 1.0) -> FloatArray:
    """Return A = ∂h/∂δ (..., 3, 4) [N·m·s/rad]; column i is CMG i's torque axis g_i × h_i."""
    d, h, cb, sb, (s1, s2, s3, s4), (c1, c2, c3, c4) = _terms(delta, beta, h0)
    rows = [np.stack([-cb * c1, s2, cb * c3, -s4], axis=-1),
            np.stack([-s1, -cb * c2, s3, cb * c4], axis=-1),
            np.stack([sb * c1, sb * c2, sb * c3, sb * c4], axis=-1)]
    return h * np.stack(rows, axis=-2)


def momentum_hessian(delta: ArrayLike, *, beta: float = DEFAULT_BETA,
                     h0: float = 1.0) -> FloatArray:
    """Return H[..., i, j, k] = ∂²h_i/∂δ_j∂δ_k (..., 3, 4, 4), diagonal in (j, k)."""
    d, h, cb, sb, (s1, s2, s3, s4), (c1, c2, c3, c4) = _terms(delta, beta, h0)
    diag = h * np.stack([np.stack([cb * s1, c2, -cb * s3, -c4], axis=-1),
                         np.stack([-c1, cb * s2, c3, -cb * s4], axis=-1),
                         np.stack([-sb * s1, -sb * s2, -sb * s3, -sb * s4], axis=-1)], axis=-2)
    out = np.zeros((*d.shape[:-1], 3, 4, 4))
    idx = np.arange(4)
    out[..., idx, idx] = diag
    return out


__all__ = ["gimbal_angles", "momentum", "momentum_hessian", "momentum_jacobian"]
