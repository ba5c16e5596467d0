"""``reproduce`` on the CMG cluster: the stages, the run folder, the report tied to the numbers."""

from __future__ import annotations

import contextlib
import io
import json
import re
from pathlib import Path

import numpy as np
import pytest

from overact_pin import ReproduceConfig, RobotSpec, reproduce
from overact_pin.cli import main
from overact_pin.exceptions import ConfigError, InvalidInput, OutputError
from overact_pin.kernels.backend import default_backend
from overact_pin.pipeline.cluster import (
    SLEWS,
    check_cluster_config,
    closed_loop_settings,
    reproduce_cluster,
    stage_backends,
)
from overact_pin.pipeline.cluster_layout import CLUSTER_FIGURES, CLUSTER_STAGE_FILES, LAWS
from overact_pin.pipeline.cluster_report import LAW_LABELS
from overact_pin.pipeline.folder import RUN_FILES
from overact_pin.pipeline.schema import ClosedLoopConfig, DesignConfig, GAConfig

#: The --fast budget as a config file (~35 s; a smaller budget chooses an EKF whose coupling
#: c ≈ 0.99 leaves the attitude design no room: gains ~100× smaller and no slew completes).
FAST_TOML = """\
[robot]
builtin = "cmg_pyramid"

[suite]
n_directions = 12

[ga]
generations = 3
population = 12
"""


def _cli(*argv: str) -> tuple[int, str, str]:
    err, std = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(std):
        code = main(list(argv))
    return code, std.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def cluster_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, int, str]:
    """The config-file form through the CLI, once for the module."""
    tmp = tmp_path_factory.mktemp("cluster")
    cfg = tmp / "cmg.toml"
    cfg.write_text(FAST_TOML)
    out = tmp / "out"
    code, stdout, _ = _cli("reproduce", "--config", str(cfg), "--out", str(out),
                           "--no-progress")
    return out, cfg, code, stdout


def _results(out: Path) -> dict:
    return json.loads((out / "results.json").read_text())


# ----------------------------------------------------------------------- the robot and config
def test_cluster_spec_builds_the_cmg_robot_from_zero_momentum():
    spec = RobotSpec(builtin="cmg_pyramid")
    robot = spec.build()
    assert (robot.n, robot.m, robot.name) == (4, 3, "cmg_pyramid")
    q0 = spec.initial_configuration(robot)
    np.testing.assert_array_equal(q0, np.zeros(4))
    np.testing.assert_allclose(robot.output(q0), 0.0, atol=1e-15)
    assert RobotSpec.named("cmg_pyramid") == spec and spec.is_cluster and spec.is_builtin
    assert not RobotSpec().is_cluster


@pytest.mark.parametrize("kwargs, match", [
    ({"builtin": "cmg_pyramid", "ee_frame": "ee"}, "'ee_frame' does not apply"),
    ({"builtin": "cmg_pyramid", "output": "xy"}, "'output' does not apply"),
    ({"builtin": "cmg_pyramid", "fixed_base": True}, "not to the built-in 'cmg_pyramid'"),
    ({"builtin": "cmg"}, "expected one of 'planar_3r', 'cmg_pyramid'"),
])
def test_cluster_spec_bad_input(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        RobotSpec(**kwargs)


@pytest.mark.parametrize("cfg, match", [
    (ReproduceConfig(design=DesignConfig(xi=0.5)), r"design\.xi = 0\.5 does not apply"),
    (ReproduceConfig(closed_loop=ClosedLoopConfig(slope=0.5)),
     r"closed_loop\.slope = 0\.5 does not apply"),
    (ReproduceConfig(closed_loop=ClosedLoopConfig(model_error=0.1)),
     r"closed_loop\.model_error = 0\.1 does not apply"),
    (ReproduceConfig(closed_loop=ClosedLoopConfig(integrator="LSODA")),
     r"closed_loop\.integrator = 'LSODA', expected 'RK45'"),
])
def test_settings_of_the_arm_are_refused_on_the_cluster(cfg, match, tmp_path):
    with pytest.raises(ConfigError, match=match):
        check_cluster_config(cfg)
    cluster = ReproduceConfig(robot=RobotSpec(builtin="cmg_pyramid"), design=cfg.design,
                              closed_loop=cfg.closed_loop)
    with pytest.raises(ConfigError, match=match):
        reproduce(cluster, out=tmp_path / "out")
    assert not (tmp_path / "out").exists()  # refused before the folder is touched


def test_closed_loop_table_maps_onto_the_slews():
    assert closed_loop_settings(ClosedLoopConfig()) == {"kw": 100.0, "integrator": "dopri5",
                                                        "duration": 30.0}
    assert closed_loop_settings(ClosedLoopConfig(kw=50.0, duration=12.0, integrator="rk4")) == \
        {"kw": 50.0, "integrator": "rk4", "duration": 12.0}


def test_reproduce_cluster_refuses_an_arm():
    with pytest.raises(ConfigError, match="is not the CMG cluster"):
        reproduce_cluster(ReproduceConfig(), out=None)
    with pytest.raises(InvalidInput, match="expected ReproduceConfig"):
        reproduce_cluster({"robot": "cmg_pyramid"}, out=None)  # type: ignore[arg-type]


def test_every_cluster_file_is_in_the_run_marker_list():
    assert set(CLUSTER_STAGE_FILES) | set(CLUSTER_FIGURES) <= set(RUN_FILES)
    assert len(RUN_FILES) == len(set(RUN_FILES))
    assert tuple(SLEWS) == ("slew_30deg", "singular_slew")


# ----------------------------------------------------------------------- one run (slow)
@pytest.mark.slow
def test_cluster_run_writes_every_file(cluster_run):
    out, _, code, stdout = cluster_run
    assert code == 0
    for name in (*CLUSTER_STAGE_FILES, *CLUSTER_FIGURES, "results.json", "report.md",
                 "reproduce.toml", "tuning.toml"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    marker = json.loads((out / "overact_pin_run.json").read_text())
    assert set(marker["runs"]) == {"reproduce"}
    assert "singular_slew: ekf" in stdout and "attitude PD: kp_hat" in stdout


@pytest.mark.slow
def test_cluster_results_put_the_laws_side_by_side(cluster_run):
    s = _results(cluster_run[0])
    assert s["robot"] == "cmg_pyramid" and s["robot_model"]["outputs"] == 3
    assert s["config"]["robot"]["builtin"] == "cmg_pyramid"
    assert s["open_loop"]["chosen"]["directions"] == 12
    for name in SLEWS:
        laws = s["closed_loop"]["slews"][name]["laws"]
        assert list(laws) == list(LAWS)
        for row in laws.values():
            for key in ("slew_time_s", "final_pointing_error_deg", "max_torque_error_Nm",
                        "max_gimbal_rate_rad_per_s", "min_det_aat_h0_6"):
                assert key in row
            assert row["max_gimbal_rate_rad_per_s"] <= 2.0 * 1.001  # the loops track the limit
    sing = s["closed_loop"]["slews"]["singular_slew"]["laws"]
    # issue 14's check: the pseudo-inverse stalls at the singularity, EKF and SR dither leave it
    assert not sing["pinv"]["completed"] and sing["pinv"]["rate_limit_fraction"] > 0.95
    assert sing["ekf"]["completed"] and sing["sr_dither"]["completed"]
    assert sing["pinv"]["min_det_aat_h0_6"] < 1e-12   # it starts on the singularity
    assert s["design"]["feasible"]
    # the allocators of every stage but the design run on the run's backend
    b = default_backend()  # written out, not recomputed by the function under test
    assert s["backend"] == {"tuning": b, "open_loop": b, "identification": b, "design": "numpy",
                            "closed_loop": b}
    assert stage_backends(b) == s["backend"]
    assert s["backend"]["design"] == "numpy"


@pytest.mark.slow
def test_cluster_report_prints_the_numbers_of_results_json(cluster_run):
    out = cluster_run[0]
    s, report = _results(out), (out / "report.md").read_text()
    assert f"settings {s['settings_hash']}" in report
    for name in SLEWS:
        for law in LAWS:
            r = s["closed_loop"]["slews"][name]["laws"][law]
            t = "—" if r["slew_time_s"] is None else f"{r['slew_time_s']:.2f}"
            row = (f"| {LAW_LABELS[law]} | {'yes' if r['completed'] else 'no'} | {t} | "
                   f"{r['final_pointing_error_deg']:.3g} | {r['max_torque_error_Nm']:.3g} |")
            assert row in report, row
    sing = s["closed_loop"]["slews"]["singular_slew"]["laws"]
    sentence = re.search(r"On the singular slew, (.*)\n", report).group(1)
    for law in LAWS:
        label = LAW_LABELS[law]
        if sing[law]["completed"]:
            assert f"{label} in {sing[law]['slew_time_s']:.2f} s" in sentence
        else:
            assert f"the {label} does not" in sentence
    d = s["design"]
    assert f"{d['kp_hat_per_s2']:.4g}, {d['kd_hat_per_s']:.4g}" in report
    i = s["identification"]
    assert f"{i['t2_nominal_per_s']:.4g} ({i['t2_bounds_per_s'][0]:.4g}" in report
    for name in CLUSTER_FIGURES:
        assert f"]({name})" in report


@pytest.mark.slow
def test_cluster_run_resumes_and_refuses_other_settings(cluster_run):
    out, cfg, _, _ = cluster_run
    before = _results(out)
    code, _, err = _cli("reproduce", "--config", str(cfg), "--out", str(out))
    assert code == 0 and err.count("loaded from the previous run") == 5
    after = _results(out)
    assert {k: v for k, v in after.items() if k != "timings_s"} == \
        {k: v for k, v in before.items() if k != "timings_s"}
    # --robot cmg_pyramid --fast is the same run as the config file: everything loads
    code, _, err = _cli("reproduce", "--robot", "cmg_pyramid", "--fast", "--out", str(out))
    assert code == 0 and err.count("loaded from the previous run") == 5
    with pytest.raises(OutputError, match="--restart"):
        reproduce(ReproduceConfig.fast(robot=RobotSpec(builtin="cmg_pyramid"),
                                       ga=GAConfig(generations=2, population=12)), out=out)


@pytest.mark.slow
def test_cluster_compare_tunes_every_allocator_and_slews_each(cluster_run):
    """Issue 15 on the cluster: every candidate tuned with the run's budget and seed, its
    chosen point steering the singular slew with the run's PD; the run's results and report
    gain the comparison."""
    from overact_pin.pipeline.compare import default_candidates

    out, cfg, _, _ = cluster_run
    code, stdout, _ = _cli("reproduce", "--config", str(cfg), "--out", str(out), "--compare",
                           "--no-progress")
    assert code == 0
    labels = [c.label for c in default_candidates()]
    comparison = _results(out)["comparison"]
    assert comparison["slew"] == "singular_slew"
    rows = {r["label"]: r for r in comparison["allocators"]}
    assert list(rows) == labels
    sing = _results(out)["closed_loop"]["slews"]["singular_slew"]["laws"]
    for r in rows.values():
        assert r["hypervolume_deg_s"] > 0 and r["front_size"] >= 1
        assert r["slew_min_det_aat_h0_6"] == pytest.approx(sing["pinv"]["min_det_aat_h0_6"])
    # the EKF candidate is the run's own tuning (same space, budget, seed): the same slew
    assert rows["ekf"]["slew_time_s"] == sing["ekf"]["slew_time_s"]
    report = (out / "report.md").read_text()
    assert "## Every allocator tuned on the same suite" in report
    for label in labels:
        assert f"| {label} |" in report and f"| {label} |" in stdout
    assert (out / "compare" / "pareto_fronts.png").is_file()
