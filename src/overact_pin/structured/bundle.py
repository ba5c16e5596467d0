"""Proximal bundle polish of a local solution (Apkarian & Noll 2006, §4).

BFGS on the max function (:mod:`.solver`) can stall a few 1e-7 above a minimum where several
pieces are active (two models, two peaks of one model, a peak and a hard bound): its line
searches only meet the kink. :func:`bundle_polish` continues from there with proximal steps on
a cutting-plane model built from the subgradients of every peak near the worst value
(:func:`pieces`), at the current point and at the trial points (null steps), downshifted to
stay below a nonconvex function; each step is a small QP (:func:`.solver.proximal_step`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .solver import Piece, proximal_step

if TYPE_CHECKING:
    from .problem import StructuredProblem

FloatArray = NDArray[np.float64]

# Proximal bundle steps that end the final polish (solver.proximal_step): iterations, the
# pieces taken (within this fraction of the worst value), the initial prox parameter.
_BUNDLE_ITER = 40
_BUNDLE_NEAR = 1e-3
_BUNDLE_TAU = 1e-3
_BUNDLE_CUTS = 20
_BUNDLE_SHIFT = 1.0


def pieces(prob: StructuredProblem, x: FloatArray, idx: list[int],
           floor: float = -math.inf) -> list[Piece]:
    """Return (value, gradient) of every peak of the requirements ``idx`` near their worst value.

    Each model's largest peak and every other refined peak (:attr:`.engine.Engine.pieces`)
    within ``_BUNDLE_NEAR`` of the worst value (and above ``floor``).
    """
    evs = [e.evaluate(x) for e in prob.engines]
    top = max(float(ev.values[idx].max()) for ev in evs)
    cut = max(top - _BUNDLE_NEAR * max(abs(top), 1e-12), floor)
    out: list[Piece] = []
    for e, ev in zip(prob.engines, evs, strict=True):
        for i in idx:
            for jm in np.flatnonzero(ev.values[i] >= cut).tolist():
                out.append((float(ev.values[i, jm]),
                            e.gradient(x, i, jm, float(ev.peaks[i, jm]))))
        gi, mods, best, w = e.pieces
        for c in range(gi.size):
            i, j = int(gi[c]), int(mods[c])
            if (i in idx and best[c] >= cut
                    and not abs(w[c] - ev.peaks[i, j]) <= 1e-9 * w[c]):
                out.append((float(best[c]), e.gradient(x, i, j, float(w[c]), cached=False)))
    return out

def bundle_polish(prob: StructuredProblem, x: FloatArray, f: float, *,
                  iterations: int = _BUNDLE_ITER) -> tuple[FloatArray, float, int]:
    """Proximal bundle iterations from ``x`` (value ``f``); returns (x, value, calls).

    At most ``iterations`` proximal steps (serious or null).

    The model keeps the cuts (linearisations) of every peak near the worst value at the
    current point and at the last trial points (a rejected trial point adds its cuts: a
    null step), downshifted to stay below the function for a nonconvex objective
    (Apkarian & Noll 2006, "Nonsmooth H-infinity synthesis", §4).
    """
    if not np.isfinite(f):
        return x, f, 0
    lo, hi = prob.lower, prob.upper
    tau, calls = _BUNDLE_TAU, 0
    soft_idx, hard_idx = ((prob.soft_idx, prob.hard_idx) if prob.soft_idx else
                          (prob.hard_idx, []))
    mu = prob.mu if prob.soft_idx else 0.0
    scale = np.where(np.abs(x) > 1e-8, np.abs(x), 1e-8)

    def cuts_at(y: FloatArray) -> tuple[list[tuple[FloatArray, Piece]],
                                       list[tuple[FloatArray, Piece]]]:
        s_ = [(y, pc) for pc in pieces(prob, y, soft_idx)]
        h_ = ([(y, pc) for pc in pieces(prob, y, hard_idx, floor=prob.target - 0.05)]
              if hard_idx else [])
        return s_, h_

    def shifted(cuts: list[tuple[FloatArray, Piece]], top: float) -> list[Piece]:
        out = []
        for y, (v, g) in cuts:
            dz = (x - y) / scale
            out.append((min(v + float(g @ (x - y)), top - _BUNDLE_SHIFT * float(dz @ dz))
                        if np.any(dz) else v, g))
        return out

    soft_cuts, hard_cuts = cuts_at(x)
    calls += 1
    for _ in range(iterations):
        fs = max(v for y, (v, _) in soft_cuts if y is x or np.array_equal(y, x))
        hs = [v for y, (v, _) in hard_cuts if np.array_equal(y, x)]
        soft = shifted(soft_cuts, fs)
        hard = shifted(hard_cuts, max(hs) if hs else prob.target)
        d, pred = proximal_step(soft, hard, mu, prob.target, tau, x, scale, lo, hi)
        if not np.any(d):
            break
        if not pred > 1e-14 * (1.0 + abs(f)):  # no model decrease at this prox size
            tau *= 0.25
            if tau < 1e-12:
                break
            continue
        xt = x + d
        ft = prob.value(xt)
        calls += 1
        if not np.isfinite(ft):
            tau *= 0.25
            continue
        st, ht = cuts_at(xt)
        if ft <= f - 0.1 * pred:  # serious step
            x, f, tau = xt, ft, min(2.0 * tau, 1.0)
            soft_cuts = (soft_cuts + st)[-_BUNDLE_CUTS:]
            hard_cuts = (hard_cuts + ht)[-_BUNDLE_CUTS:]
        else:  # null step: the trial point's cuts improve the model
            soft_cuts = (soft_cuts + st)[-_BUNDLE_CUTS:]
            hard_cuts = (hard_cuts + ht)[-_BUNDLE_CUTS:]
            tau *= 0.5
            if tau < 1e-12:
                break
        # the current point's own cuts stay in the bundle
        if not any(np.array_equal(y, x) for y, _ in soft_cuts):
            s0, h0 = cuts_at(x)
            soft_cuts, hard_cuts = soft_cuts + s0, hard_cuts + h0
    return x, f, calls


__all__ = ["bundle_polish", "pieces"]
