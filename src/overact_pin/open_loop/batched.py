"""The batched path of the open-loop manoeuvres: every row in lock-step (the hot loop).

Every direction (and in :func:`~overact_pin.open_loop.evaluate_batch`, every individual of a
genetic-algorithm generation: P·N rows) advances as stacked numpy arrays through
:meth:`Robot.kinematics_batch` (compiled for a numba batch, :func:`batch_kinematics`) and a
:class:`~overact_pin.allocators.base.BatchAllocator`; finished rows are dropped with ``keep``. A
row's numbers depend on that row only, so they do not change with the batch composition. The
end of each row is the :class:`~overact_pin.open_loop.saturation.SaturationRule`'s.

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot, make_allocator
>>> from overact_pin.maneuvers import ManeuverSuite
>>> from overact_pin.open_loop.saturation import SaturationRule
>>> robot, suite = Robot.planar_3r(), ManeuverSuite(n_directions=2)
>>> q0, dirs = suite.initial_configuration(robot), suite.directions(2)
>>> rule = SaturationRule.build(robot, suite, q0, dirs)
>>> batch = make_allocator("pinv", robot).batched(2)
>>> simulate_batch(robot, batch, q0, dirs, suite, rule, record=False).end_reason.tolist()
['envelope', 'envelope']
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .._validation import FloatArray
from ..allocators.base import BatchAllocator
from ..maneuvers import ManeuverSuite
from ..robot import Robot
from .monitor import P_COND_LIMIT, P_GROWTH_LIMIT, covariance_scale, verdict
from .runs import MOTION_THRESHOLD, Runs
from .saturation import SaturationRule

_Kinematics = Callable[[FloatArray], tuple[FloatArray, FloatArray, FloatArray]]


def batch_kinematics(robot: Robot, batch: BatchAllocator) -> _Kinematics:
    """Return the ``Q ↦ (Y, J, H)`` of :func:`simulate_batch` (compiled for a numba batch).

    For an allocator batch of the numba backend and a robot whose batched kinematics is the
    serial-chain pass (every robot but a general output's, e.g. the CMG cluster's momentum),
    :func:`overact_pin.kernels.chain.chain_kinematics` (the same arithmetic compiled, equal to
    :meth:`Robot.kinematics_batch` to an ulp of ``tan``); otherwise
    :meth:`Robot.kinematics_batch`. The kernel module (and numba) is imported only here.
    """
    plan = robot._batch_plan
    if batch.backend != "numba" or plan is None:
        return robot.kinematics_batch
    from ..kernels.chain import chain_kinematics

    rows = robot.rows

    def kinematics(Q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        return chain_kinematics(plan, rows, Q)

    return kinematics


def simulate_batch(
    robot: Robot,
    batch: BatchAllocator,
    q0: FloatArray,
    directions: FloatArray,
    suite: ManeuverSuite,
    rule: SaturationRule,
    *,
    record: bool,
) -> Runs:
    """Lock-step simulation of ``len(directions)`` manoeuvres from ``q0`` (the hot loop).

    ``rule`` has one row per direction. Without ``record`` only the monitor's verdict is
    needed: the batch's :meth:`~overact_pin.allocators.base.BatchAllocator.health` is asked with
    the bound, so a batch that can certify rows (the EKF) computes eigenvalues of P only for the
    others (same verdict), and ``p_eig_min``/``p_eig_max`` stay NaN.
    """
    R, n, m = len(directions), robot.n, robot.m
    K, ts = suite.n_steps_max, suite.ts
    general = rule.general
    out = Runs.empty(R, suite, n, m, record)
    cmd_all = suite.speed * directions  # (R, m) [m/s]
    Q = np.repeat(q0[None, :], R, axis=0)
    batch.reset(Q)
    scale = covariance_scale(batch.params)
    kinematics = batch_kinematics(robot, batch)
    kin = kinematics(Q)
    Y = kin[0]
    if record:
        out.q[:, 0] = Q
        out.y[:, 0] = Y
    min_cos = np.ones(R)
    p_lo = np.full(R, np.inf)
    p_hi = np.full(R, -np.inf)
    # envelope rule: length of the current slow stretch, and min_cos / step at its start
    slow_run = np.zeros(R, dtype=np.int64)
    cos_at_slow = np.ones(R)
    have_monitor = False
    idx = np.arange(R)
    dirs, cmd = directions, cmd_all
    # already saturated at t = 0
    sat0 = rule.saturated(Y, idx)
    if sat0.any():
        out.reached[sat0], out.time[sat0] = True, 0.0
        out.end_reason[sat0] = "envelope"
        keep = ~sat0
        batch.keep(keep)
        idx, Q, Y, dirs, cmd = idx[keep], Q[keep], Y[keep], dirs[keep], cmd[keep]
        scale = scale[keep]
        kin = (kin[0][keep], kin[1][keep], kin[2][keep])
    for k in range(K):
        if idx.size == 0:
            break
        with np.errstate(all="ignore"):
            Qn = Q + ts * batch.step(Q, cmd, kin)
        health = (batch.health() if record
                  else batch.health(bound=P_GROWTH_LIMIT * scale, cond_limit=P_COND_LIMIT))
        mon_ok = verdict(health, scale)
        lo, hi = health.p_eig_min, health.p_eig_max
        if health.certified is not None:  # screened: eigenvalues not recorded
            lo = hi = None
        if lo is not None and hi is not None:
            have_monitor = True
            p_lo[idx] = np.fmin(p_lo[idx], lo)
            p_hi[idx] = np.fmax(p_hi[idx], hi)
        finite = np.isfinite(Qn).all(axis=1)
        ok = finite if mon_ok is None else finite & mon_ok
        if not ok.all():
            out.finite[idx[~finite]] = False
            if mon_ok is not None:
                out.stable[idx[~mon_ok]] = False
            out.end_reason[idx[~ok]] = "failed"
            batch.keep(ok)
            idx, Q, Qn, Y, dirs, cmd = idx[ok], Q[ok], Qn[ok], Y[ok], dirs[ok], cmd[ok]
            scale = scale[ok]
            if idx.size == 0:
                break
        if general:
            Qn, cut = rule.within_limits(Qn)
        kin = kinematics(Qn)
        Yn = kin[0]
        dY = Yn - Y
        sat = rule.saturated(Yn, idx)
        if general:
            slow = rule.slow(dY, idx) & ~sat
            stopped = rule.stopped(cut, slow, Qn)  # a joint limit stopped the output
            sat &= ~stopped  # a step the limit cut is not part of the manoeuvre
            slow &= ~stopped
            start = slow & (slow_run[idx] == 0)
            cos_at_slow[idx[start]] = min_cos[idx[start]]
            slow_run[idx] = np.where(slow, slow_run[idx] + 1, 0)
            stall = slow_run[idx] >= rule.stall_steps
            moved = ~stopped
        norm = np.sqrt(np.einsum("ij,ij->i", dY, dY))
        moving = norm > MOTION_THRESHOLD
        if general:
            moving &= moved
        if moving.any():
            cos = np.einsum("ij,ij->i", dY[moving], dirs[moving]) / norm[moving]
            rows = idx[moving]
            min_cos[rows] = np.minimum(min_cos[rows], cos)
        out.n_steps[idx] = k + 1
        if record:
            out.q[idx, k + 1] = Qn
            out.y[idx, k + 1] = Yn
        Q, Y = Qn, Yn
        if general:
            end = sat | stopped | stall
            if stopped.any():
                rows = idx[stopped]
                out.reached[rows], out.time[rows] = True, k * ts
                out.end_reason[rows], out.n_steps[rows] = "joint_limit", k
                if record:
                    out.q[rows, k + 1] = np.nan
                    out.y[rows, k + 1] = np.nan
            if stall.any():
                rows = idx[stall]
                first = k + 1 - rule.stall_steps  # the sample the slow stretch started from
                out.end_reason[rows], out.n_steps[rows] = "stall", first
                min_cos[rows] = cos_at_slow[rows]
                if record:
                    out.q[rows, first + 1:] = np.nan
                    out.y[rows, first + 1:] = np.nan
        else:
            end = sat
        if sat.any():
            out.reached[idx[sat]] = True
            out.time[idx[sat]] = (k + 1) * ts
            out.end_reason[idx[sat]] = "envelope"
        if end.any():
            keep = ~end
            batch.keep(keep)
            idx, Q, Y, dirs, cmd = idx[keep], Q[keep], Y[keep], dirs[keep], cmd[keep]
            scale = scale[keep]
            kin = (kin[0][keep], kin[1][keep], kin[2][keep])
    out.deviation_deg = np.degrees(np.arccos(np.clip(min_cos, -1.0, 1.0)))
    if have_monitor:  # rows that never stepped (saturated at t = 0) have no record: NaN
        out.p_eig_min = np.where(np.isinf(p_lo), np.nan, p_lo)
        out.p_eig_max = np.where(np.isinf(p_hi), np.nan, p_hi)
    return out


__all__ = ["batch_kinematics", "simulate_batch"]
