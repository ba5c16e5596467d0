"""The frequency grid of the structured tuner and the frequency responses of the weights.

:func:`default_omega` spans three decades beyond every fixed time constant, weight and initial
block (:data:`POINTS_PER_DECADE` per decade, three sparse decades below);
:func:`weight_frequency` is W(j omega) of a state-space weight.

Example
-------
>>> import numpy as np
>>> W = (np.array([[-1.0]]), np.array([[1.0]]), np.array([[1.0]]), np.array([[0.0]]))
>>> complex(weight_frequency(W, np.array([1.0]), 1)[0, 0, 0])
(0.5-0.5j)
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from .delay_requirement import DelaySpec
from .interconnect import Interconnection
from .requirements import SS, GainSpec, PoleSpec

#: A compiled requirement.
Spec = GainSpec | PoleSpec | DelaySpec

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

#: Points per decade of the default frequency grid.
POINTS_PER_DECADE = 20


def weight_frequency(w: SS | None, omega: FloatArray, size: int) -> ComplexArray:
    """W(jw) (F, size, size) of state-space weight matrices (identity if ``None``)."""
    if w is None:
        return np.broadcast_to(np.eye(size, dtype=complex), (omega.size, size, size))
    A, B, C, D = w
    g = np.broadcast_to(D, (omega.size, *D.shape)).astype(complex)
    if A.shape[0]:
        s = 1j * omega
        g = g + C @ np.linalg.solve(s[:, None, None] * np.eye(A.shape[0]) - A,
                                    np.broadcast_to(B, (omega.size, *B.shape)))
    return g


def default_omega(net: Interconnection, specs: Sequence[Spec],
                  points_per_decade: int = POINTS_PER_DECADE) -> FloatArray:
    """Log grid [rad/s] spanning three decades beyond the fixed dynamics and weights.

    ``points_per_decade`` from 1e-3 times the slowest to 1e3 times the fastest non-zero pole
    of the fixed components, weights and initial blocks, plus one point per decade for three
    more decades below.
    """
    mags: list[float] = []
    for c in net.components:
        if c.tau > 0:
            mags.append(1.0 / c.tau)
        for j in range(c.n_models):
            if c.A.shape[1]:
                mags.extend(np.abs(np.linalg.eigvals(c.A[j])).tolist())
    for s in specs:
        if isinstance(s, GainSpec):
            for w in (s.w_in, s.w_out):
                if w is not None and w[0].shape[0]:
                    mags.extend(np.abs(np.linalg.eigvals(w[0])).tolist())
    for b in net.blocks:
        a = np.asarray(b.matrices(b.initial)[0], dtype=float)
        if a.size:
            mags.extend(np.abs(np.linalg.eigvals(a)).tolist())
    # integrators (|p| ~ 0 up to rounding) set no scale
    top = max([m for m in mags if math.isfinite(m)], default=1.0)
    pos = [m for m in mags if m > 1e-6 * max(top, 1.0) and math.isfinite(m)]
    lo, hi = (min(pos), max(pos)) if pos else (1.0, 1.0)
    lo, hi = lo * 1e-3, hi * 1e3
    n = max(int(math.ceil(np.log10(hi / lo) * points_per_decade)), 16)
    # three sparse decades further down catch low-frequency plateaus (e.g. ||S/S_des|| at DC)
    return np.r_[lo * np.array([1e-3, 1e-2, 1e-1]), np.geomspace(lo, hi, n)]


__all__ = ["POINTS_PER_DECADE", "Spec", "default_omega", "weight_frequency"]
