"""The saturation rule of the manoeuvre suite: when a manoeuvre along d has reached its end.

Issues 13 (item 5) and 17 (item 3): a manoeuvre ends when the output can no longer follow the
command ``ẏ_d = V d`` from ``y0 = y(q0)``; the deviation is measured up to that end. Two rules
(:meth:`~overact_pin.maneuvers.ManeuverSuite.rule_for` picks one per robot):

``"radius"``
    Spec §3, the paper's rule, for robots whose envelope is a ball about their base (the planar
    arm) or any robot given a ``reach``. The manoeuvre saturates at the first sample with
    ``|y_k − base_output| ≥ saturation_fraction × reach``. The kinematic model is the paper's
    ``q_{k+1} = q_k + Ts q̇`` without joint limits, and no stall test is made: the planar arm's
    numbers are those of spec §3, bit for bit (the compiled manoeuvre kernel implements the same
    rule).

``"envelope"``
    Every other robot. The envelope distance ``s_env(d)`` along each direction is estimated once
    (:func:`~overact_pin.robot.envelope_distances`: the largest s with ``y0 + s d`` reachable
    within the joint limits, multi-start SLSQP, a certified lower bound) and the joint
    positions are held within their position limits at every step (clamped, no rate limit, as
    the kinematic simulation's default). At sample k + 1, in this order:

    1. ``"joint_limit"``: the allocator commanded a joint past its position limit (holding it
       within the limit moved it by more than :data:`LIMIT_TOLERANCE`): saturated at ``t_k``,
       the step the limit cut is not part of the manoeuvre (its direction is the limit's, not
       the allocator's). An allocator that respects the limits (the QP) goes on along d;
    2. ``"envelope"``: the progress ``(y_{k+1} − y0)·d ≥ saturation_fraction × s_env(d)``:
       saturated at ``t_{k+1}`` (this step included); else ``"joint_limit"`` (at ``t_k``) if a
       joint sits at its limit and the output's progress along d over the step is below
       ``stall_fraction × V × Ts``;
    3. ``"stall"``: the progress has stayed below ``stall_fraction × V × Ts`` for
       ``stall_steps`` consecutive steps: the manoeuvre ends at the first sample of that
       stretch, *without* saturating (time to saturation = ``penalty_time``). The allocator could
       not follow; counting this as saturation would give a short time to saturation to an
       allocator that stops moving, and the genetic tuner would prefer it.

A manoeuvre that fails (non-finite rates, stability monitor) ends ``"failed"``; one that meets
none of these within ``t_max`` ends ``"t_max"`` (both with the penalty time).

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot
>>> from overact_pin.maneuvers import ManeuverSuite
>>> rule = SaturationRule.build(Robot.cmg_pyramid(), ManeuverSuite(), np.zeros(4),
...                             np.array([[0.0, 0.0, 1.0]]))
>>> rule.kind, round(float(rule.distance[0]), 5)      # 0.995 × 4 h0 sin β
('envelope', 3.24943)
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import numpy as np

from .._validation import FloatArray
from ..allocators.health import BoolArray
from ..maneuvers import ManeuverSuite
from ..robot import Robot, envelope_distances

#: A joint "was stopped by its limit" in a step when holding it within its position limits
#: moved it by more than this [rad or m] (an allocator that steps exactly onto a limit, such as
#: the QP, differs from it by round-off only).
LIMIT_TOLERANCE = 1e-9


def ray_sphere_distance(y0: FloatArray, directions: FloatArray, centre: FloatArray,
                        radius: float) -> FloatArray:
    """Distance (N,) from ``y0`` along each unit direction to the sphere ``|y − centre| = r``.

    The positive root of ``|y0 − centre + s d|² = r²`` (0 where ``y0`` is already outside).

    Example
    -------
    >>> import numpy as np
    >>> ray_sphere_distance(np.zeros(2), np.eye(2), np.zeros(2), 2.0).tolist()
    [2.0, 2.0]
    """
    rel = y0 - centre
    b = directions @ rel
    c = float(rel @ rel) - radius * radius
    return np.maximum(-b + np.sqrt(np.maximum(b * b - c, 0.0)), 0.0)


@dataclasses.dataclass(frozen=True)
class SaturationRule:
    """The end test of R manoeuvre rows from one ``y0`` (see the module docstring).

    Build it with :meth:`build`; :meth:`tiled` repeats its rows for a batch of settings.

    Attributes
    ----------
    kind
        ``"radius"`` or ``"envelope"``.
    base, radius
        The radius rule's sphere: centre (m,) and ``saturation_fraction × reach``.
    y0
        The output at q0 (m,).
    directions
        The rows' unit directions (R, m).
    distance
        Distance along each row's direction from ``y0`` at which the manoeuvre saturates (R,)
        [output units]: ``saturation_fraction × s_env(d)``, or the distance to the radius
        rule's sphere.
    q_limits
        Position limits (n, 2) the envelope rule holds the joints in.
    min_progress
        Progress per step along d [output units] below which the output "does not follow":
        ``stall_fraction × V × Ts``.
    stall_steps
        Consecutive slow steps of a stall.
    """

    kind: Literal["radius", "envelope"]
    base: FloatArray
    radius: float
    y0: FloatArray
    directions: FloatArray
    distance: FloatArray
    q_limits: FloatArray
    min_progress: float
    stall_steps: int

    @classmethod
    def build(cls, robot: Robot, suite: ManeuverSuite, q0: FloatArray,
              directions: FloatArray) -> SaturationRule:
        """Build the rule of ``suite`` on ``robot`` for manoeuvres from ``q0`` along ``directions``.

        The envelope distances are estimated here (once per robot, q0 and directions:
        :func:`~overact_pin.robot.envelope_distances` keeps them).
        """
        kind = suite.rule_for(robot)
        base = np.asarray(robot.base_output, dtype=np.float64)
        radius = suite.saturation_radius(robot)
        y0 = np.array(robot.output(q0), dtype=np.float64)
        dirs = np.asarray(directions, dtype=np.float64)
        if kind == "radius":
            distance = ray_sphere_distance(y0, dirs, base, radius)
        else:
            distance = suite.saturation_fraction * envelope_distances(robot, q0, dirs)
        return cls(kind=kind, base=base, radius=radius, y0=y0, directions=dirs,
                   distance=distance, q_limits=robot.q_limits,
                   min_progress=suite.stall_fraction * suite.speed * suite.ts,
                   stall_steps=suite.stall_steps)

    def tiled(self, repeats: int) -> SaturationRule:
        """Return the rule for ``repeats`` copies of the rows (row ``p·R + i`` is row ``i``)."""
        return dataclasses.replace(self, directions=np.tile(self.directions, (repeats, 1)),
                                   distance=np.tile(self.distance, repeats))

    @property
    def general(self) -> bool:
        """Whether joint limits, the joint-limit end and the stall end apply (envelope rule)."""
        return self.kind == "envelope"

    def saturated(self, Y: FloatArray, rows: np.ndarray) -> BoolArray:
        """Which of the outputs ``Y`` (r, m) of rows ``rows`` (r,) reached the saturation."""
        if self.kind == "radius":
            return np.linalg.norm(Y - self.base, axis=1) >= self.radius
        return np.einsum("ij,ij->i", Y - self.y0, self.directions[rows]) >= self.distance[rows]

    def within_limits(self, Q: FloatArray) -> tuple[FloatArray, BoolArray]:
        """Joint positions (r, n) held within the position limits, and which rows were cut.

        A row is cut when a joint moved by more than :data:`LIMIT_TOLERANCE`.
        """
        held = np.minimum(np.maximum(Q, self.q_limits[:, 0]), self.q_limits[:, 1])
        cut: BoolArray = np.asarray((np.abs(held - Q) > LIMIT_TOLERANCE).any(axis=1))
        return held, cut

    def at_limit(self, Q: FloatArray) -> BoolArray:
        """Which rows of ``Q`` (r, n) have a joint at one of its (finite) position limits."""
        return np.asarray(((Q <= self.q_limits[:, 0]) | (Q >= self.q_limits[:, 1])).any(axis=1))

    def stopped(self, cut: BoolArray, slow: BoolArray, Q: FloatArray) -> BoolArray:
        """Which rows a joint limit stopped: cut by a limit, or slow with a joint at its limit."""
        return cut | (slow & self.at_limit(Q))

    def slow(self, dY: FloatArray, rows: np.ndarray) -> BoolArray:
        """Which steps ``dY`` (r, m) of rows ``rows`` progress less than :attr:`min_progress`.

        A non-finite step counts as slow.
        """
        progress = np.einsum("ij,ij->i", dY, self.directions[rows])
        return ~(progress >= self.min_progress)


__all__ = ["LIMIT_TOLERANCE", "SaturationRule", "ray_sphere_distance"]
