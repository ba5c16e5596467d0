"""The pieces both run reports share: summary blocks and the report's fixed sections.

The arm's report (:mod:`.report`) and the CMG cluster's (:mod:`.cluster_report`) summarise the
same procedure, so the tuning block, the open-loop block and the identified box of
``results.json``, and the report's title, warnings, figures and timings sections are written
here once. Each function returns plain values (a dict of a summary, a list of Markdown lines)
that the two reports splice into their own.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # annotations only: importing this module costs no more than numpy
    from ..identification import Identification
    from ..open_loop import OpenLoopResult
    from ..tuning import TuningResult


def open_loop_summary(ol: OpenLoopResult) -> dict[str, Any]:
    """Return the ``open_loop`` block of one allocator's evaluation (units in the keys).

    Parameters
    ----------
    ol : OpenLoopResult
        The evaluation over the manoeuvre suite.

    Returns
    -------
    dict
        Worst deviation [deg], mean time to saturation [s], the directions that reach
        saturation, the worst direction (and its angle [deg] for planar directions, else
        ``None``) and feasibility.
    """
    return {
        "max_deviation_deg": ol.max_deviation_deg,
        "mean_time_to_saturation_s": ol.mean_time_to_saturation,
        "directions_reaching_saturation": int(np.sum(ol.reached)),
        "directions": int(len(ol.reached)),
        "worst_direction": int(ol.worst_direction),
        "worst_direction_angle_deg": float(np.degrees(np.arctan2(
            ol.directions[ol.worst_direction][1], ol.directions[ol.worst_direction][0])))
        if ol.directions.shape[1] == 2 else None,
        # a point that reaches saturation in no direction is not feasible (its time criterion
        # is the penalty everywhere): see stages.open_loop_warnings
        "feasible": bool(ol.feasible) and bool(np.any(ol.reached)),
    }


def tuning_summary(tr: TuningResult) -> dict[str, Any]:
    """Return the ``tuning`` block: the budget, the front and the chosen point.

    Parameters
    ----------
    tr : TuningResult
        The genetic tuning.

    Returns
    -------
    dict
        Generations, population, the evaluated, front and feasible counts, the chosen
        individual's index, its genes (log10, by name) and its parameters.
    """
    chosen_genes = tr.individuals.genes[tr.chosen_index]
    return {
        "generations": tr.generations,
        "population": tr.population,
        "evaluated_individuals": int(len(tr.individuals.criteria)),
        "front_size": int(len(tr.front_index)),
        "feasible_individuals": int(np.sum(tr.individuals.feasible)),
        "chosen_index": int(tr.chosen_index),
        "chosen_genes_log10": dict(zip(tr.space.names, chosen_genes.tolist(), strict=True)),
        "chosen_params": tr.chosen.to_dict(),
    }


def identified_box(ident: Identification) -> dict[str, Any]:
    """Return the identified model's box: nominal t1, t2 [1/s], their bounds and c_max.

    Parameters
    ----------
    ident : Identification
        The identification of the block "allocator + low-level loops".

    Returns
    -------
    dict
        ``t1_nominal_per_s``, ``t2_nominal_per_s``, ``t1_bounds_per_s``,
        ``t2_bounds_per_s``, ``static_gain_t1_over_t2``, ``c_max`` and
        ``c_max_all_directions``, in this order (``results.json`` keeps it).
    """
    return {
        "t1_nominal_per_s": ident.t1_nominal,
        "t2_nominal_per_s": ident.t2_nominal,
        "t1_bounds_per_s": list(ident.t1_bounds),
        "t2_bounds_per_s": list(ident.t2_bounds),
        "static_gain_t1_over_t2": ident.static_gain,
        "c_max": ident.c_max,
        "c_max_all_directions": ident.c_max_all,
    }


def header_lines(s: Mapping[str, Any]) -> list[str]:
    """Return the report's title and version line for the summary ``s``.

    Parameters
    ----------
    s : Mapping
        The run's summary (``results.json``): ``robot``, ``overact_pin_version`` and
        ``settings_hash`` are read.

    Returns
    -------
    list of str
        Markdown lines, the last one blank.

    Examples
    --------
    >>> header_lines({"robot": "planar", "overact_pin_version": "1.0",
    ...               "settings_hash": "ab"})[0]
    '# overact_pin reproduce: planar'
    """
    return [
        f"# overact_pin reproduce: {s['robot']}",
        "",
        f"overact_pin {s['overact_pin_version']}, settings {s['settings_hash']}. Every number "
        "below is in `results.json`.",
        "",
    ]


def warning_lines(s: Mapping[str, Any]) -> list[str]:
    """Return the report's warnings section, or no line when the run warned of nothing.

    Parameters
    ----------
    s : Mapping
        The run's summary; its ``warnings`` (a list of sentences) is read if present.

    Returns
    -------
    list of str
        ``## Warnings`` and one bullet a warning, then a blank line; empty without warnings.

    Examples
    --------
    >>> warning_lines({"warnings": []})
    []
    >>> warning_lines({"warnings": ["w"]})
    ['## Warnings', '', '- **Warning.** w', '']
    """
    if not s.get("warnings"):
        return []
    return ["## Warnings", ""] + [f"- **Warning.** {w}" for w in s["warnings"]] + [""]


def figures_and_timings_lines(figures: Mapping[str, str],
                              timings: Mapping[str, float]) -> list[str]:
    """Return the report's closing sections: every figure with its caption, then the timings.

    Parameters
    ----------
    figures : Mapping
        File name → caption, in the report's order.
    timings : Mapping
        Stage → wall time [s].

    Returns
    -------
    list of str
        ``## Figures`` (a heading and an image a figure) and ``## Timings`` (a table), the
        last line blank.

    Examples
    --------
    >>> figures_and_timings_lines({"a.png": "A"}, {"tuning": 1.0})[-2:]
    ['| tuning | 1.00 |', '']
    """
    lines = ["## Figures", ""]
    for name, caption in figures.items():
        lines += [f"### {caption}", "", f"![{caption}]({name})", ""]
    lines += ["## Timings", "", "| stage | wall time [s] |", "|---|---|"]
    lines += [f"| {k} | {v:.2f} |" for k, v in timings.items()]
    lines.append("")
    return lines


__all__ = ["figures_and_timings_lines", "header_lines", "identified_box", "open_loop_summary",
           "tuning_summary", "warning_lines"]
