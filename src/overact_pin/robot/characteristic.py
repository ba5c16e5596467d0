"""The characteristic value d_ref of det(J Jᵀ) that makes the EKF's κ term scale-free.

The paper's singularity-escape pseudo-measurement κ = (1 + g det(J Jᵀ))^(−e) (eq 9, g = 1000,
e = 5) was calibrated on its planar arm, where det(J Jᵀ) is in m⁴. On another system det(J Jᵀ)
has other units and another size (m⁶ for a 3-D position, (N·m·s)⁶ for a CMG cluster's momentum),
so the same g makes κ switch on far from any singularity. The allocator therefore uses

    κ = (1 + g · det(J Jᵀ) / d_ref)^(−e),    d_ref = D(robot) / D(planar arm),

with D the **median of det(J Jᵀ) over 1024 configurations** drawn uniformly within the joint
limits (±π where unbounded; seed 0): the typical value of det(J Jᵀ) on the system, in its own
units. Dividing by the planar arm's D keeps the paper's calibration where it was made: on the
planar arm d_ref = 1 exactly (the same deterministic computation on both sides), so every
number of the paper's arm is unchanged, bit for bit; on any other system det(J Jᵀ) / d_ref is
det(J Jᵀ) relative to its typical value, times the planar arm's typical value, so g = 1000
means the same thing everywhere. The EKF receives the effective gain g / d_ref (its arithmetic
is unchanged).

Example
-------
>>> from overact_pin.robot import Robot
>>> Robot.planar_3r().kappa_reference
1.0
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

#: Number of configurations and seed of the characteristic value.
SAMPLES = 1024
SEED = 0


def typical_det(robot: Any) -> float:
    """Median of det(J Jᵀ) over :data:`SAMPLES` configurations within the joint limits.

    Units: those of the output squared, to the power m (m⁴ for the planar arm).
    """
    lim = np.clip(robot.q_limits, -np.pi, np.pi)
    Q = np.random.default_rng(SEED).uniform(lim[:, 0], lim[:, 1], size=(SAMPLES, robot.n))
    _, J = robot.jacobian_batch(Q)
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
