"""The reference path of the open-loop manoeuvres: one simulation at a time (for the tests).

The single :class:`~overact_pin.allocators.base.Allocator` and Pinocchio's
:meth:`Robot.output`, one manoeuvre after the other, with the same
:class:`~overact_pin.open_loop.saturation.SaturationRule` as the batched path: slow, written
for clarity, what :mod:`.batched` is tested against.

Example
-------
>>> from overact_pin import Robot, make_allocator
>>> from overact_pin.maneuvers import ManeuverSuite
>>> from overact_pin.open_loop.saturation import SaturationRule
>>> robot, suite = Robot.planar_3r(), ManeuverSuite(n_directions=2)
>>> q0, dirs = suite.initial_configuration(robot), suite.directions(2)
>>> rule = SaturationRule.build(robot, suite, q0, dirs)
>>> runs = simulate_reference(robot, make_allocator("pinv", robot), q0, dirs, suite, rule)
>>> runs.end_reason.tolist()
['envelope', 'envelope']
"""

from __future__ import annotations

import numpy as np

from .._validation import FloatArray
from ..allocators.base import Allocator
from ..exceptions import SolverError
from ..maneuvers import ManeuverSuite
from ..robot import Robot
from .monitor import covariance_scale, verdict
from .runs import MOTION_THRESHOLD, Runs
from .saturation import SaturationRule


def simulate_reference(
    robot: Robot,
    alloc: Allocator,
    q0: FloatArray,
    directions: FloatArray,
    suite: ManeuverSuite,
    rule: SaturationRule,
) -> Runs:
    """One manoeuvre at a time with the single allocator and Pinocchio (the test reference)."""
    R, n, m = len(directions), robot.n, robot.m
    K, ts = suite.n_steps_max, suite.ts
    out = Runs.empty(R, suite, n, m, record=True)
    have_monitor = False
    scale = covariance_scale([alloc.params])
    for i, d in enumerate(directions):
        row = np.array([i])
        alloc.reset(q0)
        q = q0.copy()
        y = robot.output(q).copy()
        out.q[i, 0], out.y[i, 0] = q, y
        if rule.saturated(y[None, :], row)[0]:
            out.reached[i], out.time[i], out.end_reason[i] = True, 0.0, "envelope"
            continue
        cmd = suite.speed * d
        min_cos, p_lo, p_hi = 1.0, np.inf, -np.inf
        slow_run, cos_at_slow = 0, 1.0
        for k in range(K):
            try:
                with np.errstate(all="ignore"):
                    qn = q + ts * alloc.step(q, cmd)
            except SolverError:  # the single filter raises where the batch returns NaN
                qn = np.full(n, np.nan)
            health = alloc.health()
            mon_ok = verdict(health, scale)
            lo, hi = health.p_eig_min, health.p_eig_max
            if lo is not None and hi is not None:
                have_monitor = True
                p_lo, p_hi = np.fmin(p_lo, float(lo[0])), np.fmax(p_hi, float(hi[0]))
            finite = bool(np.all(np.isfinite(qn)))
            if not finite or (mon_ok is not None and not bool(mon_ok[0])):
                out.finite[i] = finite
                out.stable[i] = mon_ok is None or bool(mon_ok[0])
                out.end_reason[i] = "failed"
                break
            cut = np.zeros(1, dtype=bool)
            if rule.general:
                held, cut = rule.within_limits(qn[None, :])
                qn = held[0]
            yn = robot.output(qn).copy()
            dy = yn - y
            saturated = bool(rule.saturated(yn[None, :], row)[0])
            slow = rule.general and not saturated and bool(rule.slow(dy[None, :], row)[0])
            if rule.general and rule.stopped(
                    cut, np.array([slow]), qn[None, :])[0]:  # a joint limit stopped the output
                out.reached[i], out.time[i], out.end_reason[i] = True, k * ts, "joint_limit"
                break
            if slow:
                if slow_run == 0:
                    cos_at_slow = min_cos
                slow_run += 1
            else:
                slow_run = 0
            norm = float(np.sqrt(dy @ dy))
            if norm > MOTION_THRESHOLD:
                min_cos = min(min_cos, float(dy @ d) / norm)
            out.n_steps[i] = k + 1
            out.q[i, k + 1], out.y[i, k + 1] = qn, yn
            q, y = qn, yn
            if saturated:
                out.reached[i], out.time[i], out.end_reason[i] = True, (k + 1) * ts, "envelope"
                break
            if slow_run >= rule.stall_steps:
                first = k + 1 - rule.stall_steps
                out.end_reason[i], out.n_steps[i], min_cos = "stall", first, cos_at_slow
                out.q[i, first + 1:], out.y[i, first + 1:] = np.nan, np.nan
                break
        out.deviation_deg[i] = np.degrees(np.arccos(np.clip(min_cos, -1.0, 1.0)))
        out.p_eig_min[i], out.p_eig_max[i] = p_lo, p_hi
    if not have_monitor:
        out.p_eig_min[:] = np.nan
        out.p_eig_max[:] = np.nan
    return out


__all__ = ["simulate_reference"]
