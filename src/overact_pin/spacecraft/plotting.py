"""Figures of slews, in the style of paper Fig 12 (runs side by side over time).

Example
-------
>>> import numpy as np
>>> from overact_pin.spacecraft import build_spacecraft, simulate_slew, Slew, PseudoInverse
>>> sc = build_spacecraft()
>>> res = simulate_slew(sc, PseudoInverse(h0=sc.h0), Slew([1, 0, 0], 0.1), duration=0.2)
>>> len(plot_slews(res).axes)
4
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..plots import _pyplot

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def plot_attitude_design(design: Any, fig: Figure | None = None) -> Figure:
    """Draw an :class:`~overact_pin.spacecraft.design.AttitudeDesign` like paper Fig 11.

    Left: ``|S(jω)|`` at every vertex of the (t1, t2, ρ) box and the template ``|S_des(jω)|``;
    right: ``|T_w→z(jω)|`` and the small-gain bound 1/c_max (:meth:`AttitudeDesign.responses`).
    """
    from .design import sensitivity_template

    if fig is None:
        fig = _pyplot().figure(figsize=(10, 4), layout="constrained")
    ax_s, ax_t = fig.subplots(1, 2)
    w = np.logspace(-3, 3, 400)
    S, T = design.responses(w)
    tpl = sensitivity_template(design.omega_d, design.zeta)
    S_des = np.abs(np.asarray(tpl(1j * w), dtype=complex))
    for row in S:
        ax_s.loglog(w, row, color="C0", lw=0.8, alpha=0.7)
    ax_s.loglog(w, S_des, "k--", label="template |S_des|")
    ax_s.set_title(f"|S| over the box (γ = {design.gamma:.4f})")
    for row in T:
        ax_t.loglog(w, row, color="C1", lw=0.8, alpha=0.7)
    if design.c_max > 0:
        ax_t.axhline(1.0 / design.c_max, color="k", ls="--", label="bound 1/c_max")
    ax_t.set_title("|T_w→z| over the box")
    for ax in (ax_s, ax_t):
        ax.set_xlabel("ω [rad/s]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(loc="lower right")
    return fig


def plot_slews(*results: Any, fig: Figure | None = None) -> Figure:
    """Draw slews (:class:`~overact_pin.spacecraft.slew.SlewResult`) side by side.

    Four panels over time: pointing error [deg] (log scale, with the completion tolerance),
    gimbal rates max_i ‖δ̇_i‖ [rad/s] with the rate limit, torque error ‖A δ̇_d − ḣ_d‖ [N·m],
    and det(AAᵀ)/h0⁶ (log scale: the singularity measure). The legend gives each run's slew time.
    """
    if not results:
        from ..exceptions import InvalidInput

        raise InvalidInput("plot_slews() needs at least one SlewResult", name="results",
                           value=results)
    if fig is None:
        fig = _pyplot().figure(figsize=(11, 7), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    ax_err, ax_rate, ax_terr, ax_det = axes[0, 0], axes[0, 1], axes[1, 0], axes[1, 1]
    tiny = 1e-16
    for i, res in enumerate(results):
        color = f"C{i}"
        done = (f"slew {res.slew_time:.3g} s" if res.completed
                else f"not complete, {res.final_error_deg:.3g}° left")
        ax_err.semilogy(res.t, np.maximum(res.pointing_error_deg, tiny), color=color,
                        label=f"{res.steering}: {done}")
        ax_rate.plot(res.t, np.abs(res.delta_dot).max(axis=1), color=color,
                     label=f"{res.steering}: saturated {100 * res.saturation_fraction:.3g} %")
        ax_terr.plot(res.t[:-1], res.torque_error, color=color, lw=1.0, label=res.steering)
        ax_det.semilogy(res.t, np.maximum(res.det_aat, tiny), color=color,
                        label=f"{res.steering}: min {res.min_det_aat:.2g}")
    first = results[0]
    ax_err.axhline(first.tolerance_deg, color="k", ls=":", lw=1.0, label="tolerance")
    ax_rate.axhline(first.rate_limit, color="k", ls="--", lw=1.0, label="rate limit")
    ax_err.set_ylabel("pointing error [deg]")
    ax_rate.set_ylabel("max |gimbal rate| [rad/s]")
    ax_terr.set_ylabel("torque error [N m]")
    ax_det.set_ylabel("det(A Aᵀ) / h0⁶")
    for ax in (ax_terr, ax_det):
        ax.set_xlabel("t [s]")
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"slew {first.slew}; {first.controller}")
    return fig


__all__ = ["plot_attitude_design", "plot_slews"]
