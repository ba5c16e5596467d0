"""The orchestration of the pipeline: stages in order, each saved when done, resumable."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from ..closed_loop import ClosedLoopResult
from ..exceptions import ConfigError, InvalidInput
from ..hinf import PIDesign
from ..identification import Identification, identify
from ..kernels.backend import backend_scope, default_backend
from ..kernels.threads import threads_scope
from . import stages
from .design_mimo import MimoDesign, design_mimo
from .figure_writer import start_figures
from .folder import prepare
from .report import early_figures, write_outputs
from .result import ReproduceResult
from .schema import ReproduceConfig
from .shared_stages import (
    build_problem,
    check_tuning_workers,
    open_loop_stage,
    tuning_stage,
    write_run_outputs,
)
from .stage_runner import StageRunner

if TYPE_CHECKING:
    from ..maneuvers import ManeuverSuite
    from ..open_loop import OpenLoopResult
    from ..robot import Robot
    from ..tuning import TuningResult
    from .cluster import ClusterReproduceResult

#: The stages, in order; each is saved in the output folder under its name.
STAGES = ("tuning", "open_loop", "identification", "design", "closed_loop")
#: The stages of ``[design] method = "both" | "mimo"`` only (after ``design``, ``closed_loop``).
MIMO_STAGES = ("design_mimo", "closed_loop_other")

#: ``progress(stage, info)`` when a stage starts/ends and after each generation of the tuning.
ProgressCallback = Callable[[str, dict[str, Any]], None]


def reproduce(
    config: ReproduceConfig | None = None,
    out: str | os.PathLike[str] | None = "overact_pin_out",
    *,
    workers: int | None = None,
    resume: bool = True,
    progress: ProgressCallback | None = None,
) -> ReproduceResult | ClusterReproduceResult:
    """Run the paper's whole procedure (see the module docstring); return every result.

    On the built-in CMG cluster (``[robot] builtin = "cmg_pyramid"``) this is
    :func:`~overact_pin.pipeline.cluster.reproduce_cluster` (the closed loop is then the
    spacecraft's slews) and the result a
    :class:`~overact_pin.pipeline.cluster.ClusterReproduceResult`.

    Parameters
    ----------
    config
        Settings (default: the paper's, on the built-in planar arm).
    out
        Output folder (created); ``None`` keeps everything in memory.
    workers
        Workers of the genetic tuning (threads over the compiled kernels, or processes) and,
        on Linux, processes that draw the figures (:mod:`.figure_writer`); overrides
        ``config.ga.workers``, the result's ``config`` records the number used. The numbers
        do not depend on it. Where the tuning starts worker processes (every robot but the
        planar arm's EKF on numba, :func:`overact_pin.tuning.tune_allocator`), a script must
        call ``reproduce`` under ``if __name__ == "__main__":``; without the guard the call is
        refused before the output folder is made.
    resume
        Continue from the stages already saved in ``out`` by a run with the same settings.
        A folder holding a run with other settings is refused (:class:`CheckpointError`).
    progress
        ``progress(stage, info)`` called when a stage starts/ends and after each generation.

    Returns
    -------
    ReproduceResult or ClusterReproduceResult

    Raises
    ------
    OutputError
        ``out`` holds files of no run, or another run (another command, or other settings
        and ``resume=True``); nothing is written then.
    CheckpointError
        A saved stage is corrupted or changed since it was saved.

    Warns
    -----
    RunWarning
        The chosen allocator reaches the saturation radius in none of the directions (also in
        ``result.warnings``, ``results.json`` and ``report.md``).
    """
    cfg = config or ReproduceConfig()
    if not isinstance(cfg, ReproduceConfig):
        raise InvalidInput(f"config is a {type(cfg).__name__}, expected ReproduceConfig",
                           name="config", value=cfg)
    if workers is not None:  # recorded in reproduce.toml and results.json (not in the hash)
        cfg = dataclasses.replace(cfg, ga=dataclasses.replace(cfg.ga, workers=workers))
    if progress is not None and not callable(progress):
        raise InvalidInput(f"progress = {progress!r}, expected a callable or None",
                           name="progress", value=progress)
    if cfg.robot.is_cluster and cfg.design.method != "small_gain":
        raise ConfigError(f"design.method = {cfg.design.method!r} tunes the arms' PI per axis; "
                          "the CMG cluster's attitude PD has its own design, expected "
                          "'small_gain'", key="design.method", value=cfg.design.method)
    if cfg.robot.is_cluster:
        from .cluster import reproduce_cluster

        return reproduce_cluster(cfg, out, workers=workers, resume=resume, progress=progress)
    report = progress or (lambda stage, info: None)
    # the backend is resolved once, here: every stage computes with it or with its own
    # (stages.stage_backends), and the result records which (results.json's "backend")
    backend = default_backend()
    robot, suite, space = build_problem(cfg)  # checked before the folder is touched
    check_tuning_workers(robot, suite, space, cfg)  # before the folder, too
    folder = prepare(out, cfg, resume=resume) if out is not None else None
    stage = StageRunner(folder, cfg, report, backends=stages.stage_backends(backend))
    # every compiled kernel of the run on at most its workers threads (the open loop's too)
    with backend_scope(backend), threads_scope(cfg.ga.workers):
        tuning = tuning_stage(stage, robot, suite, space, cfg=cfg)
        open_loop, open_loop_default, notes = open_loop_stage(stage, robot, tuning, suite)
        ident = stage("identification",
                      lambda: identify(open_loop, window=cfg.identification.window),
                      Identification.load, lambda v, p: v.save(p))
        # the first stages' figures are drawn in a forked process while the controller is
        # designed
        early = None if folder is None else start_figures(
            early_figures(tuning, open_loop, ident), folder, workers=cfg.ga.workers,
            in_background=True)
        try:
            result = _design_and_closed_loop(stage, cfg, robot, suite, tuning, open_loop,
                                             open_loop_default, ident, notes)
        except BaseException:
            if early is not None:
                early.cancel()
            raise
    write_run_outputs(stage, lambda f: write_outputs(result, f, early=early))
    return result


def _design_and_closed_loop(
    stage: StageRunner, cfg: ReproduceConfig, robot: Robot, suite: ManeuverSuite,
    tuning: TuningResult, open_loop: OpenLoopResult, open_loop_default: OpenLoopResult,
    ident: Identification, notes: list[str],
) -> ReproduceResult:
    """Run (or load) the stages from the design on; return the run's result."""
    design = stage("design", lambda: stages.design(cfg.design, ident), PIDesign.load,
                   lambda v, p: v.save(p))
    method = cfg.design.method

    def run_design_mimo() -> MimoDesign:
        with backend_scope(stages.DESIGN_BACKEND):
            return design_mimo(design, xi=cfg.design.xi, wd=cfg.design.wd)

    mimo = None if method == "small_gain" else stage(
        "design_mimo", run_design_mimo, MimoDesign.load, lambda v, p: v.save(p))
    drives = mimo if method == "mimo" and mimo is not None else design

    def run_closed_loop() -> tuple[ClosedLoopResult, ClosedLoopResult]:
        return stages.closed_loop(robot, cfg.closed_loop, suite,
                                  allocator=tuning.space.allocator, params=tuning.chosen,
                                  open_loop=open_loop, design=drives)

    closed, closed_open = stage(
        "closed_loop", run_closed_loop,
        lambda p: (ClosedLoopResult.load(p.with_name("closed_loop")),
                   ClosedLoopResult.load(p.with_name("closed_loop_open"))),
        lambda v, p: (v[0].save(p.with_name("closed_loop")),
                      v[1].save(p.with_name("closed_loop_open"))),
    )
    other = None
    if mimo is not None:  # the controlled ramp of the design that does not drive closed_loop
        controller = design.controller if drives is mimo else mimo.controller
        other = stage("closed_loop_other", lambda: stages.ramp_run(
            robot, cfg.closed_loop, suite, allocator=tuning.space.allocator,
            params=tuning.chosen, open_loop=open_loop, controller=controller),
            ClosedLoopResult.load, lambda v, p: v.save(p))
    return ReproduceResult(cfg, tuning, open_loop, open_loop_default, ident, design, closed,
                           closed_open, stage.timings, stage.folder, warnings=tuple(notes),
                           design_mimo=mimo, closed_loop_other=other, robot=robot,
                           backends=stage.backends)


__all__ = ["STAGES", "ProgressCallback", "reproduce"]
