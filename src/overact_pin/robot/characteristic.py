"""Characteristic scales of a robot's output that make the EKF's defaults scale-free.

**κ (issue 13).** The paper's singularity-escape pseudo-measurement κ = (1 + g det(J Jᵀ))^(−e)
(eq 9, g = 1000, e = 5) was calibrated on its planar arm, where det(J Jᵀ) is in m⁴. On another
system det(J Jᵀ) has other units and another size (m⁶ for a 3-D position, (N·m·s)⁶ for a CMG
cluster's momentum), so the same g makes κ switch on far from any singularity. The allocator
therefore uses

    κ = (1 + g · det(J Jᵀ) / d_ref)^(−e),    d_ref = D(robot) / D(planar arm),

with D the **median of det(J Jᵀ) over 1024 configurations** drawn uniformly within the joint
limits (±π where unbounded; seed 0): the typical value of det(J Jᵀ) on the system, in its own
units. Dividing by the planar arm's D keeps the paper's calibration where it was made: on the
planar arm d_ref = 1 exactly (the same deterministic computation on both sides), so every
number of the paper's arm is unchanged, bit for bit; on any other system det(J Jᵀ) / d_ref is
det(J Jᵀ) relative to its typical value, times the planar arm's typical value, so g = 1000
means the same thing everywhere. The EKF receives the effective gain g / d_ref (its arithmetic
is unchanged).

**The covariances of the output (issue 17).** Two blocks of the EKF's covariances are in the
output's units squared: Q's v3 (the output increment Δy) and R's m1 (the residual of the
second-order model Δy − J Δq − …); the others are in radians (Δq [rad²], Δq∘Δq [rad⁴], the κ
pseudo-measurement [rad²]). Their ratio sets how much the filter damps the least-squares step:
near q0 the first step is a damped least squares with damping λ² ≈ (Q_v3 + R_m1) / Q_v1
[output² / rad²], a squared Jacobian gain. With the paper's absolute numbers (1e-6 m², 1e-8 m²
against 1e-4 rad²), λ ≈ 0.1 m/rad: 0.19 of the planar arm's typical gain (0.50 m/rad), but as
large as the smallest singular value of J on a 0.45 m arm (SO-100: 0.10 m/rad), whose first
step then leaves the commanded direction by 13°. The defaults of those two blocks are therefore
the paper's numbers times s_i² per output row, with s_i the **output's own scale** relative to
the system the numbers were calibrated on, computed from the same sample as d_ref
(:func:`output_scale`):

- rows in metres (a frame's position, the position rows of a pose): s = (D_L(robot)^(1/k) /
  D(planar arm)^(1/2))^(1/2), the geometric-mean Jacobian gain of those k rows over the planar
  arm's (a length ratio: 1 exactly on the planar arm; 0.1 on the planar arm with every link
  0.1 as long, on which the filter then behaves exactly as on the paper's arm at a tenth of
  the speed);
- rows of angular momentum (:class:`~overact_pin.outputs.WeightedFrameAxes`): the same ratio
  against the package's CMG pyramid (h0 = 1 N·m·s, β = 54.73°), the cluster whose runs use
  these numbers (``reproduce --robot cmg_pyramid``): 1 exactly on it, h0 on a cluster of
  rotor momentum h0. A metre and a N·m·s cannot be compared: a momentum is not scaled by the
  planar arm's length (that would make the pyramid's output covariances 4.1 times larger and
  its untuned EKF worse: measured with 4 times, 35 instead of 36 saturated directions of the
  default suite, largest deviation 85° instead of 58°);
- any other row (an orientation [rad], whose Jacobian rows are unit rotation axes whatever the
  robot's size, or an output object of unknown units): s = 1, the numbers in its own unit.

Example
-------
>>> from overact_pin.robot import Robot
>>> Robot.planar_3r().kappa_reference, Robot.planar_3r().output_scale
(1.0, (1.0, 1.0))
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any

import numpy as np

#: Number of configurations and seed of the characteristic value.
SAMPLES = 1024
SEED = 0


#: Kinds of output rows (:func:`row_kinds`).
LENGTH, MOMENTUM, OTHER = "length", "momentum", "other"


def typical_det(robot: Any, rows: Sequence[int] | None = None) -> float:
    """Median of det(J Jᵀ) over :data:`SAMPLES` configurations within the joint limits.

    ``rows``: the output rows whose Jacobian is used (default: all). Units: those of the
    output squared, to the power m (m⁴ for the planar arm).
    """
    lim = np.clip(robot.q_limits, -np.pi, np.pi)
    Q = np.random.default_rng(SEED).uniform(lim[:, 0], lim[:, 1], size=(SAMPLES, robot.n))
    _, J = robot.jacobian_batch(Q)
    if rows is not None and tuple(rows) != tuple(range(J.shape[1])):
        J = J[:, np.asarray(rows, dtype=np.intp)]
    return float(np.median(np.linalg.det(J @ np.swapaxes(J, 1, 2))))


@functools.lru_cache(maxsize=1)
def planar_typical_det() -> float:
    """:func:`typical_det` of the paper's planar arm [m⁴] (computed once per process)."""
    from .model import Robot

    return typical_det(Robot.planar_3r())


def kappa_reference(robot: Any) -> float:
    """Return d_ref = :func:`typical_det` (robot) / :func:`typical_det` (planar arm) (> 0).

    A robot whose typical det(J Jᵀ) is not positive (singular almost everywhere) gets 1.
    """
    d = typical_det(robot)
    return d / planar_typical_det() if d > 0.0 and np.isfinite(d) else 1.0


def row_kinds(robot: Any) -> tuple[str, ...]:
    """Return the unit kind of each output row (m,): "length", "momentum" or "other".

    A frame-position output (the robot's rows, or :class:`~overact_pin.outputs.FramePosition`)
    is in metres; a :class:`~overact_pin.outputs.FramePose` has 3 rows in metres then 3 in
    radians; a :class:`~overact_pin.outputs.WeightedFrameAxes` is an angular momentum; any
    other output object is :data:`OTHER`.
    """
    from ..outputs import FramePose, FramePosition, WeightedFrameAxes

    output = robot.output_object
    if output is None or isinstance(output, FramePosition):
        return (LENGTH,) * robot.m
    if isinstance(output, FramePose):
        return (LENGTH,) * 3 + (OTHER,) * 3
    if isinstance(output, WeightedFrameAxes):
        return (MOMENTUM,) * robot.m
    return (OTHER,) * robot.m


@functools.lru_cache(maxsize=1)
def _cmg_typical_gain2() -> float:
    """D^(1/3) of the package's CMG pyramid [(N·m·s)²]: the momentum reference."""
    from .model import Robot

    return float(typical_det(Robot.cmg_pyramid()) ** (1.0 / 3.0))


def _reference_gain2(kind: str) -> float:
    """Return the calibration system's squared typical gain D^(1/k) for rows of ``kind``."""
    if kind == LENGTH:
        return float(planar_typical_det() ** 0.5)
    return _cmg_typical_gain2()


def output_scale(robot: Any) -> tuple[float, ...]:
    """Return s (m,): each output row's own scale relative to its calibration system (> 0).

    Rows in metres: the geometric-mean Jacobian gain of the robot's length rows over the
    planar arm's; momentum rows: the same against the package's CMG pyramid; other rows: 1
    (see the module docstring). The EKF's default Q_v3 and R_m1 entries are the paper's
    numbers times s². A block whose typical det(J Jᵀ) is not positive (singular almost
    everywhere) gets 1.
    """
    kinds = row_kinds(robot)
    scale = [1.0] * len(kinds)
    for kind in (LENGTH, MOMENTUM):
        rows = [i for i, k in enumerate(kinds) if k == kind]
        if not rows:
            continue
        d = typical_det(robot, rows)
        if not (d > 0.0 and np.isfinite(d)):
            continue
        s = float(np.sqrt(d ** (1.0 / len(rows)) / _reference_gain2(kind)))
        for i in rows:
            scale[i] = s
    return tuple(scale)
