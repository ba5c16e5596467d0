"""The report pieces the arm's and the cluster's reports share (pipeline/report_parts.py)."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from overact_pin.pipeline.cluster_layout import CLUSTER_FIGURES
from overact_pin.pipeline.cluster_report import render_cluster_report
from overact_pin.pipeline.report_parts import (
    figures_and_timings_lines,
    header_lines,
    identified_box,
    open_loop_summary,
    warning_lines,
)

CMG = json.loads((Path(__file__).resolve().parent / "data" / "reproduce_cmg.json")
                 .read_text(encoding="utf-8"))["results"]


def _ol(directions, reached, *, feasible=True):
    return SimpleNamespace(max_deviation_deg=1.5, mean_time_to_saturation=0.25,
                           reached=np.asarray(reached), worst_direction=1,
                           directions=np.asarray(directions, dtype=float), feasible=feasible)


def test_open_loop_summary_angle_in_the_plane_only():
    planar = open_loop_summary(_ol([[1.0, 0.0], [0.0, 1.0]], [True, False]))
    assert planar["worst_direction_angle_deg"] == pytest.approx(90.0)
    assert (planar["directions_reaching_saturation"], planar["directions"]) == (1, 2)
    spatial = open_loop_summary(_ol([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], [True, True]))
    assert spatial["worst_direction_angle_deg"] is None


def test_open_loop_summary_no_saturation_anywhere_is_not_feasible():
    assert open_loop_summary(_ol([[1.0, 0.0], [0.0, 1.0]], [True, False]))["feasible"]
    assert not open_loop_summary(_ol([[1.0, 0.0], [0.0, 1.0]], [False, False]))["feasible"]
    assert not open_loop_summary(_ol([[1.0, 0.0], [0.0, 1.0]], [True, True],
                                     feasible=False))["feasible"]


def test_identified_box_keeps_the_results_json_order():
    ident = SimpleNamespace(t1_nominal=20.0, t2_nominal=21.0, t1_bounds=(19.0, 22.0),
                            t2_bounds=(20.0, 23.0), static_gain=0.95, c_max=0.1,
                            c_max_all=0.2)
    box = identified_box(ident)
    assert list(box) == ["t1_nominal_per_s", "t2_nominal_per_s", "t1_bounds_per_s",
                         "t2_bounds_per_s", "static_gain_t1_over_t2", "c_max",
                         "c_max_all_directions"]
    assert box["t2_bounds_per_s"] == [20.0, 23.0]
    assert set(box) <= set(CMG["identification"])  # the cluster's results.json has the block


def test_warnings_section_only_when_the_run_warned():
    assert warning_lines({}) == warning_lines({"warnings": []}) == []
    assert warning_lines({"warnings": ["a", "b"]}) == [
        "## Warnings", "", "- **Warning.** a", "- **Warning.** b", ""]


def test_the_cluster_report_opens_and_closes_with_the_shared_sections():
    text = render_cluster_report(CMG)
    head = "\n".join(header_lines(CMG))
    tail = "\n".join(figures_and_timings_lines(CLUSTER_FIGURES, CMG["timings_s"]))
    assert text.startswith(head) and text.endswith(tail)
    assert f"settings {CMG['settings_hash']}." in head
    for stage, seconds in CMG["timings_s"].items():
        assert f"| {stage} | {seconds:.2f} |" in tail
    assert tail.count("![") == len(CLUSTER_FIGURES)
