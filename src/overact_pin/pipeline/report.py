"""The pipeline's outputs: figures, ``results.json`` and ``report.md``.

``results.json`` holds every number (units in the keys), ``report.md`` the paper's values
beside ours and why they differ.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import paper as _paper
from .._io import atomic_write_json, atomic_write_text
from .._version import __version__
from ..closed_loop import ClosedLoopResult
from . import report_parts as parts
from .design_mimo import MimoDesign, comparison_table, conservatism_sentence, mimo_summary
from .result import ReproduceResult

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .figure_writer import PendingFigures

#: The paper's published values (Evain et al. 2017) written beside ours (see
#: :mod:`overact_pin.paper` for the section of each).
PAPER: dict[str, float | int] = {
    "kp": _paper.PI_KP,
    "ki": _paper.PI_KI,
    "c_max": _paper.C_MAX,
    "generations": _paper.GA_GENERATIONS,
    "population": _paper.GA_POPULATION,
    "xi": _paper.TEMPLATE_XI,
    "wd": _paper.TEMPLATE_WD,
}

FIGURES = {
    "fig5_pareto.png": "Fig 5: genetic tuning, every individual and the Pareto front",
    "fig6_open_loop.png": "Fig 6: deviation and time to saturation per direction (chosen point)",
    "fig8_identification.png": "Fig 8: identified t1, t2 (and c) per direction",
    "fig9_worst_manoeuvre.png": "Fig 9: the worst-deviation manoeuvre against the model",
    "fig11_hinf.png": "Fig 11: |S/S_des| and |T_c| over the (t1, t2) box against their bounds",
    "fig12_closed_loop.png": "Fig 12: closed loop vs open loop on the worst direction",
}


def write_outputs(result: ReproduceResult, folder: Path, *,
                  early: PendingFigures | None = None) -> None:
    """Write the figures, ``results.json`` and ``report.md`` into ``folder`` (atomically).

    The figures are drawn in up to the run's ``ga.workers`` processes
    (:func:`.figure_writer.save_figures`). ``early``: the figures of :func:`early_figures`,
    already started by the caller (:func:`.figure_writer.start_figures`); they are waited for
    here instead of drawn again.
    """
    from .figure_writer import save_figures, start_figures

    workers = result.config.ga.workers
    late = {
        "fig11_hinf.png": lambda: result.design.plot(),
        "fig12_closed_loop.png": lambda: result.closed_loop.plot(open_loop=result.closed_loop_open),
    }
    if early is None:
        save_figures({**early_figures(result.tuning, result.open_loop, result.identification),
                      **late}, folder, workers=workers)
    else:
        try:
            start_figures(late, folder, workers=workers).finish()
        except BaseException:
            early.cancel()
            raise
        early.finish()
    summary = summarize(result)
    atomic_write_json(folder / "results.json", summary)
    atomic_write_text(folder / "report.md", render_report(result, summary))


def early_figures(tuning: Any, open_loop: Any, ident: Any) -> dict[str, Callable[[], Figure]]:
    """Return the figures of the first three stages (paper Fig 5, 6, 8, 9): name → drawer.

    They need nothing of the design or the closed loop, so :func:`.run.reproduce` draws them
    in a forked process while it designs (with ``workers`` ≥ 2; see
    :mod:`.figure_writer`).
    """
    return {
        "fig5_pareto.png": lambda: tuning.plot(),
        "fig6_open_loop.png": lambda: open_loop.plot(),
        "fig8_identification.png": lambda: ident.plot("params"),
        "fig9_worst_manoeuvre.png": lambda: ident.plot("worst"),
    }


def summarize(result: ReproduceResult) -> dict[str, Any]:
    """Every headline number of a run, units in the key names."""
    ol, old, ident, d = result.open_loop, result.open_loop_default, result.identification, \
        result.design
    cl, clo = result.closed_loop, result.closed_loop_open
    return {
        "overact_pin_version": __version__,
        "backend": dict(result.backends),
        "robot": result.config.robot.label,
        "robot_model": robot_facts(result.robot if result.robot is not None
                                   else result.config.robot.build()),
        "settings_hash": result.config.settings_hash(),
        "warnings": list(result.warnings),
        "config": dataclasses.asdict(result.config),
        "tuning": parts.tuning_summary(result.tuning),
        "open_loop": {
            "chosen": parts.open_loop_summary(ol),
            "untuned_default": parts.open_loop_summary(old),
        },
        "identification": {
            **parts.identified_box(ident),
            "worst_cross_peak_ratio": ident.worst_cross_peak,
            "worst_direction": int(ident.worst_direction),
            "max_residual_rel": float(np.max(ident.residual_rel)),
            "window": ident.window,
        },
        "design": {
            "structure": d.structure,
            "kp": d.kp,
            "ki_per_s": d.ki,
            "kd_s": d.kd,
            "c_max_used": d.c_max,
            "gamma_perf": d.gamma_perf,
            "gamma_coupling": d.gamma_coupling,
            "coupling_bound": 1.0 / d.c_max if d.c_max > 0 else float("inf"),
            "feasible": bool(d.feasible),
            "worst_perf_model_t1_t2": list(d.worst_perf_model),
            "worst_coupling_model_t1_t2": list(d.worst_coupling_model),
            "xi": d.xi,
            "wd_rad_per_s": d.wd,
        },
        "closed_loop": {
            "direction_index": int(ol.worst_direction),
            "direction": ol.directions[ol.worst_direction].tolist(),
            "duration_s": float(cl.t[-1]),
            "max_path_deviation_closed_m": cl.max_path_deviation,
            "max_path_deviation_open_m": clo.max_path_deviation,
            "max_direction_deviation_closed_deg": cl.max_direction_deviation_deg,
            "max_direction_deviation_open_deg": clo.max_direction_deviation_deg,
            "final_tracking_error_closed_m": float(np.linalg.norm(cl.y[-1] - cl.y_d[-1])),
            "final_tracking_error_open_m": float(np.linalg.norm(clo.y[-1] - clo.y_d[-1])),
            "kw_rad_per_s": cl.kw,
        },
        **({} if result.design_mimo is None or result.closed_loop_other is None else
           {"design_mimo": _design_mimo_section(result, result.design_mimo,
                                                result.closed_loop_other)}),
        "paper": PAPER,
        "timings_s": result.timings,
    }


def _design_mimo_section(result: ReproduceResult, m: MimoDesign,
                         other: ClosedLoopResult) -> dict[str, Any]:
    """``design_mimo`` of ``results.json``: the two designs side by side (method both, mimo)."""
    drives = result.config.design.method
    sg_run, mimo_run = ((result.closed_loop, other) if drives == "both"
                        else (other, result.closed_loop))
    return mimo_summary(m, closed=mimo_run, small_gain_closed=sg_run,
                        drives="mimo" if drives == "mimo" else "small_gain",
                        small_gain_gamma_per_axis=result.design.gamma_perf)


def robot_facts(robot: Any) -> dict[str, Any]:
    """Return the robot model's facts the report states: sizes, reach and the body masses [kg].

    Masses are those of the Pinocchio model's bodies (one per joint, fixed links merged).
    """
    model = robot.model
    masses = {str(model.names[j]): float(model.inertias[j].mass)
              for j in range(1, model.njoints)}
    return {"name": robot.name, "joints": int(robot.n), "outputs": int(robot.m),
            "reach_m": float(robot.reach), "body_masses_kg": masses,
            "total_mass_kg": float(sum(masses.values()))}


def render_report(result: ReproduceResult, s: dict[str, Any]) -> str:
    """``report.md``: our numbers beside the paper's, with every figure, and the differences.

    Every statement about the run is computed from ``result`` and the summary ``s``: the
    budget, the search space, the identified time constants in sampling periods, the
    comparison of the gains with the paper's, the robot's masses, the ramp.
    """
    t, o, i, d, c = s["tuning"], s["open_loop"], s["identification"], s["design"], \
        s["closed_loop"]
    oc, od = o["chosen"], o["untuned_default"]
    paper_gamma = _paper_controller_norms(result)
    lines = [*parts.header_lines(s), *parts.warning_lines(s)]
    lines += [
        "## Paper vs this run",
        "",
        "| quantity | paper | this run |",
        "|---|---|---|",
        f"| GA budget (generations × individuals) | {PAPER['generations']} × "
        f"{PAPER['population']} (MOGA-II) | {t['generations']} × {t['population']} (NSGA-II) |",
        f"| max direction deviation, chosen point [deg] | not printed (Fig 6) | "
        f"{oc['max_deviation_deg']:.3f} (untuned default: {od['max_deviation_deg']:.3f}) |",
        f"| mean time to saturation, chosen point [s] | not printed (Fig 6) | "
        f"{oc['mean_time_to_saturation_s']:.3f} (untuned default: "
        f"{od['mean_time_to_saturation_s']:.3f}) |",
        f"| directions reaching saturation, chosen point | not printed | "
        f"{oc['directions_reaching_saturation']} of {oc['directions']} |",
        f"| t1 nominal [1/s] (min–max) | not printed (Fig 8) | {i['t1_nominal_per_s']:.3f} "
        f"({i['t1_bounds_per_s'][0]:.3f}–{i['t1_bounds_per_s'][1]:.3f}) |",
        f"| t2 nominal [1/s] (min–max) | not printed (Fig 8) | {i['t2_nominal_per_s']:.3f} "
        f"({i['t2_bounds_per_s'][0]:.3f}–{i['t2_bounds_per_s'][1]:.3f}) |",
        f"| c_max | {PAPER['c_max']} | {d['c_max_used']:.4f} |",
        f"| PI K(s) = kp + ki/s | {PAPER['kp']} + {PAPER['ki']}/s | {d['kp']:.4g} + "
        f"{d['ki_per_s']:.4g}/s |",
        f"| worst-case ‖S/S_des‖∞ over the box | not printed | {d['gamma_perf']:.4f}"
        f"{paper_gamma[0]} |",
        f"| worst-case ‖T_c‖∞ (bound 1/c_max = {d['coupling_bound']:.3f}) | below bound (Fig 11)"
        f" | {d['gamma_coupling']:.4f}{paper_gamma[1]} |",
        f"| closed-loop max path deviation on the worst direction [m] | \"very limited\" (Fig 12)"
        f" | {c['max_path_deviation_closed_m']:.4g} (open loop: "
        f"{c['max_path_deviation_open_m']:.4g}) |",
        "",
        *_mimo_lines(s),
        "## Why the numbers differ",
        "",
        f"- **Allocator tuning.** {tuning_sentence(result, s)}",
        f"- **Identification.** {identification_sentence(result, s)}",
        f"- **H∞ synthesis.** {synthesis_sentence(s)}{paper_gamma[2]}",
        f"- **Closed loop.** {closed_loop_sentence(result, s)}",
        "",
        *parts.figures_and_timings_lines(FIGURES, s["timings_s"]),
    ]
    return "\n".join(lines)


def _mimo_lines(s: dict[str, Any]) -> list[str]:
    """Return the report's section on the two designs (method both or mimo), or none."""
    dm = s.get("design_mimo")
    if dm is None:
        return []
    drives = ("the MIMO design" if dm["drives_closed_loop"] == "mimo"
              else "the small-gain design")
    return ["## Small-gain design vs design on the coupled model", "",
            *comparison_table(dm), "", conservatism_sentence(dm) + f" The closed loop of the "
            f"table above and of Fig 12 is {drives}'s.", ""]


def tuning_sentence(result: ReproduceResult, s: dict[str, Any]) -> str:
    """Return the report's sentence on the genetic tuning: its budget and search space."""
    t = s["tuning"]
    same = (t["generations"], t["population"]) == (PAPER["generations"], PAPER["population"])
    budget = ("with the same budget" if same else
              f"with a budget of {t['generations']} × {t['population']} (the paper's: "
              f"{PAPER['generations']} × {PAPER['population']})")
    search = result.config.search
    space = f"±{search.decades:g} decades around the untuned default"
    if search.bounds:
        space += f", explicit bounds for {', '.join(sorted(search.bounds))}"
    suite = result.open_loop.suite
    return ("The paper used MOGA-II (modeFRONTIER); we use NSGA-II (pymoo) "
            f"{budget}. The paper prints neither its search bounds nor its chosen covariances, "
            f"N, V or the untuned starting point; this run searches the {search.form} space "
            f"of {len(result.tuning.space.names)} genes ({space}) with N = "
            f"{s['open_loop']['chosen']['directions']} directions at V = {suite.speed:g} m/s.")


def identification_sentence(result: ReproduceResult, s: dict[str, Any]) -> str:
    """Return the report's sentence on the identified model, its speed in sampling periods."""
    i, d = s["identification"], s["design"]
    ts = result.open_loop.suite.ts
    tau = 1.0 / i["t2_nominal_per_s"]  # the time constant of y' -> y'_d for c = 0 [s]
    settle = 3.0 * tau  # 95 % of a first-order step
    allocator = result.tuning.space.allocator
    c_source = ("the coupling the spec §5 model needs on the worst-deviation manoeuvre's fit "
                "window (the start-up transient)" if result.config.design.c_max == "fit" else
                "the worst-deviation manoeuvre's peak cross-track ratio over the whole run")
    return (f"The paper gives t1, t2 only as a figure (Fig 8). The tuned {allocator} allocator "
            f"identifies with t1 ≈ {i['t1_nominal_per_s']:.3g} 1/s and t2 ≈ "
            f"{i['t2_nominal_per_s']:.3g} 1/s (static gain {i['static_gain_t1_over_t2']:.3f}): "
            f"a time constant 1/t2 = {1e3 * tau:.3g} ms, {tau / ts:.2g} sampling periods "
            f"(Ts = {ts:g} s), so it follows a step of ẏ_d to 95 % within 3/t2 = "
            f"{1e3 * settle:.3g} ms ({settle / ts:.2g} Ts). c_max = {d['c_max_used']:.4f} is "
            f"{c_source}; that manoeuvre's peak cross-track ratio over the whole run is "
            f"{i['worst_cross_peak_ratio']:.3f}. The paper's {PAPER['c_max']} comes from its "
            "own allocator and its reading of Fig 9.")


def synthesis_sentence(s: dict[str, Any]) -> str:
    """Return the report's sentence on the H∞ design: our gains against the paper's."""
    d = s["design"]
    kp_ratio, ki_ratio = d["kp"] / PAPER["kp"], d["ki_per_s"] / PAPER["ki"]

    def word(ratio: float) -> str:
        return "larger" if ratio > 1 else "smaller" if ratio < 1 else "equal"

    return ("The paper used MATLAB's structured H∞ (hinfstruct/systune) on a box it does not "
            "print; we minimise the same objective (spec §6: ‖S/S_des‖∞, corrected from the "
            "paper's misprinted T/S_des) by multi-start nonsmooth optimisation on a frequency "
            "grid, then exact slycot H∞ norms on a denser model grid. On this run's box "
            f"(t1 ∈ [{s['identification']['t1_bounds_per_s'][0]:.4g}, "
            f"{s['identification']['t1_bounds_per_s'][1]:.4g}], t2 ∈ "
            f"[{s['identification']['t2_bounds_per_s'][0]:.4g}, "
            f"{s['identification']['t2_bounds_per_s'][1]:.4g}] 1/s, c_max = "
            f"{d['c_max_used']:.4f}) the optimal {d['structure'].upper()} is {d['kp']:.4g} + "
            f"{d['ki_per_s']:.4g}/s: kp {kp_ratio:.3g} times the paper's {PAPER['kp']} "
            f"({word(kp_ratio)}), ki {ki_ratio:.3g} times its {PAPER['ki']} "
            f"({word(ki_ratio)}).")


def closed_loop_sentence(result: ReproduceResult, s: dict[str, Any]) -> str:
    """Return the report's sentence on the closed loop: the masses, the gain, the ramp."""
    c, facts = s["closed_loop"], s["robot_model"]
    masses = facts["body_masses_kg"]
    values = sorted(set(masses.values()))
    if len(values) == 1:
        mass_text = f"{len(masses)} bodies of {values[0]:.4g} kg each"
    else:
        mass_text = ", ".join(f"{name} {m:.4g} kg" for name, m in masses.items())
    cc = result.config.closed_loop
    error = ("the low-level controller's model Ĉ is exact" if not cc.model_error else
             f"the low-level controller's model Ĉ has every mass and inertia off by "
             f"{100 * cc.model_error:.3g} %")
    ramp = ("the configured [closed_loop] duration" if cc.duration is not None else
            "stopping at 90 % of the way to the saturation radius"
            if result.open_loop.saturation_rule == "radius" else
            "stopping at 90 % of the way the open-loop manoeuvre went before it saturated")
    return (f"The paper's masses, inertias and low-level gain are not given; this run uses the "
            f"masses of the robot model {facts['name']!r} ({mass_text}; total "
            f"{facts['total_mass_kg']:.4g} kg), k_w = {c['kw_rad_per_s']:g} rad/s (spec §0–1), "
            f"and {error}. The ramp runs {c['duration_s']:.2f} s along direction "
            f"{c['direction_index']} (the worst open-loop direction), {ramp}.")


def _paper_controller_norms(result: ReproduceResult) -> tuple[str, str, str]:
    """Evaluate the paper's K (``PAPER``, paper §5) on our identified box (for the report).

    Errors surface: the box and bound are those our own design was computed on, so a failure
    here is a real defect, not something to hide from the report.
    """
    from ..hinf import evaluate_design

    d = result.design
    paper = evaluate_design((PAPER["kp"], PAPER["ki"]), d.t1_bounds, d.t2_bounds, d.c_max,
                            xi=d.xi, wd=d.wd, structure="pi")
    stable = "stable" if np.all(paper.pole_real_max < 0) else "unstable"
    return (
        f" (paper's K on our box: {paper.gamma_perf:.4f})",
        f" (paper's K on our box: {paper.gamma_coupling:.4f})",
        f" On our box the paper's K gives ‖S/S_des‖∞ = {paper.gamma_perf:.4f} and ‖T_c‖∞ = "
        f"{paper.gamma_coupling:.4f} ({stable}, constraint "
        f"{'met' if paper.feasible else 'not met'}), against {d.gamma_perf:.4f} and "
        f"{d.gamma_coupling:.4f} for ours.",
    )


__all__ = ["FIGURES", "PAPER", "closed_loop_sentence", "early_figures", "identification_sentence",
           "render_report", "robot_facts", "summarize", "synthesis_sentence", "tuning_sentence",
           "write_outputs"]
