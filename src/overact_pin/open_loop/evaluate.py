"""The entry points of the open-loop manoeuvres: one allocator setting, or a batch of P.

Example
-------
>>> from overact_pin import Robot
>>> from overact_pin.maneuvers import ManeuverSuite
>>> res = evaluate_open_loop(Robot.planar_3r(), "ekf", ManeuverSuite(n_directions=4))
>>> res.deviation_deg.shape, bool(res.reached.all()), res.feasible
((4,), True, True)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np

from .._validation import FloatArray
from ..allocators.base import Allocator, AllocatorParams
from ..allocators.resolve import resolve_allocator as resolve
from ..exceptions import InvalidInput, UnknownName
from ..kernels.backend import resolve_backend
from ..kernels.threads import threads_scope
from ..maneuvers import ManeuverSuite
from ..robot import Robot
from .batched import simulate_batch
from .compiled import planar_runs
from .reference import simulate_reference
from .result import BatchEvaluation, OpenLoopResult
from .saturation import SaturationRule

Method = Literal["batched", "reference"]


def evaluate_open_loop(
    robot: Robot,
    allocator_or_params: Allocator | AllocatorParams | str = "ekf",
    suite: ManeuverSuite | None = None,
    *,
    method: Method = "batched",
    backend: str | None = None,
) -> OpenLoopResult:
    """Run every manoeuvre of ``suite`` with an allocator on the kinematic model (spec §1, §3).

    Parameters
    ----------
    robot
        The robot.
    allocator_or_params
        An :class:`~overact_pin.allocators.base.Allocator` (its parameters are used; its ``ts``
        must equal ``suite.ts``), a registry name (``"ekf"``, ``"pinv"``, ...; default
        parameters), or a parameter dataclass (``EKFParams`` → the EKF allocator).
    suite
        The manoeuvres; ``None`` = ``ManeuverSuite.for_robot(robot)``.
    method
        ``"batched"`` (all directions in lock-step, the fast path) or ``"reference"`` (one
        simulation at a time, for tests).
    backend
        Backend of an allocator built here from a name or parameters (``"numba"``,
        ``"numpy"``, ``None``: numba where it imports); an allocator instance keeps its own.

    Returns
    -------
    OpenLoopResult
        Trajectories, the two criteria per direction, their aggregates and the monitor.

    Example
    -------
    >>> from overact_pin import Robot
    >>> from overact_pin.maneuvers import ManeuverSuite
    >>> res = evaluate_open_loop(Robot.planar_3r(), "pinv", ManeuverSuite(n_directions=6))
    >>> res.t.shape, res.q.shape
    ((501,), (6, 501, 3))
    """
    suite = ManeuverSuite.for_robot(robot) if suite is None else suite
    q0 = suite.check_robot(robot)
    alloc = resolve(robot, allocator_or_params, ts=suite.ts, name="allocator_or_params",
                    backend=backend)
    directions = suite.directions(robot.m)
    if method not in ("batched", "reference"):
        raise UnknownName(f"unknown method {method!r}; valid: 'batched', 'reference'",
                          name=method, valid=["batched", "reference"])
    rule = SaturationRule.build(robot, suite, q0, directions)
    if method == "batched":
        runs = (planar_runs(robot, alloc, directions, suite, radius=rule.radius)
                if rule.kind == "radius" else None)
        if runs is None:
            batch = alloc.batched(len(directions), params=[alloc.params] * len(directions))
            runs = simulate_batch(robot, batch, q0, directions, suite, rule, record=True)
    else:
        runs = simulate_reference(robot, alloc, q0, directions, suite, rule)
    K = suite.n_steps_max
    ydot = np.full_like(runs.y, np.nan)
    ydot[:, 0] = 0.0
    ydot[:, 1:] = np.diff(runs.y, axis=1) / suite.ts
    return OpenLoopResult(
        directions=directions,
        t=np.arange(K + 1, dtype=np.float64) * suite.ts,
        q=runs.q,
        y=runs.y,
        ydot=ydot,
        n_steps=runs.n_steps,
        reached=runs.reached,
        deviation_deg=runs.deviation_deg,
        time_to_saturation=runs.time,
        p_eig_min=runs.p_eig_min,
        p_eig_max=runs.p_eig_max,
        finite=runs.finite,
        stable=runs.stable,
        suite=suite,
        allocator=alloc.name,
        params=alloc.params.to_dict(),
        robot=robot.name,
        saturation_radius=rule.radius,
        base_output=np.asarray(robot.base_output, dtype=np.float64),
        method=method,
        end_reason=runs.end_reason,
        saturation_distance=rule.distance,
        saturation_rule=rule.kind,
    )


def evaluate_batch(
    robot: Robot,
    params_list: Sequence[AllocatorParams],
    suite: ManeuverSuite,
    *,
    allocator: str = "ekf",
    backend: str | None = None,
    workers: int | None = None,
) -> BatchEvaluation:
    """Criteria of P parameter settings: P·N manoeuvres in one lock-step batch.

    The genetic tuner's evaluation: individual ``p``'s N manoeuvres are rows
    ``p·N … p·N + N − 1``; rows are dropped as their manoeuvres end. A row's numbers do not
    depend on the other rows, so any split of ``params_list`` into chunks gives the same
    result, bit for bit.

    Parameters
    ----------
    robot
        The robot.
    params_list
        P parameter dataclasses of the ``allocator``'s type.
    suite
        The manoeuvres.
    allocator
        Registry name of the allocator the parameters belong to (default ``"ekf"``).
    backend
        ``"numba"``, ``"numpy"`` or ``None`` (numba where it imports). With numba, the EKF on
        a planar arm under the radius rule runs as one compiled kernel per call
        (:func:`overact_pin.kernels.maneuver.evaluate_planar_batch`, rows in parallel);
        otherwise this driver runs with the allocator's compiled batch step.
    workers
        Threads of the compiled kernels (the manoeuvre kernel, the allocator's batch step);
        default: the enclosing :func:`overact_pin.kernels.threads.threads_scope`, else numba's
        thread count. Checked on both backends (an integer ≥ 1 or ``None``); the numpy
        backend runs on the calling thread whatever it says.

    Returns
    -------
    BatchEvaluation
        ``criteria`` (P, 2), ``feasible`` (P,) and the per-direction values (P, N).

    Example
    -------
    >>> from overact_pin import Robot
    >>> from overact_pin.allocators import EKFParams
    >>> from overact_pin.maneuvers import ManeuverSuite
    >>> ev = evaluate_batch(Robot.planar_3r(), [EKFParams()] * 2, ManeuverSuite(n_directions=4))
    >>> ev.criteria.shape, ev.feasible.tolist()
    ((2, 2), [True, True])
    """
    params_list = list(params_list)
    if not params_list:
        raise InvalidInput("params_list is empty, expected at least one parameter setting",
                           name="params_list", value=params_list)
    q0 = suite.check_robot(robot)
    backend = resolve_backend(backend)
    proto = resolve(robot, allocator, ts=suite.ts, name="allocator", backend=backend)
    ptype = type(proto).Params
    for i, p in enumerate(params_list):
        if not isinstance(p, ptype):
            raise InvalidInput(
                f"params_list[{i}] is a {type(p).__name__}, expected {ptype.__name__} for the "
                f"{allocator!r} allocator", name="params_list", value=p,
            )
    dirs = suite.directions(robot.m)
    rule = SaturationRule.build(robot, suite, q0, dirs)
    geom = _kernel_geometry(robot, proto.name, rule.kind, backend)
    if geom is not None:
        from ..kernels.maneuver import evaluate_planar_batch

        return evaluate_planar_batch(robot, params_list, suite,  # type: ignore[arg-type]
                                     geometry=geom, radius=rule.radius, workers=workers)
    N, P = len(dirs), len(params_list)
    rows = [p for p in params_list for _ in range(N)]
    # only the verdict of the monitor is needed: no eigenvalues at every step (EKF)
    options = ({"eigenvalues_every_step": False}
               if "eigenvalues_every_step" in proto.batch_options else {})
    batch = proto.batched(P * N, params=rows, **options)
    with threads_scope(workers):  # the allocator's compiled batch step: ≤ workers threads
        runs = simulate_batch(robot, batch, q0, np.tile(dirs, (P, 1)), suite, rule.tiled(P),
                              record=False)
    dev = runs.deviation_deg.reshape(P, N)
    time = runs.time.reshape(P, N)
    ok = (runs.finite & runs.stable).reshape(P, N).all(axis=1)
    criteria = np.stack([dev.max(axis=1), time.mean(axis=1)], axis=1)
    return BatchEvaluation(criteria=criteria, feasible=ok, deviation_deg=dev,
                           time_to_saturation=time, reached=runs.reached.reshape(P, N))


def _kernel_geometry(robot: Robot, allocator: str, rule: str,
                     backend: str) -> FloatArray | None:
    """Return the planar geometry if the compiled manoeuvre kernel runs the batch, else None.

    ``rule``: the suite's saturation rule on ``robot`` (``"radius"`` or ``"envelope"``).
    """
    if backend != "numba" or allocator != "ekf" or rule != "radius":
        return None
    from ..kernels.planar import planar_geometry_or_none

    return planar_geometry_or_none(robot)


def uses_maneuver_kernel(robot: Robot, suite: ManeuverSuite, *, allocator: str = "ekf",
                         backend: str | None = None) -> bool:
    """Whether :func:`evaluate_batch` runs these manoeuvres as the one compiled kernel.

    True for the EKF on a planar arm under the radius rule with the numba backend: the kernel
    then runs the rows on threads. Otherwise the batch runs in a Python driver over the
    allocator's batch step, which the genetic tuner spreads over worker processes instead.

    Example
    -------
    >>> from overact_pin import Robot
    >>> suite = ManeuverSuite(n_directions=4)
    >>> uses_maneuver_kernel(Robot.planar_3r(), suite, backend="numpy")
    False
    """
    # decided from the rule's kind, without building it (its envelope estimate can take seconds)
    return _kernel_geometry(robot, allocator, suite.rule_for(robot),
                            resolve_backend(backend)) is not None


def resolve_allocator(
    robot: Robot, allocator_or_params: Allocator | AllocatorParams | str, ts: float
) -> Allocator:
    """Return an :class:`Allocator` from an instance, a registry name or a parameter dataclass.

    Kept for compatibility: the rules are those of
    :func:`overact_pin.allocators.resolve_allocator` (the one resolver of every simulation
    entry point), with the suite's ``ts``.

    Raises
    ------
    InvalidInput
        An allocator instance whose robot dimensions or ``ts`` differ from the suite's.
    UnknownName
        An unknown allocator name or parameter type.
    """
    return resolve(robot, allocator_or_params, ts=ts, name="allocator_or_params")


__all__ = ["Method", "evaluate_batch", "evaluate_open_loop", "resolve_allocator",
           "uses_maneuver_kernel"]
