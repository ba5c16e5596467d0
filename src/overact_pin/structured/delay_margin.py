"""Frequency-exact delay margin of a tuned loop at an analysis point, on every model.

A delay theta in the loop multiplies the return ratio L(jw) by e^{-j w theta}, which leaves
the magnitude of L unchanged and turns its phase. The loop (stable without delay) stays
stable for every delay below

    DM = min over the crossover frequencies w_c (where L has unit magnitude) of PM(w_c) / w_c,

PM(w_c) = angle(L(j w_c)) + pi wrapped to [0, 2 pi) [rad] (the first delay that puts a
crossover on -1). No Padé approximation is involved: L = 1/S - 1 is evaluated from the exact
closed-loop state space of the sensitivity S at the point, crossovers are bracketed on a dense
log grid and refined by Brent's method to machine precision. A loop with no crossover tolerates
any delay (DM = inf); an unstable closed loop none (DM = 0).

Example
-------
>>> import control, numpy as np
>>> from overact_pin.structured import PI, Sensitivity, tune_structured
>>> G = control.tf([10.0], [1.0, 10.0, 0.0], inputs="u", outputs="y")
>>> res = tune_structured([G, control.summing_junction(["r", "-y"], "e"), PI("K", "e", "u")],
...                       [Sensitivity("y")], inputs=["r"], points=["y"], n_starts=1)
>>> dm = delay_margin(res, "y")
>>> bool(dm.delay[0] > 0), dm.worst_model
(True, 0)
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from ..exceptions import InvalidInput
from .requirements import Sensitivity
from .result import StructuredResult

FloatArray = NDArray[np.float64]


class DelayMargins(NamedTuple):
    """Delay margin of the loop at one point, per certification model.

    Attributes
    ----------
    delay
        (Mc,) largest tolerated delay [s] (inf: no crossover; 0: unstable closed loop).
    crossover
        (Mc,) crossover frequency that sets it [rad/s] (nan when there is none).
    phase_margin
        (Mc,) phase margin at that crossover [deg].
    worst_model
        Index of the model with the smallest delay margin.
    """

    delay: FloatArray
    crossover: FloatArray
    phase_margin: FloatArray
    worst_model: int


def _response(A: FloatArray, B: FloatArray, C: FloatArray, D: FloatArray,
              w: FloatArray) -> NDArray[np.complex128]:
    """SISO C (jw - A)^-1 B + D at the frequencies ``w`` (F,)."""
    n = A.shape[0]
    if not n:
        return np.full(w.size, complex(D[0, 0]))
    X = np.linalg.solve(1j * w[:, None, None] * np.eye(n) - A, np.broadcast_to(B, (w.size, n, 1)))
    return (C @ X)[:, 0, 0] + D[0, 0]


def loop_delay_margin(A: FloatArray, B: FloatArray, C: FloatArray, D: FloatArray,
                      omega: FloatArray) -> tuple[float, float, float]:
    """Delay margin [s], crossover [rad/s], phase margin [deg] from the closed-loop S.

    Parameters
    ----------
    A, B, C, D
        SISO state space of the sensitivity S = 1 / (1 + L) (stable).
    omega
        (F,) increasing grid [rad/s] that brackets every crossover.

    Returns
    -------
    delay, crossover, phase_margin
        ``(inf, nan, nan)`` when the magnitude of L never crosses 1 on the grid.
    """
    def excess(w: float) -> float:  # log of L's magnitude: zero at a crossover
        s = _response(A, B, C, D, np.array([w]))[0]
        return float(np.log(np.abs(1.0 / s - 1.0)))

    S = _response(A, B, C, D, omega)
    g = np.log(np.abs(1.0 / S - 1.0))
    best = (math.inf, math.nan, math.nan)
    for k in np.flatnonzero(np.sign(g[:-1]) * np.sign(g[1:]) <= 0):
        if g[k] == 0.0:
            wc = float(omega[k])
        elif g[k + 1] == 0.0:
            continue  # found at k + 1
        else:
            wc = float(brentq(excess, float(omega[k]), float(omega[k + 1]), xtol=1e-14,
                              rtol=1e-14))
        L = 1.0 / _response(A, B, C, D, np.array([wc]))[0] - 1.0
        pm = float(np.mod(np.angle(L) + math.pi, 2.0 * math.pi))
        if pm / wc < best[0]:
            best = (pm / wc, wc, math.degrees(pm))
    return best


def delay_margin(result: StructuredResult, point: str, *,
                 omega: FloatArray | None = None) -> DelayMargins:
    """Delay margin of a tuned design at the analysis point ``point``, every certification model.

    Parameters
    ----------
    result
        A :func:`~.tune.tune_structured` result with its problem attached.
    point
        An analysis point of the problem (SISO).
    omega
        (F,) grid [rad/s] bracketing the crossovers (default: the problem's grid, four times
        denser, spanning it).

    Returns
    -------
    DelayMargins

    Raises
    ------
    InvalidInput
        The result has no problem (a loaded result), or ``point`` is not an analysis point.

    Example
    -------
    See the module docstring.
    """
    prob = result.problem
    if prob is None:
        raise InvalidInput("this result has no problem attached (loaded or copied): the delay "
                           "margin needs the interconnection", name="result", value=None)
    net = prob.cert_net
    spec = Sensitivity(point).compile(net)
    w = (np.geomspace(prob.omega[0], prob.omega[-1], 4 * prob.omega.size) if omega is None
         else np.sort(np.asarray(omega, dtype=float)))
    if w.ndim != 1 or w.size < 2 or not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise InvalidInput("omega must be a 1-D array of >= 2 finite frequencies > 0 [rad/s]",
                           name="omega", value=w)
    A, B, C, D = net.closed_loop(result.x, spec.w_cols, spec.rows)
    Mc = A.shape[0]
    out = np.empty((3, Mc))
    for j in range(Mc):
        if A.shape[1] and np.max(np.linalg.eigvals(A[j]).real) >= 0.0:
            out[:, j] = (0.0, math.nan, math.nan)
        else:
            out[:, j] = loop_delay_margin(A[j], B[j], C[j], D[j], w)
    return DelayMargins(out[0], out[1], out[2], int(np.argmin(out[0])))


__all__ = ["DelayMargins", "delay_margin", "loop_delay_margin"]
