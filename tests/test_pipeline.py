"""The end-to-end pipeline (``overact-pin reproduce``): files, numbers, resume, bad input."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest

from overact_pin import ReproduceConfig, RobotSpec, reproduce
from overact_pin.cli import main
from overact_pin.exceptions import CheckpointError, ConfigError, OutputError, UnknownName
from overact_pin.kernels import backend
from overact_pin.pipeline import FIGURES, STAGES, GAConfig, SuiteConfig
from overact_pin.pipeline.folder import RUN_FILES, UNKNOWN_BACKEND
from overact_pin.pipeline.marker import claim

EXPECTED_FILES = [
    "results.json", "report.md", "reproduce.toml", "tuning.toml",
    "tuning.json", "tuning.npz", "open_loop.json", "open_loop.npz",
    "open_loop_default.json", "identification.json", "design.json",
    "closed_loop.json", "closed_loop.npz", "closed_loop_open.json", *FIGURES,
]

#: Smaller than --fast, for the tests that only need a complete run folder.
TINY = ReproduceConfig(suite=SuiteConfig(n_directions=8),
                       ga=GAConfig(generations=2, population=8))


@pytest.fixture(scope="module")
def fast_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int, str, str]:
    """``overact-pin reproduce --fast`` through the CLI, once for the module."""
    out = tmp_path_factory.mktemp("reproduce") / "out"
    import contextlib
    import io

    err, std = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(std):
        code = main(["reproduce", "--fast", "--out", str(out), "--no-progress"])
    return out, code, std.getvalue(), err.getvalue()


def _numbers(results: dict) -> dict:
    """results.json without the wall times (which change from run to run)."""
    return {k: v for k, v in results.items() if k != "timings_s"}


def test_fast_run_writes_every_file(fast_run):
    out, code, stdout, _ = fast_run
    assert code == 0
    for name in EXPECTED_FILES:
        assert (out / name).is_file(), name
        assert (out / name).stat().st_size > 0, name
    assert "PI: K(s) =" in stdout


def test_results_json_has_every_number_with_units(fast_run):
    out = fast_run[0]
    s = json.loads((out / "results.json").read_text())
    d, i, c = s["design"], s["identification"], s["closed_loop"]
    assert d["kp"] > 0 and d["ki_per_s"] > 0 and d["feasible"] is True
    assert d["gamma_coupling"] < d["coupling_bound"]
    assert d["gamma_perf"] >= 1.0  # S/S_des -> 1 at high frequency (spec §6)
    assert i["t1_bounds_per_s"][0] <= i["t1_nominal_per_s"] <= i["t1_bounds_per_s"][1]
    assert 0.5 <= i["static_gain_t1_over_t2"] <= 1.2
    assert 0 <= i["c_max"] < 1
    assert c["max_path_deviation_closed_m"] < c["max_path_deviation_open_m"]
    assert s["tuning"]["evaluated_individuals"] == 2 * 0 + 3 * 12
    assert s["open_loop"]["chosen"]["max_deviation_deg"] <= \
        s["open_loop"]["untuned_default"]["max_deviation_deg"]
    assert set(s["timings_s"]) == set(STAGES)


def test_report_contains_every_figure_and_number(fast_run):
    out = fast_run[0]
    report = (out / "report.md").read_text()
    s = json.loads((out / "results.json").read_text())
    for name in FIGURES:
        assert f"]({name})" in report
    assert "6.56 + 13.74/s" in report and "0.66" in report and "10 × 40" in report
    assert f"{s['design']['kp']:.4g} + {s['design']['ki_per_s']:.4g}/s" in report
    assert f"{s['design']['c_max_used']:.4f}" in report
    assert f"{s['open_loop']['chosen']['max_deviation_deg']:.3f}" in report
    assert f"{s['identification']['t1_nominal_per_s']:.3f}" in report
    assert f"{s['closed_loop']['max_path_deviation_closed_m']:.4g}" in report


def test_rerun_loads_every_stage_and_gives_the_same_numbers(fast_run):
    out = fast_run[0]
    before = json.loads((out / "results.json").read_text())
    cfg = ReproduceConfig.fast()
    seen: list[tuple[str, str]] = []
    result = reproduce(cfg, out, progress=lambda stage, info: seen.append((stage,
                                                                           info["event"])))
    assert [s for s, e in seen if e == "loaded"] == list(STAGES)
    assert all(v == 0.0 for v in result.timings.values())
    after = json.loads((out / "results.json").read_text())
    assert _numbers(after) == _numbers(before)


def test_same_seed_same_numbers_in_a_fresh_folder(fast_run, tmp_path):
    out = fast_run[0]
    before = json.loads((out / "results.json").read_text())
    again = reproduce(ReproduceConfig.fast(), tmp_path / "again")
    assert _numbers(again.summary()) == _numbers(before)


def test_interrupted_run_resumes_from_the_last_finished_stage(tmp_path):
    out = tmp_path / "run"

    class Stop(Exception):
        pass

    def stop_after_identification(stage: str, info: dict) -> None:
        if stage == "identification" and info["event"] == "done":
            raise Stop

    with pytest.raises(Stop):
        reproduce(TINY, out, progress=stop_after_identification)
    assert not (out / "results.json").exists()  # nothing claims to be finished
    state = json.loads((out / "stages" / "state.json").read_text())
    assert state["done"] == ["tuning", "open_loop", "identification"]
    seen: list[tuple[str, str]] = []
    resumed = reproduce(TINY, out, progress=lambda s, i: seen.append((s, i["event"])))
    assert [s for s, e in seen if e == "loaded"] == ["tuning", "open_loop", "identification"]
    assert [s for s, e in seen if e == "start" and s in STAGES] == ["design", "closed_loop"]
    uninterrupted = reproduce(TINY, tmp_path / "straight")
    assert _numbers(resumed.summary()) == _numbers(uninterrupted.summary())


def test_folder_of_another_run_is_refused(tmp_path):
    out = tmp_path / "run"
    reproduce(TINY, out)
    other = dataclasses.replace(TINY, design=dataclasses.replace(TINY.design, wd=2.5))
    with pytest.raises(OutputError, match=rf"holds a 'reproduce' run \(settings "
                       rf"{TINY.settings_hash()}\).*--restart to replace it"):
        reproduce(other, out)
    # --restart (resume=False) overwrites it
    result = reproduce(other, out, resume=False)
    assert json.loads((out / "results.json").read_text())["settings_hash"] == \
        other.settings_hash() == result.config.settings_hash()


def test_workers_do_not_change_the_numbers(tmp_path):
    one = reproduce(TINY, None, workers=1)
    two = reproduce(TINY, None, workers=2)
    s1, s2 = _numbers(one.summary()), _numbers(two.summary())
    # the workers used are recorded (issue 10: they were always written as 1)
    assert (s1["config"]["ga"].pop("workers"), s2["config"]["ga"].pop("workers")) == (1, 2)
    assert s1 == s2
    assert TINY.settings_hash() == dataclasses.replace(
        TINY, ga=dataclasses.replace(TINY.ga, workers=2)).settings_hash()


NUMPY_STAGES = {"tuning": "numpy", "open_loop": "numpy", "identification": "numpy",
                "design": "numpy", "closed_loop": "numpy"}


def test_results_report_the_backend_each_stage_ran_with(tmp_path, monkeypatch):
    # the backend is the one the run resolved when it started, not the one in force when the
    # summary is made (it said "numba" outside the numpy run's scope)
    monkeypatch.setenv(backend.ENVIRONMENT_VARIABLE, "numpy")
    out = tmp_path / "run"
    result = reproduce(TINY, out)
    assert json.loads((out / "results.json").read_text())["backend"] == NUMPY_STAGES
    assert result.summary()["backend"] == NUMPY_STAGES
    monkeypatch.delenv(backend.ENVIRONMENT_VARIABLE)
    assert result.summary()["backend"] == NUMPY_STAGES
    with backend.backend_scope("numpy"):
        in_scope = reproduce(TINY, None)
    assert in_scope.summary()["backend"] == NUMPY_STAGES  # outside the scope it ran in
    if backend.numba_module() is not None:
        with backend.backend_scope("numba"):
            assert result.summary()["backend"] == NUMPY_STAGES


@pytest.mark.skipif(backend.numba_module() is None, reason="needs numba")
def test_the_design_and_the_ramps_run_numpy_under_numba(tmp_path):
    with backend.backend_scope("numba"):
        result = reproduce(TINY, None)
    assert result.summary()["backend"] == {**NUMPY_STAGES, "tuning": "numba",
                                           "open_loop": "numba"}


@pytest.mark.skipif(backend.numba_module() is None, reason="needs numba")
def test_a_resumed_run_reports_the_backend_of_its_loaded_stages(tmp_path, monkeypatch):
    out = tmp_path / "run"

    class Stop(Exception):
        pass

    def stop_after_tuning(stage: str, info: dict) -> None:
        if stage == "tuning" and info["event"] == "done":
            raise Stop

    monkeypatch.setenv(backend.ENVIRONMENT_VARIABLE, "numpy")
    with pytest.raises(Stop):
        reproduce(TINY, out, progress=stop_after_tuning)
    monkeypatch.setenv(backend.ENVIRONMENT_VARIABLE, "numba")  # resumed without numpy
    resumed = reproduce(TINY, out)
    mixed = {**NUMPY_STAGES, "open_loop": "numba"}  # the tuning loaded, run with numpy
    assert resumed.backends == mixed
    assert json.loads((out / "results.json").read_text())["backend"] == mixed
    assert reproduce(TINY, out).backends == mixed  # every stage loaded: the same


def test_a_loaded_stage_of_a_state_without_backends_is_unknown(tmp_path):
    # a folder written before the run state recorded backends
    out = tmp_path / "run"
    reproduce(TINY, out)
    path = out / "stages" / "state.json"
    state = json.loads(path.read_text())
    del state["backends"]
    path.write_text(json.dumps(state))
    loaded = reproduce(TINY, out)
    assert loaded.summary()["backend"] == dict.fromkeys(NUMPY_STAGES, UNKNOWN_BACKEND)
    assert UNKNOWN_BACKEND == "unknown (loaded)"


def test_corrupted_state_is_detected(tmp_path):
    out = tmp_path / "run"
    claim(out, "reproduce", TINY.settings_hash(), files=RUN_FILES)
    (out / "stages").mkdir(parents=True)
    (out / "stages" / "state.json").write_text("{not json")
    with pytest.raises(CheckpointError, match="corrupted"):
        reproduce(TINY, out)


@pytest.mark.slow
def test_fast_on_a_4_joint_planar_arm(tmp_path, four_joint_urdf):
    cfg = ReproduceConfig.fast(robot=RobotSpec(urdf=str(four_joint_urdf), ee_frame="tip",
                                               output="xy"))
    result = reproduce(cfg, tmp_path / "p4r")
    s = result.summary()
    assert result.tuning.space.size == 2 * (2 * 4 + 2)
    assert np.isfinite(s["design"]["gamma_perf"]) and s["design"]["feasible"]
    assert s["open_loop"]["chosen"]["directions_reaching_saturation"] >= 0.75 * 12
    assert np.all(result.design.pole_real_max < 0)
    assert np.all(np.real(result.design.vertex_poles) < 0)


@pytest.mark.slow
def test_fast_on_the_panda_position_output(tmp_path):
    cfg = ReproduceConfig.fast(robot=RobotSpec(example_robot_data="panda",
                                               ee_frame="panda_hand_tcp"))
    result = reproduce(cfg, tmp_path / "panda")
    s = result.summary()
    assert result.open_loop.directions.shape == (12, 3)
    assert s["design"]["feasible"]
    assert s["open_loop"]["chosen"]["directions_reaching_saturation"] >= 0.75 * 12
    assert np.all(np.isfinite(result.closed_loop.y))


# ---------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("toml", "match"),
    [
        ("[ga]\ngeneration = 3\n", r"unknown key 'ga\.generation'.*did you mean 'generations'"),
        ("[ga]\ngenerations = 'three'\n", r"ga\.generations"),
        ("[closed_loop]\nkw = -1.0\n", r"kw = -1\.0, expected > 0"),
        ("[robot]\nexample_robot_data = 'no_such_robot'\nee_frame = 'x'\n",
         r"no robot 'no_such_robot'"),
        ("[robot]\nurdf = 'missing.urdf'\nee_frame = 'tip'\n", r"missing\.urdf.*not found"),
        ("[design]\nxi = 0.0\n", r"xi = 0\.0, expected > 0"),
        ("[plots]\ndpi = 100\n", r"unknown key 'plots'"),
    ],
)
def test_cli_bad_config_is_one_line_and_writes_nothing(tmp_path, capsys, toml, match):
    cfg = tmp_path / "cfg.toml"
    cfg.write_text(toml)
    out = tmp_path / "out"
    code = main(["reproduce", "--config", str(cfg), "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith("overact-pin reproduce: error:")
    assert re.search(match, err), err
    assert not out.exists()


def test_cli_unwritable_output_folder(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    code = main(["reproduce", "--fast", "--out", str(blocker / "out"), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2
    assert "cannot create output folder" in err and len(err.strip().splitlines()) == 1


def test_cli_bad_workers(tmp_path, capsys):
    code = main(["reproduce", "--workers", "0", "--out", str(tmp_path / "o"), "--no-progress"])
    assert code == 2
    assert "--workers 0" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_config_errors_raise_library_exceptions():
    with pytest.raises(ConfigError, match="unknown key"):
        ReproduceConfig.from_mapping({"design": {"gamma": 2.0}})
    with pytest.raises(UnknownName, match="no robot"):
        reproduce(ReproduceConfig(robot=RobotSpec(example_robot_data="nope", ee_frame="x")),
                  None)
    with pytest.raises(OutputError):
        reproduce(TINY, "/proc/overact_pin_cannot_write_here")


def test_the_ramp_stops_short_of_where_the_open_loop_saturated(planar, panda):
    """Planar arm: the sphere's 90 % (the paper's rule, unchanged); elsewhere 90 % of the way
    the manoeuvre went along d before it saturated, which the sphere's ramp overran."""
    from overact_pin.maneuvers import ManeuverSuite
    from overact_pin.open_loop import evaluate_open_loop
    from overact_pin.pipeline.stages import ramp_duration, ramp_duration_of

    suite = ManeuverSuite(n_directions=6)
    res = evaluate_open_loop(planar, "pinv", suite)
    for k in range(6):
        assert ramp_duration_of(planar, suite, res, k, slope=1.0) == ramp_duration(
            planar, suite, res.directions[k], slope=1.0, radius=res.saturation_radius)
    res = evaluate_open_loop(panda, "pinv", suite)
    assert res.saturation_rule == "envelope"
    overran = 0
    for k in range(6):
        went = float((res.y[k, res.n_steps[k]] - res.y[k, 0]) @ res.directions[k])
        t = ramp_duration_of(panda, suite, res, k, slope=1.0)
        assert t == round(0.9 * min(went, float(res.saturation_distance[k])), 2)
        sphere = ramp_duration(panda, suite, res.directions[k], slope=1.0,
                               radius=res.saturation_radius)
        overran += sphere > went
    assert overran >= 1


def test_figures_drawn_in_forked_processes_are_the_same_files(tmp_path, monkeypatch):
    # workers >= 2: the first stages' figures are drawn while the controller is designed
    import overact_pin.pipeline.run as run_module
    from overact_pin.pipeline import figure_writer

    started = []

    def spy(*args, **kwargs):
        pending = figure_writer.start_figures(*args, **kwargs)
        started.append((kwargs.get("in_background", False), pending.forked))
        return pending

    monkeypatch.setattr(run_module, "start_figures", spy)
    one = reproduce(TINY, tmp_path / "one", workers=1)
    two = reproduce(TINY, tmp_path / "two", workers=2)
    forks = figure_writer.can_fork()
    assert started == [(True, 0), (True, 1 if forks else 0)]
    def numbers(result):  # the config differs by its worker count only
        return {k: v for k, v in _numbers(result.summary()).items() if k != "config"}

    assert numbers(one) == numbers(two)
    for name in FIGURES:
        assert (tmp_path / "two" / name).read_bytes() == (tmp_path / "one" / name).read_bytes()


def test_a_stage_failing_while_figures_are_drawn_leaves_no_child(tmp_path, monkeypatch,
                                                               forked_pids):
    import os

    from overact_pin.pipeline import figure_writer, stages

    if not figure_writer.can_fork():
        pytest.skip("figures fork on Linux only")

    def broken_design(*args, **kwargs):
        raise RuntimeError("design failed")

    monkeypatch.setattr(stages, "design", broken_design)
    with pytest.raises(RuntimeError, match="design failed"):
        reproduce(TINY, tmp_path / "run", workers=2)
    assert len(forked_pids) == 1
    with pytest.raises(ChildProcessError):  # the figures' child was killed and reaped
        os.waitpid(forked_pids[0], os.WNOHANG)
    assert not (tmp_path / "run" / "results.json").exists()
