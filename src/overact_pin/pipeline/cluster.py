"""The whole procedure on the CMG pyramid cluster (``reproduce --robot cmg_pyramid``).

The paper's stages, with the cluster's own high-level loop (issues 13 §6 and 14):

1. ``tuning`` — NSGA-II over the EKF allocator's covariances on the manoeuvre suite in 3-D
   (:func:`~overact_pin.directions.unit_directions`), q = the four gimbal angles δ, y = the
   rotor momentum h(δ) [N·m·s] of :meth:`Robot.cmg_pyramid <overact_pin.robot.Robot.cmg_pyramid>`,
   from δ = 0 (:data:`~overact_pin.robot_spec.CMG_Q0`);
2. ``open_loop`` — that suite with the chosen point and with the untuned default;
3. ``identification`` — the block "allocator + gimbal rate loops" on the free-flying multibody
   spacecraft (:func:`~overact_pin.spacecraft.identify.identify_steering`, the tuned EKF
   allocator driving the gimbals), fitted with the m × m coupled first-order model
   (m = 3, C_c = I + c (11ᵀ − I)/(m − 1));
4. ``design`` — the attitude PD by structured H∞ over the identified box and a ±20 % inertia
   range (:func:`~overact_pin.spacecraft.design.design_from_identification`);
5. ``closed_loop`` — the spacecraft's slews (:data:`SLEWS`: 30° about x from δ = 0, and 30°
   through the elliptic internal singularity) with that PD, for the tuned EKF, the
   pseudo-inverse and the SR inverse with dither side by side
   (:data:`~overact_pin.pipeline.cluster_layout.LAWS`,
   :func:`~overact_pin.spacecraft.compare.compare_slews`).

The run folder follows the arm's rules (:mod:`~overact_pin.pipeline.folder`,
:mod:`~overact_pin.pipeline.marker`): claimed by a marker, each stage saved with its checksums,
a resume only under the same settings hash. ``[closed_loop]`` reads ``kw`` (the gimbal rate
loops' gain [1/s]), ``duration`` (of each slew [s], default :data:`DEFAULT_SLEW_DURATION`) and
``integrator`` (``"RK45"``, the default, is the package's own Dormand–Prince 5(4), the same
tableau as solve_ivp's RK45; or a name of :data:`~overact_pin.spacecraft.INTEGRATORS`); the
ramp's ``slope`` and ``model_error`` and the ``[design]`` table (the arm's PI template) do
not apply and must be left at their defaults.

Example
-------
>>> from overact_pin.pipeline import ReproduceConfig
>>> from overact_pin.robot_spec import RobotSpec
>>> cfg = ReproduceConfig.fast(robot=RobotSpec(builtin="cmg_pyramid"))
>>> result = reproduce_cluster(cfg, out=None)          # doctest: +SKIP
>>> result.slews["singular_slew"].result("pinv").completed   # doctest: +SKIP
False
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..allocators import make_allocator
from ..exceptions import ConfigError, InvalidInput
from ..identification import Identification
from ..kernels.backend import backend_scope, default_backend
from ..kernels.threads import threads_scope
from ..open_loop import OpenLoopResult
from ..robot import Robot
from ..spacecraft import INTEGRATORS, Slew, SlewResult, Spacecraft, build_spacecraft
from ..spacecraft import singular_slew as _singular
from ..spacecraft.compare import SlewComparison, compare_slews
from ..spacecraft.design import AttitudeDesign, design_from_identification
from ..spacecraft.identify import identify_steering
from ..spacecraft.steering import AllocatorSteering
from ..tuning import TuningResult
from .cluster_layout import LAWS, SLEW_NAMES, slew_stem
from .folder import prepare
from .schema import ClosedLoopConfig, DesignConfig, ReproduceConfig
from .shared_stages import (
    build_problem,
    check_tuning_workers,
    open_loop_stage,
    tuning_stage,
    write_run_outputs,
)
from .stage_runner import StageRunner
from .stages import DESIGN_BACKEND

#: The slews of the closed-loop stage (issue 14 §3): a 30° rest-to-rest slew about the bus x
#: axis from δ = 0, and the 30° slew about −x from the elliptic singularity δ = (−90°, 0, 90°, 0)
#: (its first demand is along the singular direction).
SLEWS: dict[str, Slew] = dict(zip(SLEW_NAMES, (Slew((1.0, 0.0, 0.0), math.radians(30.0)),
                                                _singular()), strict=True))
#: Simulated time of each slew [s] when ``[closed_loop] duration`` is not set (the designed PD
#: settles both slews to 0.1° in under 25 s).
DEFAULT_SLEW_DURATION = 30.0


@dataclasses.dataclass(frozen=True)
class ClusterReproduceResult:
    """Everything the cluster's pipeline produced (also written to the output folder).

    Attributes
    ----------
    config
        The configuration used.
    tuning
        The genetic tuning of the EKF allocator on the momentum output (Fig 5).
    open_loop, open_loop_default
        The 3-D manoeuvre suite with the chosen point and with the untuned default (Fig 6).
    identification
        "Allocator + gimbal loops" identified on the multibody spacecraft (Fig 8, 9).
    design
        The attitude PD by structured H∞ (Fig 11).
    slews
        One :class:`~overact_pin.spacecraft.compare.SlewComparison` per slew of
        :data:`SLEWS` (Fig 12), laws in the order of
        :data:`~overact_pin.pipeline.cluster_layout.LAWS`.
    timings
        Wall time of each stage [s] (0 for a stage loaded from a previous run).
    out
        The output folder, or ``None``.
    warnings
        What the run found suspicious (also in ``results.json`` and ``report.md``).
    robot
        The allocation model (:meth:`Robot.cmg_pyramid`).
    spacecraft
        The free-flying model of the identification and the slews.
    backends
        The compute backend each stage ran with (:func:`stage_backends`; ``results.json``'s
        ``"backend"``); a loaded stage has the backend of the run that computed it.
    """

    config: ReproduceConfig
    tuning: TuningResult
    open_loop: OpenLoopResult
    open_loop_default: OpenLoopResult
    identification: Identification
    design: AttitudeDesign
    slews: dict[str, SlewComparison]
    timings: dict[str, float]
    out: Path | None
    warnings: tuple[str, ...] = ()
    robot: Robot | None = dataclasses.field(default=None, compare=False, repr=False)
    spacecraft: Spacecraft | None = dataclasses.field(default=None, compare=False, repr=False)
    backends: dict[str, str] = dataclasses.field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """Every headline number, with units in the key names (``results.json``)."""
        from .cluster_report import summarize_cluster

        return summarize_cluster(self)


def stage_backends(backend: str) -> dict[str, str]:
    """Return the backend of each stage of a cluster run whose backend is ``backend``.

    The tuning, the open loop, the identification and the tuned allocator's slews run their
    allocator (the tuned EKF) on ``backend``; the spacecraft's dynamics run in numpy, and so do
    the slews' reference laws (the pseudo-inverse and the SR inverse with dither of
    :mod:`overact_pin.spacecraft.steering`, closed forms that ``closed_loop``'s entry does not
    cover); the attitude design runs on :data:`~overact_pin.pipeline.stages.DESIGN_BACKEND`
    (the structured tuner's compiled kernels are for scalar loops, which its problem has not).

    Example
    -------
    >>> stage_backends("numba")["closed_loop"], stage_backends("numba")["design"]
    ('numba', 'numpy')
    """
    return {"tuning": backend, "open_loop": backend, "identification": backend,
            "design": DESIGN_BACKEND, "closed_loop": backend}


def closed_loop_settings(cc: ClosedLoopConfig) -> dict[str, Any]:
    """Return the :func:`~overact_pin.spacecraft.slew.simulate_slew` options of ``[closed_loop]``.

    Raises
    ------
    ConfigError
        ``slope`` or ``model_error`` set (the arm's ramp; not the cluster's), or an integrator
        that is neither ``"RK45"`` nor one of the spacecraft's.
    """
    for key in ("slope", "model_error"):
        if getattr(cc, key) is not None:
            raise ConfigError(f"closed_loop.{key} = {getattr(cc, key)!r} does not apply to "
                              "the CMG cluster (its closed loop is the spacecraft's slews); "
                              "leave it unset", key=f"closed_loop.{key}", value=getattr(cc, key))
    integrator = "dopri5" if cc.integrator == "RK45" else cc.integrator
    if integrator not in INTEGRATORS:
        raise ConfigError(f"closed_loop.integrator = {cc.integrator!r}, expected 'RK45' (the "
                          f"package's Dormand–Prince) or one of {list(INTEGRATORS)} for the "
                          "CMG cluster", key="closed_loop.integrator", value=cc.integrator,
                          valid=["RK45", *INTEGRATORS])
    duration = DEFAULT_SLEW_DURATION if cc.duration is None else float(cc.duration)
    return {"kw": float(cc.kw), "integrator": integrator, "duration": duration}


def check_cluster_config(cfg: ReproduceConfig) -> None:
    """Refuse the settings that do not apply to the cluster (module docstring).

    Raises
    ------
    ConfigError
        A ``[design]`` key other than its default, or a ``[closed_loop]`` key of the arm's ramp.
    """
    default = DesignConfig()
    changed = [f.name for f in dataclasses.fields(DesignConfig)
               if getattr(cfg.design, f.name) != getattr(default, f.name)]
    if changed:
        raise ConfigError(f"design.{changed[0]} = {getattr(cfg.design, changed[0])!r} does not "
                          "apply to the CMG cluster: its attitude PD has its own template "
                          "(overact_pin.spacecraft.design); leave [design] at its defaults",
                          key=f"design.{changed[0]}", value=getattr(cfg.design, changed[0]))
    closed_loop_settings(cfg.closed_loop)


def tuned_steering(robot: Robot, tuning: TuningResult) -> AllocatorSteering:
    """Return the tuned allocator (chosen point) as a steering law named after it."""
    alloc = make_allocator(tuning.space.allocator, robot, params=tuning.chosen)
    steer = AllocatorSteering(alloc)
    steer.name = tuning.space.allocator
    return steer


def run_slews(spacecraft: Spacecraft, robot: Robot, tuning: TuningResult, *,
              design: AttitudeDesign, cc: ClosedLoopConfig) -> dict[str, SlewComparison]:
    """Simulate every slew of :data:`SLEWS` for every law of ``LAWS`` with ``design``'s PD."""
    opts = closed_loop_settings(cc)
    out = {}
    for name, slew in SLEWS.items():
        laws = [tuned_steering(robot, tuning) if law == tuning.space.allocator else law
                for law in LAWS]
        out[name] = compare_slews(spacecraft, laws, slew, controller=design.controller, **opts)
    return out


def reproduce_cluster(
    config: ReproduceConfig,
    out: str | os.PathLike[str] | None = "overact_pin_out",
    *,
    workers: int | None = None,
    resume: bool = True,
    progress: Callable[[str, dict[str, Any]], None] | None = None,
) -> ClusterReproduceResult:
    """Run the procedure on the CMG cluster (module docstring); return every result.

    Parameters and errors as :func:`overact_pin.pipeline.reproduce`, which calls this when
    ``config.robot`` is the built-in ``"cmg_pyramid"``.

    Returns
    -------
    ClusterReproduceResult

    Raises
    ------
    ConfigError
        ``config.robot`` is not the cluster, or a setting that does not apply to it
        (:func:`check_cluster_config`).
    """
    cfg = config
    if not isinstance(cfg, ReproduceConfig):
        raise InvalidInput(f"config is a {type(cfg).__name__}, expected ReproduceConfig",
                           name="config", value=cfg)
    if not cfg.robot.is_cluster:
        raise ConfigError(f"robot {cfg.robot.label!r} is not the CMG cluster; "
                          "reproduce_cluster() runs [robot] builtin = 'cmg_pyramid'",
                          key="robot", value=cfg.robot.label)
    if workers is not None:
        cfg = dataclasses.replace(cfg, ga=dataclasses.replace(cfg.ga, workers=workers))
    check_cluster_config(cfg)
    report = progress or (lambda stage, info: None)
    backend = default_backend()  # once, as the arm's reproduce
    robot, suite, space = build_problem(cfg)
    check_tuning_workers(robot, suite, space, cfg)  # before the folder, too
    spacecraft = build_spacecraft()
    folder = prepare(out, cfg, resume=resume) if out is not None else None
    stage = StageRunner(folder, cfg, report, backends=stage_backends(backend))
    # every compiled kernel of the run on at most its workers threads (the open loop's too)
    with backend_scope(backend), threads_scope(cfg.ga.workers):
        tuning = tuning_stage(stage, robot, suite, space, cfg=cfg)
        open_loop, open_loop_default, notes = open_loop_stage(stage, robot, tuning, suite)
        opts = closed_loop_settings(cfg.closed_loop)
        ident = stage("identification",
                      lambda: identify_steering(spacecraft, tuned_steering(robot, tuning),
                                                kw=opts["kw"], integrator=opts["integrator"]),
                      Identification.load, lambda v, p: v.save(p))
        inertia = spacecraft.total_inertia(spacecraft.configuration())

        def design_stage() -> AttitudeDesign:
            with backend_scope(DESIGN_BACKEND):
                return design_from_identification(ident, inertia)

        design = stage("design", design_stage, AttitudeDesign.load, lambda v, p: v.save(p))

        def load_slews(p: Path) -> dict[str, SlewComparison]:
            return {s: SlewComparison(tuple(SlewResult.load(p.with_name(slew_stem(s, law)))
                                            for law in LAWS)) for s in SLEWS}

        def save_slews(v: dict[str, SlewComparison], p: Path) -> None:
            for s, cmp in v.items():
                for law, res in zip(LAWS, cmp.results, strict=True):
                    res.save(p.with_name(slew_stem(s, law)))

        slews = stage("closed_loop",
                      lambda: run_slews(spacecraft, robot, tuning, design=design,
                                        cc=cfg.closed_loop),
                      load_slews, save_slews)
    result = ClusterReproduceResult(cfg, tuning, open_loop, open_loop_default, ident, design,
                                    slews, stage.timings, folder, warnings=tuple(notes),
                                    robot=robot, spacecraft=spacecraft, backends=stage.backends)
    from .cluster_report import write_cluster_outputs

    write_run_outputs(stage, lambda f: write_cluster_outputs(result, f))
    return result


__all__ = ["DEFAULT_SLEW_DURATION", "SLEWS", "ClusterReproduceResult", "check_cluster_config",
           "closed_loop_settings", "reproduce_cluster", "run_slews", "stage_backends",
           "tuned_steering"]
