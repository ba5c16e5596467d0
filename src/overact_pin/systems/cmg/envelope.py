"""The momentum envelope: the maximal momentum in each direction (closed form).

Example
-------
>>> round(envelope([0, 0, 1]).support, 6)   # 4 h0 sin β
3.26576
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..._validation import FloatArray, as_array, positive
from ...exceptions import InvalidInput
from .closed_form import momentum
from .parameters import DEFAULT_BETA, gimbal_axes, spin_axes_at_zero


class EnvelopePoint(NamedTuple):
    """The momentum envelope in one direction (the saturation surface's supporting point).

    Attributes
    ----------
    support
        max over δ of u·h(δ) [N·m·s] = h0 Σ_i √(1 − (u·g_i)²).
    delta
        (4,) gimbal angles [rad] reaching it (each rotor's momentum turned towards u).
    h
        (3,) momentum there [N·m·s].
    """

    support: float
    delta: FloatArray
    h: FloatArray


def envelope(u: ArrayLike, *, beta: float = DEFAULT_BETA, h0: float = 1.0) -> EnvelopePoint:
    """Return the maximal momentum along the unit direction ``u`` (3,) (closed form).

    Each rotor's momentum h_i turns in the plane ⟂ g_i; u·h_i is maximal when h_i points along
    u's projection on that plane: δ_i = atan2(u·(g_i × s_i), u·s_i), u·h_i = h0 ‖u − (u·g_i)g_i‖.

    Example
    -------
    >>> round(envelope([0, 0, 1]).support, 6)   # 4 h0 sin β
    3.26576
    >>> round(envelope([1, 0, 0]).support, 6)   # 2 h0 (1 + cos β)
    3.15486
    """
    uu = as_array(u, "u", (3,))
    norm = float(np.linalg.norm(uu))
    if norm == 0.0:
        raise InvalidInput("u = (0, 0, 0), expected a non-zero direction", name="u", value=uu)
    uu = uu / norm
    hh = positive(h0, "h0")
    g, s = gimbal_axes(beta), spin_axes_at_zero(beta)
    t = np.cross(g, s)
    delta = np.arctan2(t @ uu, s @ uu)
    h = momentum(delta, beta=beta, h0=hh)
    return EnvelopePoint(float(uu @ h), delta, h)


def envelope_axes(*, beta: float = DEFAULT_BETA, h0: float = 1.0) -> dict[str, float]:
    """Return the envelope support [N·m·s] along ±x, ±y, ±z (keys ``"+x"``, ..., ``"-z"``).

    Closed forms: 2 h0 (1 + cos β) along ±x and ±y, 4 h0 sin β along ±z.
    """
    out = {}
    for k, axis in enumerate("xyz"):
        for sign in (1.0, -1.0):
            u = np.zeros(3)
            u[k] = sign
            out[("+" if sign > 0 else "-") + axis] = envelope(u, beta=beta, h0=h0).support
    return out


__all__ = ["EnvelopePoint", "envelope", "envelope_axes"]
