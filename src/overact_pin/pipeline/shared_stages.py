"""The steps the arm's and the cluster's orchestrations run the same way.

:func:`~overact_pin.pipeline.reproduce` (the arms) and
:func:`~overact_pin.pipeline.cluster.reproduce_cluster` (the CMG cluster) differ from the
identification on; before it they build and check the same problem, tune the allocator with
the same checkpoint and progress rules and evaluate the chosen point and the untuned default on
the same suite, and at the end both write their outputs the same way. Those steps are here,
each on the run's :class:`~overact_pin.pipeline.stage_runner.StageRunner`.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from pathlib import Path

from .._workers import check_main_guard, pool_context
from ..exceptions import CheckpointError, RunWarning
from ..maneuvers import ManeuverSuite
from ..open_loop import OpenLoopResult
from ..open_loop.evaluate import uses_maneuver_kernel
from ..robot import Robot
from ..tuning import SearchSpace, TuningResult, tune_allocator
from . import stages
from .folder import TUNING_CHECKPOINT
from .schema import ReproduceConfig
from .stage_runner import StageRunner


def build_problem(cfg: ReproduceConfig) -> tuple[Robot, ManeuverSuite, SearchSpace]:
    """Return the run's robot, manoeuvre suite and search space, checked against each other.

    Everything that can be checked is checked here, before the run folder is touched.

    Parameters
    ----------
    cfg : ReproduceConfig
        The run's settings (``[robot]``, ``[suite]``, ``[search]``).

    Returns
    -------
    tuple
        ``(robot, suite, space)``.

    Raises
    ------
    InvalidInput
        The suite or the search space does not fit the robot.
    """
    robot = cfg.robot.build()
    q0 = cfg.robot.initial_configuration(robot)
    suite = cfg.suite.build(robot, q0)
    space = stages.search_space(cfg.search, robot)
    space.check_robot(robot)
    suite.check_robot(robot)
    return robot, suite, space


def tuning_stage(stage: StageRunner, robot: Robot, suite: ManeuverSuite, space: SearchSpace,
                 *, cfg: ReproduceConfig) -> TuningResult:
    """Run (or load) the ``tuning`` stage: NSGA-II with a checkpoint in the run folder.

    A run folder keeps the tuning's checkpoint and resumes it; each generation is reported to
    the run's progress callback as ``("tuning", {"event": "generation", ...})``.

    Parameters
    ----------
    stage : StageRunner
        The run's stage runner (its folder and progress callback).
    robot, suite, space
        The problem of :func:`build_problem`.
    cfg : ReproduceConfig
        The run's settings (``[ga]``: budget, seed, workers, dask).

    Returns
    -------
    TuningResult

    Raises
    ------
    CheckpointError
        The checkpoint belongs to other settings or another pymoo; the message says to start
        afresh with ``--restart`` (``resume=False``).
    """
    folder, report, ga = stage.folder, stage.progress, cfg.ga

    def tune() -> TuningResult:
        ckpt = folder / TUNING_CHECKPOINT if folder is not None else None
        try:
            return tune_allocator(
                robot, suite, space, generations=ga.generations, population=ga.population,
                rng=ga.seed, workers=ga.workers, dask=ga.dask, checkpoint=ckpt,
                resume=ckpt is not None and ckpt.exists(),
                progress=lambda g, G, info: report("tuning", {
                    "event": "generation", "generation": g, "generations": G, **info}),
            )
        except CheckpointError as e:  # reproduce's way to start afresh is --restart
            message = e.message.replace("delete it or run without resume",
                                        "use --restart (resume=False) to start afresh")
            raise CheckpointError(message, **e.data) from e

    result: TuningResult = stage("tuning", tune, TuningResult.load, lambda v, p: v.save(p))
    return result


def open_loop_stage(stage: StageRunner, robot: Robot, tuning: TuningResult,
                    suite: ManeuverSuite) -> tuple[OpenLoopResult, OpenLoopResult, list[str]]:
    """Run (or load) the ``open_loop`` stage and warn of what is suspicious in it.

    Parameters
    ----------
    stage : StageRunner
        The run's stage runner.
    robot, tuning, suite
        The robot, the ``tuning`` stage's result and the manoeuvre suite.

    Returns
    -------
    tuple
        ``(chosen, untuned_default, notes)``: the suite with the chosen point and with the
        untuned default (:func:`.stages.open_loop`), and the run's warnings
        (:func:`.stages.open_loop_warnings`).

    Warns
    -----
    RunWarning
        Each note, pointing at the caller of ``reproduce``.
    """
    chosen, default = stage(
        "open_loop", lambda: stages.open_loop(robot, tuning, suite),
        lambda p: (OpenLoopResult.load(p.with_name("open_loop")),
                   OpenLoopResult.load(p.with_name("open_loop_default"))),
        lambda v, p: (v[0].save(p.with_name("open_loop")),
                      v[1].save(p.with_name("open_loop_default"))),
    )
    notes = stages.open_loop_warnings(chosen)
    for note in notes:
        warnings.warn(note, RunWarning, stacklevel=3)
    return chosen, default, notes


def write_run_outputs(stage: StageRunner, write: Callable[[Path], None]) -> None:
    """Write the run's outputs with ``write(folder)``, reported as the ``report`` stage.

    Nothing happens for a run without a folder.

    Parameters
    ----------
    stage : StageRunner
        The run's stage runner.
    write : callable
        ``write(folder)``: the figures, ``results.json`` and ``report.md``.
    """
    if stage.folder is None:
        return
    stage.progress("report", {"event": "start"})
    write(stage.folder)
    stage.progress("report", {"event": "done"})


def check_tuning_workers(robot: Robot, suite: ManeuverSuite, space: SearchSpace,
                         cfg: ReproduceConfig) -> None:
    """Refuse an unguarded script's tuning on worker processes, before the folder is touched.

    A script that starts worker processes needs the ``__main__`` guard. The tuning starts
    ``[ga] workers`` processes unless dask runs it or its generations run as the one compiled
    manoeuvre kernel (the EKF on a planar arm with numba, on threads:
    :func:`overact_pin.tuning.evaluators.make_evaluator`).

    Raises
    ------
    InvalidInput
        As :func:`overact_pin._workers.check_main_guard`, naming ``reproduce``.
    """
    ga = cfg.ga
    if ga.dask is None and ga.workers > 1 and not uses_maneuver_kernel(
            robot, suite, allocator=space.allocator):
        check_main_guard("reproduce", ga.workers, pool_context().get_start_method())


__all__ = ["build_problem", "check_tuning_workers", "open_loop_stage", "tuning_stage",
           "write_run_outputs"]
