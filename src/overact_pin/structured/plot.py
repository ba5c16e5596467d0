"""Plots of a structured design: every requirement against its bound (like MATLAB's viewGoal).

Frequency-domain requirements are drawn normalised: sigma_max of the weighted transfer divided
by its bound, one line per certification model, against the level 1 (met below it), with the
worst model highlighted and the certified peak marked. Pole requirements are drawn as pole
maps with the limits (decay, damping cone, natural frequency).

Example
-------
>>> import matplotlib
>>> matplotlib.use("Agg")
>>> import control
>>> from overact_pin.structured import PI, Sensitivity, tune_structured
>>> G = control.tf([10.0], [1.0, 10.0, 0.0], inputs="u", outputs="y")
>>> res = tune_structured([G, control.summing_junction(["r", "-y"], "e"), PI("K", "e", "u")],
...                       [Sensitivity("y")], inputs=["r"], points=["y"], n_starts=1)
>>> len(res.plot().axes)
1
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .result import StructuredResult


def plot_requirements(result: StructuredResult, *, omega: Any = None, ncols: int = 2,
                      figsize: tuple[float, float] | None = None) -> Figure:
    """Draw every requirement of ``result`` against its bound, one axis each.

    Parameters
    ----------
    result
        A :class:`~.result.StructuredResult` with its problem attached.
    omega
        Frequencies [rad/s] (default: the optimisation grid).
    ncols
        Columns of the axes grid.
    figsize
        Figure size [in].

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    from .delay_requirement import DelaySpec
    from .requirements import PoleSpec

    prob = result.problem
    n = len(result.labels)
    cols = min(ncols, n)
    rows = int(math.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=figsize or (5.0 * cols, 3.6 * rows),
                             squeeze=False)
    for ax in axes.ravel()[n:]:
        ax.remove()
    for i, ax in enumerate(axes.ravel()[:n]):
        kind = "hard" if result.hard[i] else "soft"
        ax.set_title(f"{result.labels[i]} ({kind}): {result.values[i].max():.4g}", fontsize=9)
        spec = prob.specs[i] if prob is not None else None
        if isinstance(spec, PoleSpec) and prob is not None:
            ev = np.linalg.eigvals(prob.cert_net.closed_loop(result.x)[0]).ravel()
            for e in ev:
                ax.plot(e.real, e.imag, "x", color="C0", ms=4)
            if spec.min_decay > 0:
                ax.axvline(-spec.min_decay, color="C3", ls="--", label="min decay")
            if spec.min_damping > 0:
                lim = ax.get_ylim()
                y = np.array([0.0, max(abs(lim[0]), abs(lim[1]))])
                slope = math.sqrt(1 - spec.min_damping**2) / spec.min_damping
                for sgn in (1, -1):
                    ax.plot(-y / slope, sgn * y, color="C3", ls=":")
            ax.set_xlabel("Re [rad/s]")
            ax.set_ylabel("Im [rad/s]")
            continue
        if isinstance(spec, DelaySpec):
            v = result.values[i]
            dm = np.where(v > 0, spec.min_delay / np.where(v > 0, v, 1.0), np.inf)
            ax.bar(np.arange(dm.size), np.where(np.isfinite(dm), dm, 0.0), color="0.6")
            ax.axhline(spec.min_delay, color="k", ls="--", lw=1.0, label="min delay")
            ax.set_xlabel("certification model")
            ax.set_ylabel("delay margin [s]")
            continue
        w, sv = result.frequency_response(i, omega)
        worst = result.worst_model[i]
        for j in range(sv.shape[0]):
            ax.semilogx(w, sv[j], color="C3" if j == worst else "0.6",
                        lw=1.6 if j == worst else 0.6, zorder=3 if j == worst else 2)
        ax.axhline(1.0, color="k", ls="--", lw=1.0, label="bound")
        pk = result.peak_omega[i, worst]
        if np.isfinite(pk) and 0 < pk < np.inf:
            ax.plot([pk], [result.values[i, worst]], "o", color="C3", ms=4)
        ax.set_xlabel("frequency [rad/s]")
        ax.set_ylabel("normalised gain [-]")
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    return fig


__all__ = ["plot_requirements"]
