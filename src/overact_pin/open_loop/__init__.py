"""Open-loop manoeuvres of an allocator on the kinematic model, and the two tuning criteria.

Paper §3.1, spec §1 and §3: from the suite's q0 (``suite.initial_configuration(robot)``) the
allocator receives the constant command ``ẏ_d = V·d_i`` and the kinematic model
``q_{k+1} = q_k + Ts q̇_d`` is stepped until the manoeuvre ends. Per direction:

- **deviation** [deg]: at every step with ``|Δy_k| > 1e-9`` m up to the manoeuvre's end, the
  angle between ``Δy_k = y_{k+1} − y_k`` and ``d_i``; the manoeuvre's deviation is the largest
  of these (arccos of the smallest cosine, clipped to [−1, 1]); a manoeuvre that never moves
  has 0.
- **time to saturation** [s]: the sample time at which the manoeuvre saturated (resolution Ts);
  ``penalty_time`` if it did not.

When a manoeuvre ends, and whether that is a saturation, is the suite's saturation rule
(:mod:`.saturation`): on the planar arm the paper's ``|y_k − base_output| ≥
saturation_fraction × reach``; on any other robot the output reaching the (numerically
estimated) envelope along d, or a joint limit stopping it, saturate; a stall (the output not
following) ends it without saturating. :attr:`OpenLoopResult.end_reason` records why.

A manoeuvre also ends when it **fails**: the allocator returns a non-finite rate, or its
stability monitor (the EKF's covariance P, spec §2) reports a loss of positive definiteness
(condition number above :data:`P_COND_LIMIT`) or unbounded growth (:data:`P_GROWTH_LIMIT`).
The failing step is not applied; a failed manoeuvre keeps the deviation of the steps before,
gets the penalty time, and makes the result infeasible.

Two implementations compute the same numbers:

- ``method="batched"`` (default, :mod:`.batched`): every direction (and in
  :func:`evaluate_batch`, every individual of a genetic-algorithm generation: P·N rows)
  advances in lock-step as stacked numpy arrays; each row's numbers depend on that row only, so
  they do not change with the batch composition (tested bit for bit). With the numba backend
  the EKF on a planar arm runs the tuning's compiled manoeuvre kernel instead
  (:mod:`.compiled`), which steps as the compiled single filter.
- ``method="reference"`` (:mod:`.reference`): one simulation at a time with the single
  allocator and Pinocchio's :meth:`Robot.output`; slow, what the batched path is tested
  against.

Modules: :mod:`.evaluate` (the entry points), :mod:`.result` (the result types),
:mod:`.saturation` (the rule), :mod:`.monitor` (the stability monitor), :mod:`.runs` (the
per-row record), :mod:`.batched`, :mod:`.compiled` and :mod:`.reference` (the simulations).

Example
-------
>>> from overact_pin import Robot
>>> from overact_pin.maneuvers import ManeuverSuite
>>> from overact_pin.open_loop import evaluate_open_loop
>>> robot = Robot.planar_3r()
>>> res = evaluate_open_loop(robot, "ekf", ManeuverSuite(n_directions=4))
>>> res.deviation_deg.shape, bool(res.reached.all()), res.feasible
((4,), True, True)
"""

from __future__ import annotations

from .evaluate import Method, evaluate_batch, evaluate_open_loop, resolve_allocator
from .monitor import P_COND_LIMIT, P_GROWTH_LIMIT
from .result import BatchEvaluation, OpenLoopResult
from .runs import END_REASONS, MOTION_THRESHOLD, SATURATED
from .saturation import SaturationRule

__all__ = [
    "END_REASONS",
    "MOTION_THRESHOLD",
    "P_COND_LIMIT",
    "P_GROWTH_LIMIT",
    "SATURATED",
    "BatchEvaluation",
    "Method",
    "OpenLoopResult",
    "SaturationRule",
    "evaluate_batch",
    "evaluate_open_loop",
    "resolve_allocator",
]
