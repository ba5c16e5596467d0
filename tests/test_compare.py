"""Every allocator tuned on the same suite (issue 15 item 2): compare, its folder, its CLI."""

import json

import numpy as np
import pytest
from pymoo.indicators.hv import HV

from overact_pin.cli import main
from overact_pin.exceptions import InvalidInput
from overact_pin.maneuvers import ManeuverSuite
from overact_pin.open_loop import evaluate_open_loop
from overact_pin.pipeline.compare import (
    Candidate,
    compare_allocators,
    default_candidates,
    write_comparison,
)

CANDIDATES = [Candidate("dls", "dls"), Candidate("gradient_projection", "gradient_projection")]
BUDGET = {"generations": 2, "population": 4, "rng": 0}


@pytest.fixture(scope="module")
def small_suite():
    return ManeuverSuite(n_directions=6, t_max=1.5)


@pytest.fixture(scope="module")
def comparison(planar, small_suite):
    return compare_allocators(planar, small_suite, candidates=CANDIDATES, **BUDGET)


def test_every_candidate_tuned_with_the_same_budget_and_seed(comparison):
    assert [e.label for e in comparison.entries] == ["dls", "gradient_projection"]
    for e in comparison.entries:
        assert (e.tuning.generations, e.tuning.population) == (2, 4)
        assert e.tuning.seed == comparison.entries[0].tuning.seed  # drawn from the same rng
        assert e.tuning.allocator == e.allocator


def test_hypervolumes_against_pymoo_with_one_reference(comparison):
    ref = comparison.reference
    for e in comparison.entries:
        assert np.all(e.front < ref)  # the common reference is beyond every front
        assert e.hypervolume == pytest.approx(HV(ref_point=ref)(e.front), rel=1e-12)


def test_table_rows_are_the_fronts_numbers(planar, small_suite, comparison):
    for e, row in zip(comparison.entries, comparison.table(), strict=True):
        assert row["best_max_deviation_deg"] == e.front[:, 0].min()
        assert row["best_mean_time_to_saturation_s"] == e.front[:, 1].min()
        assert [row["chosen_max_deviation_deg"], row["chosen_mean_time_to_saturation_s"]] == \
            e.tuning.chosen_criteria.tolist()
        assert set(row["chosen_params"]) == set(e.tuning.space.names)
        # the closed loop ran on the chosen point's worst open-loop direction
        chosen = evaluate_open_loop(planar, e.tuning.chosen, small_suite)
        assert row["closed_loop_direction"] == chosen.worst_direction
        assert row["closed_loop_max_path_deviation_m"] == e.closed_loop.max_path_deviation
        assert 0 < e.closed_loop.max_path_deviation < 0.1
    text = comparison.markdown()
    assert "| dls |" in text and "| gradient_projection |" in text


def test_figure_overlays_every_front(comparison):
    fig = comparison.plot()
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert sum(lbl.startswith(("dls (HV", "gradient_projection (HV")) for lbl in labels) == 2


def test_written_folder(comparison, tmp_path):
    written = write_comparison(comparison, tmp_path)
    data = json.loads((tmp_path / "results.json").read_text())
    assert [r["label"] for r in data["comparison"]["allocators"]] == ["dls",
                                                                     "gradient_projection"]
    assert (tmp_path / "report.md").read_text().count("| dls |") == 1
    assert (tmp_path / "pareto_fronts.png").stat().st_size > 0 and len(written) == 7


def test_default_candidates_cover_every_tunable_allocator():
    labels = [c.label for c in default_candidates()]
    assert labels[:4] == ["ekf", "dls", "dls_nakamura", "gradient_projection"]
    assert "qp" in labels  # qpsolvers + daqp are installed here


def test_duplicate_labels_are_refused(planar, small_suite):
    with pytest.raises(InvalidInput, match="distinct labels"):
        compare_allocators(planar, small_suite, candidates=[Candidate("a", "dls")] * 2)


def test_cli_compare_writes_its_own_folder_and_resumes(tmp_path, capsys):
    cfg = tmp_path / "tuning.toml"
    cfg.write_text("[suite]\nn_directions = 4\nt_max = 1.5\n")
    out = tmp_path / "cmp"
    common = ["compare", "--config", str(cfg), "--allocators", "dls,gradient_projection",
              "--generations", "1", "--population", "4", "--no-progress"]
    argv = [*common, "--seed", "3", "--out", str(out)]
    assert main(argv) == 0
    first = json.loads((out / "results.json").read_text())
    assert "| gradient_projection |" in capsys.readouterr().out
    assert sorted(p.name for p in (out / "checkpoints").iterdir()) == [
        "dls.ckpt", "gradient_projection.ckpt"]
    assert main(argv) == 0  # same settings: resumed from the finished checkpoints
    assert json.loads((out / "results.json").read_text()) == first
    # another comparison in the same folder needs --restart
    assert main([*common, "--seed", "4", "--out", str(out)]) == 2
    assert "--restart" in capsys.readouterr().err
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    assert main([*common, "--out", str(foreign)]) == 2
    assert "not an overact_pin run folder" in capsys.readouterr().err
    assert main(["compare", "--allocators", "dsl", "--out", str(tmp_path / "x")]) == 2
    assert "unknown allocator label 'dsl'" in capsys.readouterr().err


@pytest.mark.slow
def test_reproduce_compare_adds_the_comparison_to_the_run(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["reproduce", "--fast", "--compare", "--out", str(out), "--no-progress"]) == 0
    data = json.loads((out / "results.json").read_text())
    rows = data["comparison"]["allocators"]
    assert [r["label"] for r in rows] == [c.label for c in default_candidates()]
    assert data["comparison"]["seed"] == 0 and data["comparison"]["generations"] == 3
    # the EKF row is the reproduce run's own tuning (same budget, seed, suite, space)
    ekf = rows[0]
    chosen = data["open_loop"]["chosen"]
    # the comparison reads the tuning's record, reproduce re-evaluates the chosen point: the
    # same manoeuvre kernel on either backend, bit for bit
    assert ekf["chosen_max_deviation_deg"] == chosen["max_deviation_deg"]
    report = (out / "report.md").read_text()
    assert report.count("## Every allocator tuned on the same suite") == 1
    assert (out / "compare" / "pareto_fronts.png").is_file()


def test_the_cluster_entry_shares_the_criteria_columns(comparison):
    from types import SimpleNamespace

    from overact_pin.pipeline.cluster_compare import ClusterCompareEntry

    e = comparison.entries[0]
    slew = SimpleNamespace(slew_time=float("inf"), completed=False, final_error_deg=1.0,
                           max_torque_error=2.0, max_gimbal_rate=3.0, saturation_fraction=0.5,
                           min_det_aat=0.1)
    row = ClusterCompareEntry(e.label, e.allocator, e.tuning, e.hypervolume, slew).row()
    arm = e.row()
    first = list(e.criteria_row())
    assert list(row)[:6] == first == list(arm)[:6]
    assert {k: row[k] for k in first} == {k: arm[k] for k in first}
    assert row["slew_time_s"] is None and row["front_size"] == arm["front_size"]


def test_add_to_run_replaces_an_earlier_comparison_section(comparison, tmp_path):
    from overact_pin.pipeline.compare import add_to_run

    (tmp_path / "results.json").write_text(json.dumps({"tuning": {"generations": 2}}))
    (tmp_path / "report.md").write_text("# run\n\ntext\n")
    for _ in range(2):  # a second comparison replaces the first section
        add_to_run(tmp_path, comparison.summary(), comparison.markdown())
    data = json.loads((tmp_path / "results.json").read_text())
    assert data["tuning"] == {"generations": 2} and data["comparison"] == json.loads(
        json.dumps(comparison.summary()))
    report = (tmp_path / "report.md").read_text()
    assert report.startswith("# run\n\ntext\n")
    assert report.count("## Every allocator tuned on the same suite") == 1
    assert report.endswith("![fronts](compare/pareto_fronts.png)\n")
