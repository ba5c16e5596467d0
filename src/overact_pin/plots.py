"""Every figure of overact_pin (matplotlib), kept apart from the computations.

Result objects' ``.plot()`` methods delegate here. Each function takes the result (and an
optional matplotlib ``Axes`` or ``Figure``), draws, and returns the ``Figure``; nothing is shown
or saved here (the CLI and pipeline save figures with :func:`save_figure`).

The figures of ``overact-pin reproduce`` (paper Fig 5, 6, 8, 9, 11, 12) have fixed margins
(:class:`Margins`, in inches, with room for tick labels of up to 7 characters) instead of a
layout engine: a layout engine makes ``savefig`` draw the figure twice and measure every tick
label twice more, which was half the cost of writing the run's figures.
``tests/test_plots.py`` checks that every label, title and legend still fits in its figure and
overlaps no other axes.

Why over 500 lines: this is the package's one room for figures, one function per figure
sharing the margins and styles above; split per stage, they would each import them back.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

if TYPE_CHECKING:
    from matplotlib.figure import Figure


#: Backends that need a display (matplotlib's GUI backends).
_GUI_BACKENDS = ("tk", "qt", "gtk", "wx", "macosx")


def _pyplot() -> Any:
    """Import pyplot lazily; switch a GUI backend to Agg only when there is no display.

    Jupyter's inline backend (``module://...``) and every non-GUI backend are left alone, so
    ``result.plot()`` shows in a headless notebook server.
    """
    backend = matplotlib.get_backend().lower()
    if not os.environ.get("DISPLAY") and backend.startswith(_GUI_BACKENDS):
        try:
            matplotlib.use("Agg")
        except Exception:  # noqa: BLE001 - a backend already in use stays
            pass
    import matplotlib.pyplot as plt

    return plt


def new_figure(nrows: int = 1, ncols: int = 1, **kwargs: Any) -> tuple[Figure, Any]:
    """Return ``(fig, axes)`` from :func:`matplotlib.pyplot.subplots` with constrained layout."""
    plt = _pyplot()
    kwargs.setdefault("layout", "constrained")
    return plt.subplots(nrows, ncols, **kwargs)


@dataclass(frozen=True)
class Margins:
    """Fixed margins of a figure (for tick labels, axis labels, titles) and gaps of its grid [in].

    ``wgap``/``hgap`` separate the columns/rows of the figure's grid.
    """

    left: float
    right: float
    bottom: float
    top: float
    wgap: float = 0.0
    hgap: float = 0.0

    def figure(self, figsize: tuple[float, float], nrows: int = 1, ncols: int = 1) -> Figure:
        """Return an empty pyplot figure of ``figsize`` [in] with these margins.

        ``fig.subplots`` and ``fig.add_gridspec`` of an ``nrows`` × ``ncols`` grid then place
        the axes; no layout engine runs when it is drawn.

        Example
        -------
        >>> fig = Margins(0.5, 0.5, 0.5, 0.5, wgap=1.0).figure((5.0, 3.0), ncols=2)
        >>> [round(float(a.get_position().width) * 5.0, 6) for a in fig.subplots(1, 2)]
        [1.5, 1.5]
        >>> _pyplot().close(fig)
        """
        width, height = figsize
        fig = _pyplot().figure(figsize=figsize)
        # matplotlib's wspace/hspace: the gap as a fraction of the mean cell width/height
        cell_w = (width - self.left - self.right - (ncols - 1) * self.wgap) / ncols
        cell_h = (height - self.bottom - self.top - (nrows - 1) * self.hgap) / nrows
        fig.subplots_adjust(left=self.left / width, right=1.0 - self.right / width,
                            bottom=self.bottom / height, top=1.0 - self.top / height,
                            wspace=self.wgap / cell_w, hspace=self.hgap / cell_h)
        return fig


#: The fixed margins of the run's figures (see the module docstring).
MARGINS: dict[str, Margins] = {
    "pareto": Margins(left=0.95, right=0.2, bottom=0.55, top=0.35),
    "open_loop": Margins(left=0.95, right=0.1, bottom=0.55, top=0.35, wgap=0.95, hgap=0.35),
    "identification_params": Margins(left=0.95, right=0.1, bottom=0.55, top=0.35, wgap=0.95),
    "identification_worst": Margins(left=0.95, right=0.1, bottom=0.55, top=0.35, hgap=0.2),
    "hinf_design": Margins(left=1.05, right=0.1, bottom=0.55, top=0.55, hgap=0.4),
    "closed_loop": Margins(left=0.95, right=0.1, bottom=0.55, top=0.55, wgap=0.95, hgap=0.35),
}


def save_figure(fig: Figure, path: str | os.PathLike[str], *, dpi: int = 120) -> Path:
    """Save ``fig`` as PNG atomically and close it; return the path."""
    import io

    from ._io import atomic_write_bytes

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    _pyplot().close(fig)
    return atomic_write_bytes(path, buf.getvalue())


# --- Stage 2: allocators / kinematic simulation -----------------------------------------------
def plot_kinematic(result: Any, fig: Figure | None = None) -> Figure:
    """Plot a kinematic-model simulation: the output path and the joint rates.

    ``result`` is a :class:`~overact_pin.kinematic.KinematicResult`. Left: the end-effector
    path in the plane (m = 2; m = 1 against time) or in 3-D (m = 3), start and end marked.
    Right: the allocator's joint rates q̇_d [rad/s] against time.
    """
    import numpy as np

    if fig is None:
        fig = _pyplot().figure(figsize=(10, 4.5), layout="constrained")
    y = np.asarray(result.y)
    m = y.shape[1]
    if m == 3:
        ax_path = fig.add_subplot(1, 2, 1, projection="3d")
        ax_path.plot(y[:, 0], y[:, 1], y[:, 2], lw=1.2)
        ax_path.scatter(*y[0], color="k", s=15, label="start")
        ax_path.scatter(*y[-1], color="r", s=15, label="end")
        ax_path.set_zlabel("y₃ [m]")
    else:
        ax_path = fig.add_subplot(1, 2, 1)
        px, py = (y[:, 0], y[:, 1]) if m >= 2 else (result.t, y[:, 0])
        ax_path.plot(px, py, lw=1.2)
        ax_path.plot(px[:1], py[:1], "ko", ms=4, label="start")
        ax_path.plot(px[-1:], py[-1:], "ro", ms=4, label="end")
        if m >= 2:
            ax_path.set_aspect("equal", adjustable="datalim")
        ax_path.grid(True, alpha=0.3)
    ax_path.set_xlabel("y₁ [m]" if m >= 2 else "t [s]")
    ax_path.set_ylabel("y₂ [m]" if m >= 2 else "y₁ [m]")
    ax_path.legend(fontsize=8)
    ax_path.set_title("end-effector path")
    ax_rate = fig.add_subplot(1, 2, 2)
    qdot = np.asarray(result.qdot_d)
    for j in range(qdot.shape[1]):
        ax_rate.step(result.t[:-1], qdot[:, j], where="post", lw=1.0, label=f"q̇_d{j + 1}")
    ax_rate.set_xlabel("t [s]")
    ax_rate.set_ylabel("q̇_d [rad/s]")
    ax_rate.legend(fontsize=8, ncol=2)
    ax_rate.grid(True, alpha=0.3)
    ax_rate.set_title("joint rates")
    fig.suptitle(f"Kinematic model, {result.allocator} on {result.robot} (Ts = {result.ts:g} s)")
    return fig


# --- Stage 3: open loop and tuning (paper Fig 5, 6) -------------------------------------------
def _direction_axis(directions: Any) -> tuple[Any, str]:
    """Abscissa of per-direction plots: θ [deg] in the plane, else the direction index."""
    import numpy as np

    d = np.asarray(directions)
    if d.shape[1] == 2:
        return np.degrees(np.mod(np.arctan2(d[:, 1], d[:, 0]), 2 * np.pi)), "direction θ [deg]"
    return np.arange(d.shape[0]), "direction index"


def plot_open_loop(result: Any, fig: Figure | None = None) -> Figure:
    """Paper Fig 6: deviation and time to saturation per direction, and the end-effector paths.

    ``result`` is an :class:`~overact_pin.open_loop.OpenLoopResult`. Left: the largest
    instantaneous deviation [deg] per direction (top) and the time to saturation [s] (bottom;
    red crosses at the penalty time where the saturation is not reached, with the count of each
    end reason, open squares where a joint limit ended it). Right: the paths of the end effector
    in the first two output coordinates with the saturation circle (radius rule) or the
    saturation point along each direction (envelope rule), the worst-deviation manoeuvre in
    red.
    """
    import numpy as np

    if fig is None:
        fig = MARGINS["open_loop"].figure((11, 5.5), 2, 2)
    grid = fig.add_gridspec(2, 2, width_ratios=(1.3, 1.0))
    ax_dev = fig.add_subplot(grid[0, 0])
    ax_time = fig.add_subplot(grid[1, 0], sharex=ax_dev)
    ax_path = fig.add_subplot(grid[:, 1])
    x, xlabel = _direction_axis(result.directions)
    worst = result.worst_direction
    ax_dev.plot(x, result.deviation_deg, "o-", ms=3)
    ax_dev.plot([x[worst]], [result.deviation_deg[worst]], "r*", ms=12,
                label=f"max {result.max_deviation_deg:.3g}°")
    ax_dev.set_ylabel("max deviation [deg]")
    ax_dev.legend(fontsize=8)
    ax_dev.grid(True, alpha=0.3)
    reached = np.asarray(result.reached, dtype=bool)
    ax_time.plot(x, result.time_to_saturation, "o-", ms=3, color="C2",
                 label=f"mean {result.mean_time_to_saturation:.3g} s")
    reasons = np.asarray(result.end_reason)
    limited = reasons == "joint_limit"
    if limited.any():
        ax_time.plot(x[limited], result.time_to_saturation[limited], "s", ms=7, mfc="none",
                     color="C1", label=f"joint limit ({int(limited.sum())})")
    if not reached.all():
        why = ", ".join(f"{int(np.sum(reasons[~reached] == r))} {r}"
                        for r in ("stall", "t_max", "failed") if np.any(reasons[~reached] == r))
        ax_time.plot(x[~reached], result.time_to_saturation[~reached], "rx", ms=8,
                     label=f"not reached ({why}): penalty {result.suite.penalty_time:g} s")
    ax_time.set_xlabel(xlabel)
    ax_time.set_ylabel("time to saturation [s]")
    ax_time.legend(fontsize=8)
    ax_time.grid(True, alpha=0.3)
    base = np.asarray(result.base_output, dtype=float)
    for i in range(result.y.shape[0]):
        k = int(result.n_steps[i]) + 1
        path = result.y[i, :k]
        if path.shape[1] == 1:
            path = np.column_stack([path[:, 0], np.zeros(k)])
        ax_path.plot(path[:, 0], path[:, 1], color="r" if i == worst else "C0",
                     lw=1.6 if i == worst else 0.8, zorder=3 if i == worst else 2)
    if result.y.shape[2] >= 2 and result.saturation_rule == "envelope":
        ends = (result.y[:, 0, :2]
                + np.asarray(result.saturation_distance)[:, None] * result.directions[:, :2])
        ax_path.plot(ends[:, 0], ends[:, 1], "k+", ms=7,
                     label="saturation along each d (envelope)")
        ax_path.set_aspect("equal", adjustable="datalim")
    elif result.y.shape[2] >= 2:
        phi = np.linspace(0.0, 2 * np.pi, 200)
        r = result.saturation_radius
        ax_path.plot(base[0] + r * np.cos(phi), base[1] + r * np.sin(phi), "k--", lw=0.8,
                     label=f"saturation |y − y_base| = {r:.3g} m")
        ax_path.set_aspect("equal", adjustable="datalim")
    ax_path.plot(result.y[:, 0, 0], result.y[:, 0, 1] if result.y.shape[2] > 1 else 0.0,
                 "ko", ms=4, label="start")
    ax_path.set_xlabel("y₁ [m]")
    ax_path.set_ylabel("y₂ [m]")
    ax_path.legend(fontsize=8, loc="upper right")
    ax_path.grid(True, alpha=0.3)
    fig.suptitle(f"Open loop, {result.allocator} on {result.robot} "
                 f"(V = {result.suite.speed:g} m/s, N = {len(x)} directions)")
    return fig


def plot_pareto(result: Any, fig: Figure | None = None) -> Figure:
    """Paper Fig 5: every evaluated individual, the Pareto front and the chosen design point.

    ``result`` is a :class:`~overact_pin.tuning.TuningResult`. Feasible individuals are
    coloured by generation, infeasible ones are grey crosses; deviation on a log axis.
    """
    import numpy as np

    if fig is None:
        fig = MARGINS["pareto"].figure((7, 5))
    ax = fig.subplots()
    ind = result.individuals
    ok = np.asarray(ind.feasible, dtype=bool)
    crit = np.asarray(ind.criteria)
    if (~ok).any():
        ax.plot(crit[~ok, 0], crit[~ok, 1], "x", color="0.6", ms=5,
                label=f"infeasible ({int((~ok).sum())})")
    if ok.any():
        sc = ax.scatter(crit[ok, 0], crit[ok, 1], c=ind.generation[ok], cmap="viridis", s=14,
                        label=f"feasible ({int(ok.sum())})")
        fig.colorbar(sc, ax=ax, label="generation")
    front = crit[np.asarray(result.front_index, dtype=int)]
    if len(front):
        ax.step(front[:, 0], front[:, 1], "r-", where="post", lw=1.2,
                label=f"Pareto front ({len(front)})")
        ax.plot(front[:, 0], front[:, 1], "ro", ms=4, mfc="none")
    if result.chosen_index >= 0:
        c = crit[result.chosen_index]
        ax.plot([c[0]], [c[1]], "*", color="gold", mec="k", ms=16,
                label=f"chosen: {c[0]:.3g}°, {c[1]:.3g} s")
    ax.set_xscale("log")
    ax.set_xlabel("max deviation [deg]")
    ax.set_ylabel("mean time to saturation [s]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"NSGA-II on {result.robot}: {result.generations} generations × "
                 f"{result.population} individuals")
    return fig


# --- Stage 4: identification and H-infinity (paper Fig 8, 9, 11) ------------------------------
def plot_identification_params(ident: Any, fig: Figure | None = None) -> Figure:
    """Paper Fig 8: identified t1 and t2 (and ``|c|``) per direction, with nominal and bounds.

    ``ident`` is an :class:`~overact_pin.identification.Identification`.
    """
    import numpy as np

    if fig is None:
        fig = MARGINS["identification_params"].figure((12, 3.6), 1, 3)
    axes = fig.subplots(1, 3)
    x, xlabel = _direction_axis(ident.directions)
    rows = (
        ("t1", ident.t1, ident.t1_nominal, ident.t1_bounds, "t1 [1/s]"),
        ("t2", ident.t2, ident.t2_nominal, ident.t2_bounds, "t2 [1/s]"),
    )
    for ax, (name, vals, nom, (lo, hi), ylabel) in zip(axes[:2], rows, strict=True):
        ax.plot(x, vals, "o-", ms=3, label=f"{name} per direction")
        ax.axhline(nom, color="k", ls="--", lw=1, label=f"nominal (mean) {nom:.3g}")
        ax.axhspan(lo, hi, color="C0", alpha=0.12, label=f"bounds [{lo:.3g}, {hi:.3g}]")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
    ax = axes[2]
    ax.plot(x, np.abs(ident.c), "o-", ms=3, color="C1", label="|c| per direction")
    w = ident.worst_direction
    ax.plot([x[w]], [abs(ident.c[w])], "r*", ms=12,
            label=f"worst deviation: c_max = {ident.c_max:.3g}")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("|c| [-]")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.suptitle(f"Identification per direction (V = {ident.speed:g} m/s"
                 + (f", {ident.allocator}" if ident.allocator else "") + ")")
    return fig


def plot_identification_worst(ident: Any, fig: Figure | None = None) -> Figure:
    """Paper Fig 9: the worst-deviation manoeuvre, measured along/cross-track ẏ vs the model.

    Measured Δy_k/Ts are drawn as stairs over their intervals [t_k, t_{k+1}]; the model curves
    are the continuous responses simulated with python-control (that direction's fit, and the
    nominal model with c_max handed to the H∞ design). ``ident`` is an
    :class:`~overact_pin.identification.Identification`.
    """
    import numpy as np

    if fig is None:
        fig = MARGINS["identification_worst"].figure((7, 5.5), 2, 1)
    axes = fig.subplots(2, 1, sharex=True)
    w = ident.worst_direction
    t_meas = ident.worst_t
    t_end = float(t_meas[-1] + ident.ts)
    t_model = np.linspace(0.0, t_end, max(200, 10 * t_meas.size + 1))
    fit = ident.worst_response(t_model)
    nom = ident.worst_response(t_model, nominal=True)
    edges = np.append(t_meas, t_end)
    meas = (ident.worst_along, ident.worst_cross)
    names = ("along-track ẏ [m/s]", "cross-track ẏ [m/s]")
    for j, ax in enumerate(axes):
        ax.stairs(meas[j], edges, color="k", lw=1.2, label="measured Δy/Ts")
        ax.plot(t_model, fit[j], color="C0",
                label=f"fit t1={ident.t1[w]:.3g}, t2={ident.t2[w]:.3g}, c={ident.c[w]:.3g}")
        ax.plot(t_model, nom[j], color="C3", ls="--",
                label=f"nominal t1={ident.t1_nominal:.3g}, t2={ident.t2_nominal:.3g}, "
                      f"c=±{ident.c_max:.3g}")
        ax.axvline(ident.window_end[w], color="0.5", ls=":", lw=1, label="end of fit window")
        ax.set_ylabel(names[j])
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[1].set_xlabel("t [s]")
    d = np.round(ident.directions[w], 3).tolist()
    fig.suptitle(f"Worst-deviation manoeuvre {w} (direction {d}, "
                 f"{ident.deviation_deg[w]:.3g} deg)")
    return fig


def plot_hinf_design(design: Any, fig: Figure | None = None, *, omega: Any = None,
                     models: Any = None) -> Figure:
    """Paper Fig 11: ``|S/S_des|`` and ``|T_c|`` of a family of realisations against their bounds.

    ``design`` is a :class:`~overact_pin.hinf.PIDesign`; ``omega`` [rad/s] and ``models``
    ((m, 2) rows of (t1, t2)) default to the design's own grid. The top panel shows the
    sensitivity requirement (the achieved level gamma and, if set, gamma_max), the bottom one the
    cross-coupling requirement 1/c_max; the worst model of each is drawn in colour.
    """
    import numpy as np

    if fig is None:
        fig = MARGINS["hinf_design"].figure((7, 6), 2, 1)
    axes = fig.subplots(2, 1, sharex=True)
    w, mods, perf, coupling = design.frequency_response(omega, models)
    worst = (design.worst_perf_model, design.worst_coupling_model)
    panels = (
        (perf, "|S/S_des| [-]", design.gamma_perf, f"achieved γ = {design.gamma_perf:.4g}"),
        (coupling, "|T_c| [-]", design.coupling_bound, f"1/c_max = {design.coupling_bound:.4g}"),
    )
    from matplotlib.collections import LineCollection

    for ax, (mag, ylabel, level, level_label), wm in zip(axes, panels, worst, strict=True):
        ax.set_xscale("log")
        ax.set_yscale("log")
        # one artist for the realisations (a Line2D each drew the figure 2.5 times slower)
        segments = list(np.stack([np.broadcast_to(w, mag.shape), mag], axis=-1))
        ax.add_collection(LineCollection(segments, colors="0.6", linewidths=0.7,
                                         label=f"{len(mods)} realisations (t1, t2) in the box"))
        ax.autoscale_view()
        i = int(np.argmin(np.hypot(mods[:, 0] - wm[0], mods[:, 1] - wm[1])))
        ax.loglog(w, mag[i], color="C0", lw=1.8,
                  label=f"worst model t1 = {mods[i, 0]:.3g}, t2 = {mods[i, 1]:.3g}")
        if np.isfinite(level):
            ax.axhline(level, color="C3", ls="--", lw=1.2, label=level_label)
        ax.set_ylabel(ylabel)
        ax.grid(True, which="both", alpha=0.3)
    if design.gamma_max is not None:
        axes[0].axhline(design.gamma_max, color="k", ls=":", lw=1.2,
                        label=f"required γ_max = {design.gamma_max:.4g}")
    for ax in axes:
        ax.legend(fontsize=8, loc="lower left")
    axes[0].set_title("Sensitivity requirement ‖S/S_des‖∞ (minimised)")
    axes[1].set_title(f"Cross-coupling requirement ‖T_c‖∞ < 1/c_max "
                      f"(margin {design.coupling_margin:.3g})")
    axes[1].set_xlabel("ω [rad/s]")
    gains = ", ".join(f"{n} = {v:.4g}" for n, v in
                      zip(design.controller_structure.gain_names, design.gains, strict=True))
    fig.suptitle(f"Robust {design.structure.upper()}: {gains}"
                 + ("" if design.feasible else "  (NOT feasible)"))
    return fig


# --- Stage 5: closed loop (paper Fig 12) ------------------------------------------------------
def plot_closed_loop(result: Any, open_loop: Any = None, fig: Figure | None = None) -> Figure:
    """Paper Fig 12: a closed-loop run against the open loop on the same reference.

    ``result`` and ``open_loop`` are :class:`~overact_pin.closed_loop.ClosedLoopResult` (the
    open loop from ``simulate_closed_loop(..., controller=None)``; ``None`` draws ``result``
    alone). Left: the output paths in the first two output coordinates with the reference path
    (dashed). Right: the distance to the reference path [mm] (top) and the angle between each
    output step and the path's direction [deg] (bottom) over time.
    """
    import numpy as np

    if fig is None:
        fig = MARGINS["closed_loop"].figure((11, 5.5), 2, 2)
    grid = fig.add_gridspec(2, 2, width_ratios=(1.0, 1.3))
    ax_path = fig.add_subplot(grid[:, 0])
    ax_dist = fig.add_subplot(grid[0, 1])
    ax_dir = fig.add_subplot(grid[1, 1], sharex=ax_dist)

    def plane(y: Any) -> Any:
        y = np.asarray(y)
        return y[:, :2] if y.shape[1] >= 2 else np.column_stack([y[:, 0], np.zeros(len(y))])

    runs = [(result, "C0")] + ([(open_loop, "C3")] if open_loop is not None else [])
    ref = plane(result.y_d)
    ax_path.plot(ref[:, 0], ref[:, 1], "k--", lw=1.0, label="reference")
    for res, color in runs:
        label = "closed loop" if res.closed_loop else "open loop"
        path = plane(res.y)
        ax_path.plot(path[:, 0], path[:, 1], color=color, lw=1.5,
                     label=f"{label}: max {res.max_path_deviation * 1e3:.3g} mm")
        ax_dist.plot(res.t, np.asarray(res.path_deviation) * 1e3, color=color, label=label)
        ax_dir.plot(res.t[:-1], res.direction_deviation_deg, color=color, lw=1.0,
                    label=f"{label}: max {res.max_direction_deviation_deg:.3g}°")
    ax_path.plot(ref[0, 0], ref[0, 1], "ko", ms=4, label="start")
    ax_path.set_aspect("equal", adjustable="datalim")
    ax_path.set_xlabel("y₁ [m]")
    ax_path.set_ylabel("y₂ [m]")
    ax_path.set_title("output paths")
    ax_dist.set_ylabel("distance to path [mm]")
    ax_dir.set_ylabel("direction deviation [deg]")
    ax_dir.set_xlabel("t [s]")
    for ax in (ax_path, ax_dist, ax_dir):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"{result.allocator} on {result.dynamics} dynamics, K = {result.controller}"
                 + (f", model error {result.model_error}" if result.model_error else ""))
    return fig


# --- issue 15: every allocator tuned on the same suite ---------------------------------------
def plot_pareto_fronts(comparison: Any, fig: Figure | None = None) -> Figure:
    """Paper Fig 5 for every allocator: the Pareto fronts and chosen points, overlaid.

    ``comparison`` is a :class:`~overact_pin.pipeline.compare.Comparison`; deviation on a log
    axis, the common hypervolume reference as a dashed corner.
    """
    import numpy as np

    if fig is None:
        fig, ax = new_figure(figsize=(7.5, 5))
    else:
        ax = fig.subplots()
    markers = "os^Dv<>P*X"
    for i, entry in enumerate(comparison.entries):
        front = np.asarray(entry.front)
        if not len(front):
            continue
        (line,) = ax.step(front[:, 0], front[:, 1], "-", where="post", lw=1.3,
                          label=f"{entry.label} (HV {entry.hypervolume:.3g})")
        ax.plot(front[:, 0], front[:, 1], markers[i % len(markers)], color=line.get_color(),
                ms=4, mfc="none")
        c = entry.tuning.chosen_criteria
        ax.plot([c[0]], [c[1]], markers[i % len(markers)], color=line.get_color(), ms=11,
                mec="k")
    r = comparison.reference
    ax.axvline(r[0], color="0.5", ls="--", lw=0.8)
    ax.axhline(r[1], color="0.5", ls="--", lw=0.8, label="hypervolume reference")
    ax.set_xscale("log")
    ax.set_xlabel("max deviation [deg]")
    ax.set_ylabel("mean time to saturation [s]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"Pareto fronts on {comparison.robot}: {comparison.generations} generations × "
                 f"{comparison.population}, seed {comparison.seed}\n(large markers: the chosen "
                 "points)", fontsize=10)
    return fig
