"""Start configurations and reach estimates of a robot (for the manoeuvre suite).

Example
-------
>>> from overact_pin.robot import Robot, workspace_radius
>>> round(workspace_radius(Robot.planar_3r()), 6)
1.2
"""

from __future__ import annotations

import numpy as np

from .._validation import FloatArray
from .model import Robot


def default_q0(robot: Robot, *, samples: int = 2000, rng: int = 0) -> FloatArray:
    """Choose a start configuration for a robot without a paper q0.

    Among ``samples`` configurations drawn uniformly within the joint limits (±π where
    unbounded), the one whose output is closest to half the reach from the base with the
    largest manipulability, so that the manoeuvres in every direction have room before
    saturation. Deterministic for ``rng``.
    """
    gen = np.random.default_rng(rng)
    lim = np.clip(robot.q_limits, -np.pi, np.pi)
    Q = gen.uniform(lim[:, 0], lim[:, 1], size=(samples, robot.n))
    Y, J, _ = robot.kinematics_batch(Q)
    dist = np.linalg.norm(Y - robot.base_output, axis=1) / robot.reach
    manip = np.sqrt(np.maximum(np.linalg.det(J @ np.swapaxes(J, 1, 2)), 0.0))
    score = manip / (manip.max() + 1e-300) - 4.0 * np.abs(dist - 0.5)
    return Q[int(np.argmax(score))]


def workspace_radius(robot: Robot, *, starts: int = 64, rng: int = 0) -> float:
    """Estimate the largest distance [m] the output can reach from :attr:`Robot.base_output`.

    :attr:`Robot.reach` sums the chain's link lengths: an upper bound that a chain with lateral
    offsets (the Panda's) never attains, so manoeuvres would never "saturate". This maximises
    ``|y(q) − y_base|`` over q (joint limits ignored, as the kinematic manoeuvres ignore them)
    by gradient ascent from ``starts`` random configurations, and returns the best value; for
    a planar chain of collinear links it equals the chain length. Deterministic for ``rng``.

    Example
    -------
    >>> from overact_pin.robot import Robot
    >>> round(workspace_radius(Robot.planar_3r()), 6)
    1.2
    """
    from scipy.optimize import minimize

    gen = np.random.default_rng(rng)
    base = robot.base_output
    Q = gen.uniform(-np.pi, np.pi, size=(starts, robot.n))
    Y, _ = robot.jacobian_batch(Q)
    order = np.argsort(-np.linalg.norm(Y - base, axis=1))[: max(4, starts // 8)]

    def cost(q: FloatArray) -> tuple[float, FloatArray]:
        y, J, _ = robot.kinematics(q)
        d = y - base
        return -float(d @ d), -2.0 * (J.T @ d)

    best = 0.0
    for q in Q[order]:
        res = minimize(cost, q, jac=True, method="L-BFGS-B")
        best = max(best, float(np.sqrt(-res.fun)))
    # a chain that can stretch collinear (the planar arm) reaches its length: return it exactly
    return robot.reach if best >= robot.reach * (1.0 - 1e-9) else best
