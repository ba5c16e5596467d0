"""The computations of the pipeline's stages that are more than one library call.

Each takes the configuration tables it needs and the previous stages' results; the orchestration
(saving, resuming, progress) is :func:`overact_pin.pipeline.reproduce`'s.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..allocators import AllocatorParams, make_allocator
from ..closed_loop import ClosedLoopResult, simulate_closed_loop
from ..hinf import PIDesign, synthesize_pi
from ..identification import Identification
from ..kernels.backend import backend_scope
from ..maneuvers import ManeuverSuite
from ..open_loop import OpenLoopResult, evaluate_open_loop
from ..references import Ramp
from ..robot import Robot
from ..tuning import SearchSpace, TuningResult
from .design_mimo import MimoDesign
from .schema import ClosedLoopConfig, DesignConfig, SearchConfig

#: Backend of the closed-loop stage's ramps (:func:`ramp_run`), whatever the run's backend: the
#: numpy reference loop. The stage simulates two ramps of ≈ 1–2 s (100–200 samples), ≈ 0.05
#: CPU-s in numpy; the compiled closed loop (:mod:`overact_pin.kernels.closed_loop`) runs them
#: in ≈ 0.01 s but costs ≈ 8.5 CPU-s of compilation in the first run after an install (its
#: kernels are not on the tuning's path) and ≈ 0.4 CPU-s of loading from numba's cache in every
#: later run (issue 16 item 4, ``benchmarks/bench_cold_start.py``). Long simulations keep
#: :func:`~overact_pin.closed_loop.simulate_closed_loop`'s default backend.
CLOSED_LOOP_BACKEND = "numpy"
#: Backend of the design stage (:func:`design`), whatever the run's backend: numpy. The
#: structured tuner's compiled scalar-loop kernels (:mod:`overact_pin.structured.siso`) give
#: the numpy path's numbers bit for bit, but one ``synthesize_pi`` does not repay them: on the
#: seed-0 box the first call costs ≈ 0.81 CPU-s with numba (the kernels loaded from numba's
#: cache) against ≈ 0.75 with numpy, and ≈ 4.9 CPU-s of compilation in the first run after an
#: install (issue 16 item 4, ``benchmarks/bench_cold_start.py``). Repeated designs (a script
#: calling :func:`~overact_pin.hinf.synthesize_pi` in a loop) keep the default backend.
DESIGN_BACKEND = "numpy"
#: Backend of the arm's identification stage: numpy, whatever the run's backend. It is a
#: least-squares fit (scipy) of the saved open-loop runs; no compiled kernel exists for it.
IDENTIFICATION_BACKEND = "numpy"


def stage_backends(backend: str) -> dict[str, str]:
    """Return the backend of each stage of an arm's run whose backend is ``backend``.

    The tuning and the open loop run on ``backend`` (their manoeuvre kernels and allocators);
    the identification on :data:`IDENTIFICATION_BACKEND`, the designs (``design``,
    ``design_mimo``) on :data:`DESIGN_BACKEND`, the ramps (``closed_loop``,
    ``closed_loop_other``) on :data:`CLOSED_LOOP_BACKEND`.

    Example
    -------
    >>> stage_backends("numba")["tuning"], stage_backends("numba")["design"]
    ('numba', 'numpy')
    """
    return {"tuning": backend, "open_loop": backend, "identification": IDENTIFICATION_BACKEND,
            "design": DESIGN_BACKEND, "design_mimo": DESIGN_BACKEND,
            "closed_loop": CLOSED_LOOP_BACKEND, "closed_loop_other": CLOSED_LOOP_BACKEND}


def search_space(search: SearchConfig, robot: Robot) -> SearchSpace:
    """Return the genetic search space of the ``[search]`` table for ``robot``."""
    return SearchSpace.default(robot, form=search.form, decades=search.decades,
                               bounds=search.bounds or None)


def open_loop(robot: Robot, tuning: TuningResult,
              suite: ManeuverSuite) -> tuple[OpenLoopResult, OpenLoopResult]:
    """Return the manoeuvre suite with the chosen point and with the untuned default (Fig 6).

    The untuned default is the search space's base parameters (the spec §2 defaults unless
    the space was built on others).
    """
    chosen = evaluate_open_loop(robot, tuning.chosen, suite)
    default = evaluate_open_loop(robot, tuning.space.base, suite)
    return chosen, default


def open_loop_warnings(chosen: OpenLoopResult) -> list[str]:
    """Return what is suspicious in the chosen point's open loop (RunWarning messages).

    A chosen allocator that reaches the saturation radius in none of the directions scores
    the penalty time everywhere: its "mean time to saturation" says nothing and the
    identification fits manoeuvres that never got there.
    """
    reached = int(np.sum(chosen.reached))
    if reached:
        return []
    return [f"the chosen allocator reaches the saturation radius in 0 of its "
            f"{len(chosen.reached)} directions (within t_max = {chosen.suite.t_max} s): the "
            "run is not feasible in the paper's sense (its mean time to saturation is the "
            "penalty time, and the identification fits manoeuvres that never reach saturation); "
            "widen the search space, raise [suite] t_max, or check the robot"]


def design(dc: DesignConfig, ident: Identification) -> PIDesign:
    """Return the robust controller of the ``[design]`` table on the identified box (§5).

    It runs on :data:`DESIGN_BACKEND`.
    """
    c_max = ident.c_max if dc.c_max == "fit" else ident.worst_cross_peak
    with backend_scope(DESIGN_BACKEND):
        return synthesize_pi(ident.t1_bounds, ident.t2_bounds, c_max, xi=dc.xi, wd=dc.wd,
                             structure=dc.structure, gamma_max=dc.gamma_max)


def closed_loop(
    robot: Robot, cc: ClosedLoopConfig, suite: ManeuverSuite, *, allocator: str,
    params: AllocatorParams, open_loop: OpenLoopResult, design: PIDesign | MimoDesign,
) -> tuple[ClosedLoopResult, ClosedLoopResult]:
    """Run the paper's Fig 12 test: a ramp of slope V along the worst open-loop direction.

    Returns the run with ``design``'s controller and the run without (feed-forward only), both
    with the allocator ``allocator`` of parameters ``params``.
    """
    runs = [ramp_run(robot, cc, suite, allocator=allocator, params=params, open_loop=open_loop,
                     controller=controller) for controller in (design.controller, None)]
    return runs[0], runs[1]


def ramp_run(
    robot: Robot, cc: ClosedLoopConfig, suite: ManeuverSuite, *, allocator: str,
    params: AllocatorParams, open_loop: OpenLoopResult, controller: Any,
) -> ClosedLoopResult:
    """Return one run of :func:`closed_loop`'s ramp with ``controller`` (``None``: open loop).

    The allocator and the loop run on :data:`CLOSED_LOOP_BACKEND`.
    """
    k = open_loop.worst_direction
    direction = open_loop.directions[k]
    slope = cc.slope if cc.slope is not None else suite.speed
    duration = cc.duration if cc.duration is not None else ramp_duration_of(
        robot, suite, open_loop, k, slope=slope)
    reference = Ramp(tuple(direction), slope=slope, origin=None)
    alloc = make_allocator(allocator, robot, ts=suite.ts, params=params,
                           backend=CLOSED_LOOP_BACKEND)
    return simulate_closed_loop(
        robot, alloc, controller, reference, duration, kw=cc.kw,
        model_error=cc.model_error, integrator=cc.integrator,
        q0=suite.initial_configuration(robot), backend=CLOSED_LOOP_BACKEND,
    )


def ramp_duration(robot: Robot, suite: ManeuverSuite, direction: np.ndarray, *, slope: float,
                  radius: float) -> float:
    """Time [s] for the ramp from y(q0) to cover 90 % of the way to the saturation sphere."""
    y0 = robot.output(suite.initial_configuration(robot)) - robot.base_output
    # solve |y0 + s d| = radius for s > 0
    b = float(y0 @ direction)
    c = float(y0 @ y0) - radius**2
    s = -b + np.sqrt(max(b * b - c, 0.0))
    return round(0.9 * s / slope, 2)


def ramp_duration_of(robot: Robot, suite: ManeuverSuite, open_loop: OpenLoopResult, k: int, *,
                     slope: float) -> float:
    """Time [s] for the ramp along manoeuvre ``k``'s direction to cover 90 % of its way.

    The radius rule (the planar arm): 90 % of the way to the saturation sphere
    (:func:`ramp_duration`). The envelope rule (every other robot, issue 13 item 5): 90 % of
    the way the open-loop manoeuvre went along d before it ended — at the envelope along d, or
    at the joint limit that stopped it first (the sphere is then only a scale: a ramp to it
    runs past what the arm can follow along d).
    """
    direction = open_loop.directions[k]
    sphere = ramp_duration(robot, suite, direction, slope=slope,
                           radius=open_loop.saturation_radius)
    if open_loop.saturation_rule == "radius":
        return sphere
    y = open_loop.y[k]
    went = float((y[int(open_loop.n_steps[k])] - y[0]) @ direction)
    dist = open_loop.saturation_distance  # set by OpenLoopResult.__post_init__
    way = went if dist is None else min(went, float(dist[k]))
    return round(0.9 * way / slope, 2) if way > 0.0 else sphere


__all__ = ["CLOSED_LOOP_BACKEND", "DESIGN_BACKEND", "IDENTIFICATION_BACKEND", "closed_loop",
           "design", "open_loop", "open_loop_warnings", "ramp_duration", "ramp_duration_of",
           "ramp_run", "search_space", "stage_backends"]
