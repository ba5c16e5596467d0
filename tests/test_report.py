"""report.md states only what the run computed (issue 10, items 9 and 10).

The report is rendered for the planar arm, the Panda and a user's URDF (a 4-joint arm with
unequal masses); each sentence that states a fact about the run is checked against the run:
the masses come from the model, the speed of the identified model from t2 and Ts, the
comparison with the paper's gains from the numbers, the budget and search space from the
config. The comparison with the paper's controller no longer hides errors.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from overact_pin import ReproduceConfig, RobotSpec, reproduce
from overact_pin.pipeline import GAConfig, SuiteConfig, render_report, summarize

FOUR_JOINT_URDF = (Path(__file__).resolve().parent / "data" / "planar_4r.urdf").read_text()
MASSES = (2.5, 1.5, 0.75, 0.25)  # the user's arm: not uniform, not 1 kg


def _user_urdf(tmp_path_factory: pytest.TempPathFactory) -> str:
    text = FOUR_JOINT_URDF
    for i, m in enumerate(MASSES, start=1):  # give link i its own mass
        head, sep, tail = text.partition(f'<link name="l{i}">')
        tail = tail.replace('<mass value="1.0"/>', f'<mass value="{m}"/>', 1)
        text = head + sep + tail
    path = tmp_path_factory.mktemp("user") / "my_arm.urdf"
    path.write_text(text)
    return str(path)


ROBOTS = {
    "planar": lambda f: RobotSpec(),
    "panda": lambda f: RobotSpec(example_robot_data="panda", ee_frame="panda_hand_tcp"),
    "user-urdf": lambda f: RobotSpec(urdf=_user_urdf(f), ee_frame="tip", output="xy"),
}


@pytest.fixture(scope="module", params=[
    "planar", pytest.param("panda", marks=pytest.mark.slow), "user-urdf"])
def run(request, tmp_path_factory):
    spec = ROBOTS[request.param](tmp_path_factory)
    cfg = ReproduceConfig(robot=spec, suite=SuiteConfig(n_directions=4),
                          ga=GAConfig(generations=1, population=4))
    result = reproduce(cfg, None)
    s = summarize(result)
    return request.param, result, s, render_report(result, s)


def _bullet(report: str, title: str) -> str:
    (line,) = [ln for ln in report.splitlines() if ln.startswith(f"- **{title}.**")]
    return line


def test_no_sentence_states_what_the_run_did_not_compute(run):
    _, _, _, report = run
    for stale in ("uniform 1 kg rods", "within a few Ts", "faster identified allocator",
                  "(larger t1, t2)", "with the same budget"):
        assert stale not in report


def test_masses_come_from_the_model(run):
    name, result, s, report = run
    model = result.robot.model
    masses = [model.inertias[j].mass for j in range(1, model.njoints)]
    assert s["robot_model"]["total_mass_kg"] == pytest.approx(sum(masses))
    line = _bullet(report, "Closed loop")
    assert f"total {sum(masses):.4g} kg" in line
    if name == "planar":
        assert "3 bodies of 1 kg each" in line
    elif name == "user-urdf":
        for joint, m in zip(("j1", "j2", "j3", "j4"), MASSES, strict=True):
            assert f"{joint} {m:.4g} kg" in line
    else:  # the Panda's links are not uniform
        assert "kg each" not in line and f"{masses[0]:.4g} kg" in line


def test_identification_speed_is_computed_from_t2_and_ts(run):
    _, result, s, report = run
    line = _bullet(report, "Identification")
    t2, ts = s["identification"]["t2_nominal_per_s"], result.open_loop.suite.ts
    assert f"1/t2 = {1e3 / t2:.3g} ms, {1 / t2 / ts:.2g} sampling periods" in line
    assert f"3/t2 = {3e3 / t2:.3g} ms ({3 / t2 / ts:.2g} Ts)" in line
    assert f"tuned {result.tuning.space.allocator} allocator" in line


def test_gains_are_compared_with_the_papers_by_their_numbers(run):
    _, _, s, report = run
    line = _bullet(report, "H∞ synthesis")
    d = s["design"]
    for gain, key, paper in (("kp", "kp", 6.56), ("ki", "ki_per_s", 13.74)):
        ratio = d[key] / paper
        word = "larger" if ratio > 1 else "smaller"
        assert re.search(rf"{gain} {ratio:.3g} times (the paper's|its) {paper} \({word}\)",
                         line), line
    assert f"{d['kp']:.4g} + {d['ki_per_s']:.4g}/s" in line


def test_budget_and_search_space_come_from_the_config(run):
    _, result, s, report = run
    line = _bullet(report, "Allocator tuning")
    assert "with a budget of 1 × 4 (the paper's: 10 × 40)" in line
    assert f"{len(result.tuning.space.names)} genes (±2 decades" in line
    assert f"N = {len(result.open_loop.directions)} directions" in line


def test_paper_controller_errors_surface(run, monkeypatch):
    _, result, s, _ = run

    def broken(*args, **kwargs):
        raise RuntimeError("slycot failed")

    monkeypatch.setattr("overact_pin.hinf.evaluate_design", broken)
    with pytest.raises(RuntimeError, match="slycot failed"):
        render_report(result, s)


def test_paper_controller_line_states_stability_from_the_poles(run):
    _, result, s, report = run
    from overact_pin.hinf import evaluate_design

    d = result.design
    paper = evaluate_design((6.56, 13.74), d.t1_bounds, d.t2_bounds, d.c_max, xi=d.xi,
                            wd=d.wd, structure="pi")
    stable = "stable" if np.all(paper.pole_real_max < 0) else "unstable"
    assert f"({stable}, constraint {'met' if paper.feasible else 'not met'})" in report
