"""The CMG cluster run's outputs: figures, ``results.json`` and ``report.md``.

``results.json`` holds every number (units in the keys); ``report.md`` is generated from it:
each number it prints is read from the summary, and each sentence comparing the steering laws
is decided by those numbers (``tests/pipeline/test_cluster.py`` ties the two).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_write_json, atomic_write_text
from .._version import __version__
from ..spacecraft.compare import SlewComparison
from . import report_parts as parts
from .cluster import ClusterReproduceResult, closed_loop_settings
from .cluster_layout import CLUSTER_FIGURES, LAWS

#: The names of the laws in the report.
LAW_LABELS = {"ekf": "EKF (tuned)", "pinv": "pseudo-inverse", "sr_dither": "SR inverse + dither"}


def write_cluster_outputs(result: ClusterReproduceResult, folder: Path) -> None:
    """Write the figures, ``results.json`` and ``report.md`` into ``folder`` (atomically).

    The figures are drawn in up to the run's ``ga.workers`` processes
    (:func:`.figure_writer.save_figures`).
    """
    from .figure_writer import save_figures

    figs = {
        "fig5_pareto.png": lambda: result.tuning.plot(),
        "fig6_open_loop.png": lambda: result.open_loop.plot(),
        "fig8_identification.png": lambda: result.identification.plot("params"),
        "fig9_worst_manoeuvre.png": lambda: result.identification.plot("worst"),
        "fig11_attitude_design.png": lambda: result.design.plot(),
        "fig12_slew_30deg.png": lambda: result.slews["slew_30deg"].plot(),
        "fig12_singular_slew.png": lambda: result.slews["singular_slew"].plot(),
    }
    save_figures(figs, folder, workers=result.config.ga.workers)
    summary = summarize_cluster(result)
    atomic_write_json(folder / "results.json", summary)
    atomic_write_text(folder / "report.md", render_cluster_report(summary))


def _slew_rows(cmp: SlewComparison) -> dict[str, dict[str, Any]]:
    rows = {}
    for law, row in zip(LAWS, cmp.rows(), strict=True):
        t = row["slew_time"]
        rows[law] = {
            "steering": row["steering"],
            "completed": bool(row["completed"]),
            "slew_time_s": float(t) if math.isfinite(t) else None,
            "final_pointing_error_deg": row["final_error_deg"],
            "max_torque_error_Nm": row["max_torque_error"],
            "rms_torque_error_Nm": row["rms_torque_error"],
            "max_gimbal_rate_rad_per_s": row["max_gimbal_rate"],
            "rate_limit_fraction": row["saturation_fraction"],
            "min_det_aat_h0_6": row["min_det_aat"],
            "momentum_drift_Nms": row["momentum_drift"],
        }
    return rows


def summarize_cluster(result: ClusterReproduceResult) -> dict[str, Any]:
    """Every headline number of a cluster run, units in the key names."""
    ol, old, ident, d = result.open_loop, result.open_loop_default, result.identification, \
        result.design
    opts = closed_loop_settings(result.config.closed_loop)
    slews = {}
    for name, cmp in result.slews.items():
        first = cmp.results[0]
        slews[name] = {"slew": first.slew, "duration_s": float(first.t[-1]),
                       "tolerance_deg": first.tolerance_deg, "rate_limit_rad_per_s":
                       first.rate_limit, "laws": _slew_rows(cmp)}
    return {
        "overact_pin_version": __version__,
        "backend": dict(result.backends),
        "robot": result.config.robot.label,
        "robot_model": {"name": "cmg_pyramid", "joints": 4, "outputs": 3,
                        "output": "rotor momentum h(δ) [N m s], bus frame",
                        "h0_Nms": float(result.spacecraft.h0) if result.spacecraft else 1.0},
        "settings_hash": result.config.settings_hash(),
        "warnings": list(result.warnings),
        "config": dataclasses.asdict(result.config),
        "tuning": parts.tuning_summary(result.tuning),
        "open_loop": {"chosen": parts.open_loop_summary(ol),
                      "untuned_default": parts.open_loop_summary(old),
                      "saturation_radius_Nms": float(ol.saturation_radius)},
        "identification": {
            "block": "tuned allocator + gimbal rate loops, free-flying multibody spacecraft",
            **parts.identified_box(ident),
            "steps": int(len(ident.t1)),
            "step_amplitude_Nm": ident.speed,
            "max_residual_rel": float(np.max(ident.residual_rel)),
        },
        "design": {
            "kp_hat_per_s2": d.kp_hat,
            "kd_hat_per_s": d.kd_hat,
            "kp_Nm_per_rad": list(d.controller.kp),
            "kd_Nms_per_rad": list(d.controller.kd),
            "c_max_used": d.c_max,
            "gamma": d.gamma,
            "coupling": d.coupling,
            "margins": d.margins,
            "feasible": bool(d.feasible),
            "omega_d_rad_per_s": d.omega_d,
            "zeta": d.zeta,
            "inertia_range": list(d.inertia_range),
            "inertia_kgm2": list(d.inertia),
        },
        "closed_loop": {"kw_per_s": opts["kw"], "integrator": opts["integrator"],
                        "slews": slews},
        "timings_s": result.timings,
    }


def _fmt(x: float | None, spec: str = ".3g") -> str:
    return "—" if x is None else format(x, spec)


def slew_table(s: dict[str, Any], name: str) -> list[str]:
    """Return the Markdown table of one slew of the summary ``s`` (laws side by side)."""
    rows = s["closed_loop"]["slews"][name]["laws"]
    lines = ["| allocator | completed | slew time [s] | final pointing error [deg] | "
             "max torque error [N m] | RMS torque error [N m] | max gimbal rate [rad/s] | "
             "at rate limit | min det AAᵀ [h0⁶] |", "|---|---|---|---|---|---|---|---|---|"]
    for law in LAWS:
        r = rows[law]
        lines.append(
            f"| {LAW_LABELS[law]} | {'yes' if r['completed'] else 'no'} | "
            f"{_fmt(r['slew_time_s'], '.2f')} | {r['final_pointing_error_deg']:.3g} | "
            f"{r['max_torque_error_Nm']:.3g} | {r['rms_torque_error_Nm']:.3g} | "
            f"{r['max_gimbal_rate_rad_per_s']:.3g} | {100 * r['rate_limit_fraction']:.1f} % | "
            f"{r['min_det_aat_h0_6']:.3g} |")
    return lines


def singular_sentence(s: dict[str, Any]) -> str:
    """Return the report's sentence on the singular slew, decided by its numbers."""
    rows = s["closed_loop"]["slews"]["singular_slew"]["laws"]
    done = [LAW_LABELS[k] for k in LAWS if rows[k]["completed"]]
    stuck = [LAW_LABELS[k] for k in LAWS if not rows[k]["completed"]]
    parts = []
    if done:
        times = ", ".join(f"{LAW_LABELS[k]} in {rows[k]['slew_time_s']:.2f} s" for k in LAWS
                          if rows[k]["completed"])
        parts.append(f"{' and '.join(done)} complete the slew ({times})")
    if stuck:
        parts.append(" and ".join(
            f"the {LAW_LABELS[k]} does not (final pointing error "
            f"{rows[k]['final_pointing_error_deg']:.3g}°, at the gimbal-rate limit "
            f"{100 * rows[k]['rate_limit_fraction']:.1f} % of the samples)" for k in LAWS
            if not rows[k]["completed"]))
    return "; ".join(parts) + "."


def render_cluster_report(s: dict[str, Any]) -> str:
    """``report.md`` of a cluster run, from its summary ``s`` (``results.json``)."""
    t, o, i, d, c = s["tuning"], s["open_loop"], s["identification"], s["design"], \
        s["closed_loop"]
    oc, od = o["chosen"], o["untuned_default"]
    lines = [
        *parts.header_lines(s),
        "The four-CMG pyramid (q = the gimbal angles δ, y = the rotor momentum h(δ) [N m s]) "
        "through the paper's procedure: the EKF allocator tuned by NSGA-II on the manoeuvre "
        "suite in 3-D, the block \"allocator + gimbal rate loops\" identified on the "
        "free-flying multibody spacecraft, the attitude PD designed by structured H∞, and the "
        "spacecraft's slews with the tuned EKF, the pseudo-inverse and the SR inverse with "
        "dither side by side.",
        "",
    ]
    lines += parts.warning_lines(s)
    lines += [
        "## Allocation, tuning and identification",
        "",
        "| quantity | this run |",
        "|---|---|",
        f"| GA budget (generations × individuals) | {t['generations']} × {t['population']} "
        f"(NSGA-II, {t['evaluated_individuals']} evaluated, front of {t['front_size']}) |",
        f"| max direction deviation, chosen point [deg] | {oc['max_deviation_deg']:.3f} "
        f"(untuned default: {od['max_deviation_deg']:.3f}) |",
        f"| mean time to saturation, chosen point [s] | {oc['mean_time_to_saturation_s']:.3f} "
        f"(untuned default: {od['mean_time_to_saturation_s']:.3f}) |",
        f"| directions reaching saturation, chosen point | "
        f"{oc['directions_reaching_saturation']} of {oc['directions']} (radius "
        f"{o['saturation_radius_Nms']:.4g} N m s) |",
        f"| t1 nominal [1/s] (min–max) | {i['t1_nominal_per_s']:.4g} "
        f"({i['t1_bounds_per_s'][0]:.4g}–{i['t1_bounds_per_s'][1]:.4g}) |",
        f"| t2 nominal [1/s] (min–max) | {i['t2_nominal_per_s']:.4g} "
        f"({i['t2_bounds_per_s'][0]:.4g}–{i['t2_bounds_per_s'][1]:.4g}) |",
        f"| coupling c over all {i['steps']} steps (max) | {i['c_max_all_directions']:.4g} |",
        f"| attitude PD k̂p [1/s²], k̂d [1/s] | {d['kp_hat_per_s2']:.4g}, "
        f"{d['kd_hat_per_s']:.4g} |",
        f"| γ = worst ‖S/S_des‖∞ · coupling · margins (hard ≤ 1) | {d['gamma']:.4f} · "
        f"{d['coupling']:.3g} · {d['margins']:.3g} "
        f"({'feasible' if d['feasible'] else 'NOT feasible'}) |",
        "",
        f"The identified block follows a step of ḣ_d ({i['step_amplitude_Nm']:g} N m, "
        f"{i['steps']} steps) with the time constant 1/t2 = "
        f"{1e3 / i['t2_nominal_per_s']:.3g} ms; the PD is designed over that box, c_max = "
        f"{d['c_max_used']:.4g} and J/J̄ in [{d['inertia_range'][0]:g}, "
        f"{d['inertia_range'][1]:g}] with the template ω_d = {d['omega_d_rad_per_s']:g} rad/s, "
        f"ζ = {d['zeta']:g}.",
        "",
        "## Closed loop: the slews",
        "",
        f"Gimbal rate loops k_w = {c['kw_per_s']:g} 1/s, integrator {c['integrator']}, "
        "a slew is complete once the pointing error stays below "
        f"{c['slews']['slew_30deg']['tolerance_deg']:g}° to the end of the run.",
        "",
    ]
    for name, caption in (("slew_30deg", "30° slew"),
                          ("singular_slew", "Slew through the internal singularity")):
        sl = c["slews"][name]
        lines += [f"### {caption}: {sl['slew']}, {sl['duration_s']:g} s", "",
                  *slew_table(s, name), ""]
    lines += [f"On the singular slew, {singular_sentence(s)}", ""]
    lines += parts.figures_and_timings_lines(CLUSTER_FIGURES, s["timings_s"])
    return "\n".join(lines)

__all__ = ["LAW_LABELS", "render_cluster_report", "singular_sentence",
           "slew_table", "summarize_cluster", "write_cluster_outputs"]
