"""The steps both orchestrations share (pipeline/shared_stages.py), on the arm and the cluster."""

from __future__ import annotations

import inspect
import warnings

import numpy as np
import pytest

from overact_pin.exceptions import CheckpointError, RunWarning
from overact_pin.pipeline import GAConfig, ReproduceConfig, SuiteConfig
from overact_pin.pipeline.folder import TUNING_CHECKPOINT
from overact_pin.pipeline.shared_stages import (
    build_problem,
    open_loop_stage,
    tuning_stage,
    write_run_outputs,
)
from overact_pin.pipeline.stage_runner import StageRunner
from overact_pin.robot_spec import RobotSpec

TINY = ReproduceConfig(suite=SuiteConfig(n_directions=4), ga=GAConfig(generations=1,
                                                                      population=4))
CLUSTER = ReproduceConfig(robot=RobotSpec(builtin="cmg_pyramid"),
                          suite=SuiteConfig(n_directions=4),
                          ga=GAConfig(generations=1, population=4))


def _events() -> tuple[list[tuple[str, str]], StageRunner]:
    seen: list[tuple[str, str]] = []
    return seen, StageRunner(None, TINY, lambda name, info: seen.append((name, info["event"])))


@pytest.mark.parametrize("cfg", [TINY, CLUSTER], ids=["planar", "cmg"])
def test_build_problem_matches_robot_suite_and_space(cfg):
    robot, suite, space = build_problem(cfg)
    assert suite.directions(robot.m).shape == (4, robot.m) and robot.m == (
        3 if cfg.robot.is_cluster else 2)
    assert space.allocator == "ekf" and len(space.names) > 0
    np.testing.assert_array_equal(suite.initial_configuration(robot),
                                  cfg.robot.initial_configuration(robot))


def test_tuning_stage_reports_each_generation_and_the_stage():
    seen, stage = _events()
    robot, suite, space = build_problem(TINY)
    tuning = tuning_stage(stage, robot, suite, space, cfg=TINY)
    assert tuning.generations == 1 and tuning.population == 4
    assert seen[0] == ("tuning", "start") and seen[-1] == ("tuning", "done")
    assert ("tuning", "generation") in seen
    chosen, default, notes = open_loop_stage(stage, robot, tuning, suite)
    assert chosen.directions.shape == default.directions.shape == (4, 2)
    assert isinstance(notes, list)
    assert set(stage.timings) == {"tuning", "open_loop"}


def test_an_old_checkpoint_says_use_restart(tmp_path):
    """Both reproduce commands start afresh with --restart, not 'run without resume'."""
    (tmp_path / TUNING_CHECKPOINT).parent.mkdir(parents=True)
    (tmp_path / TUNING_CHECKPOINT).write_bytes(b"overact_pin tuning checkpoint v1\n{}\n")
    robot, suite, space = build_problem(TINY)
    stage = StageRunner(tmp_path, TINY, lambda name, info: None)
    with pytest.raises(CheckpointError, match=r"has format 1.*use --restart \(resume=False\)"):
        tuning_stage(stage, robot, suite, space, cfg=TINY)


def test_open_loop_stage_warns_at_the_callers_line():
    seen, stage = _events()
    robot, suite, space = build_problem(TINY)
    tuning = tuning_stage(stage, robot, suite, space, cfg=TINY)
    far = SuiteConfig(n_directions=4, t_max=0.02)  # no direction reaches saturation so soon
    cfg = ReproduceConfig(suite=far, ga=TINY.ga)
    _, short, _ = build_problem(cfg)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")

        def caller():
            return open_loop_stage(StageRunner(None, cfg, lambda n, i: None), robot, tuning,
                                   short)

        here = inspect.currentframe().f_lineno + 1  # type: ignore[union-attr]
        *_, notes = caller()  # like reproduce(): the warning points at its caller, this line
    ours = [w for w in caught if w.category is RunWarning]
    assert notes and [str(w.message) for w in ours] == notes
    assert all((w.filename, w.lineno) == (__file__, here) for w in ours)


def test_write_run_outputs_only_with_a_folder(tmp_path):
    written, seen = [], []
    write_run_outputs(StageRunner(None, TINY, lambda n, i: seen.append(n)), written.append)
    assert written == [] and seen == []
    write_run_outputs(StageRunner(tmp_path, TINY, lambda n, i: seen.append((n, i["event"]))),
                      written.append)
    assert written == [tmp_path] and seen == [("report", "start"), ("report", "done")]
