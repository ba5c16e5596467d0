"""Delay margin as a requirement: frequency-exact, in the optimisation and in the certification.

:class:`DelayMargin` compiles to a :class:`DelaySpec` (the sensitivity S at the point); its
value on a model is ``min_delay / DM`` with DM = min over the crossovers w_c of L = 1/S - 1
of PM(w_c) / w_c. :func:`sampled_delay_values` is the optimisation's evaluation: crossovers
bracketed on the engine's grid, refined by regula falsi (Illinois) on the exact response at
arbitrary frequencies, all models and brackets at once. The certification uses the
independent state-space computation of :func:`~.delay_margin.loop_delay_margin` (Brent's
method), so no Padé approximation enters either.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..exceptions import InvalidInput
from .interconnect import Interconnection
from .requirements import GainSpec, Requirement, Sensitivity, _positive

if TYPE_CHECKING:
    from .engine import Engine

FloatArray = NDArray[np.float64]

#: Regula-falsi iterations of the crossover refinement (it stops earlier once converged).
_CROSSING_ITER = 40


@dataclass(frozen=True)
class DelaySpec:
    """A compiled delay-margin requirement (internal): the sensitivity at the point."""

    label: str
    hard: bool
    sensitivity: GainSpec
    min_delay: float


@dataclass(frozen=True)
class DelayMargin(Requirement):
    """Delay margin at a SISO analysis point: the loop tolerates any delay up to ``min_delay``.

    Value: ``min_delay / DM`` (<= 1 when met), with DM = min over the crossovers w_c of the
    loop L = 1/S - 1 of PM(w_c) / w_c, computed frequency-exactly (a delay turns the phase of
    L by w theta and leaves its magnitude: no Padé approximation). In the optimisation the
    crossovers are bracketed on the frequency grid and refined by regula falsi on the exact
    response; the certification finds them with Brent's method on the closed-loop state space
    (:func:`~.delay_margin.loop_delay_margin`). A loop with no crossover has value 0.

    Parameters
    ----------
    point
        A SISO analysis point.
    min_delay
        Required delay margin [s] (> 0).

    Example
    -------
    >>> DelayMargin("u", min_delay=0.05, hard=True).label
    'delay margin at u'
    """

    point: str = ""
    min_delay: float = 0.0

    def _default_label(self) -> str:
        return f"delay margin at {self.point}"

    def compile(self, net: Interconnection) -> DelaySpec:  # noqa: D102
        if not isinstance(self.point, str):
            raise InvalidInput(f"{self.label}: point = {self.point!r}, expected one SISO "
                               "analysis point", name="point", value=self.point)
        d = _positive(self.min_delay, f"{self.label}: min_delay")
        return DelaySpec(self.label, self.hard, Sensitivity(self.point).compile(net), d)


def _log_gain(S: NDArray[np.complex128]) -> tuple[FloatArray, NDArray[np.complex128]]:
    with np.errstate(divide="ignore", invalid="ignore"):
        L = 1.0 / S - 1.0
        return np.log(np.abs(L)), L


def sampled_delay_values(eng: Engine, x: FloatArray, min_delay: float
                         ) -> tuple[FloatArray, FloatArray]:
    """Values ``min_delay / DM`` (M,) and the critical crossovers (M,) [rad/s] at ``x``.

    ``eng`` holds the sensitivity of the :class:`DelaySpec` as its only requirement (module
    docstring). A model without crossover has value 0 (and crossover nan).
    """
    S = eng.transfer(x, 0)[..., 0, 0]  # (M, F)
    g, _ = _log_gain(S)
    M = g.shape[0]
    values, wc = np.zeros(M), np.full(M, math.nan)
    jj, kk = np.nonzero((np.sign(g[:, :-1]) * np.sign(g[:, 1:]) <= 0) & np.isfinite(g[:, :-1])
                        & np.isfinite(g[:, 1:]))
    if jj.size == 0:
        return values, wc
    lw = np.log(eng.omega)
    a, b = lw[kk].copy(), lw[kk + 1].copy()
    ga, gb = g[jj, kk].copy(), g[jj, kk + 1].copy()
    c, gc = a.copy(), ga.copy()
    for _ in range(_CROSSING_ITER):  # Illinois: regula falsi that halves a stale end
        den = gb - ga
        c = np.where(den != 0, b - gb * (b - a) / np.where(den != 0, den, 1.0), a)
        gc, _ = _log_gain(eng.spec_at(x, 0, jj, np.exp(c))[0][:, 0, 0])
        same = np.sign(gc) == np.sign(gb)
        a, ga = np.where(same, a, b), np.where(same, ga * 0.5, gb)
        b, gb = c, gc
        if float(np.max(np.abs(gc))) < 1e-13:
            break
    _, L = _log_gain(eng.spec_at(x, 0, jj, np.exp(c))[0][:, 0, 0])
    pm = np.mod(np.angle(L) + math.pi, 2.0 * math.pi)
    w = np.exp(c)
    dm = pm / w
    for j in range(M):
        sel = np.flatnonzero(jj == j)
        if sel.size:
            k = sel[int(np.argmin(dm[sel]))]
            values[j] = min_delay / dm[k] if dm[k] > 0 else math.inf
            wc[j] = w[k]
    return values, wc


__all__ = ["DelayMargin", "DelaySpec", "sampled_delay_values"]
