"""The manoeuvre suite of the allocator tuning: step commands from q0 towards the saturation.

Paper §3.1 and spec §3: from the initial configuration ``q0`` the output is commanded a
constant rate ``ẏ_d = V·d_i`` along N unit directions ``d_i`` and the kinematic model
``q_{k+1} = q_k + Ts q̇_d`` is run until the manoeuvre saturates or until ``t_max``.

When a manoeuvre saturates is the suite's *saturation rule*
(:mod:`overact_pin.open_loop.saturation` implements it, :meth:`ManeuverSuite.rule_for` picks
it for a robot):

- ``"radius"`` (spec §3, the paper's): ``|y − robot.base_output| ≥ saturation_fraction ×
  reach``, on the paper's kinematic model (no joint limit, no stall test). The rule of a robot
  whose envelope is a ball about its base (:func:`~overact_pin.robot.envelope_is_ball`: the
  planar arm), and of any robot when the suite is given a ``reach``;
- ``"envelope"`` (every other robot): the manoeuvre along d saturates when the progress
  ``(y − y0)·d`` reaches ``saturation_fraction ×`` the envelope distance along d
  (:func:`~overact_pin.robot.envelope_distances`, estimated numerically), or when a joint at
  its position limit stops the output along d (``"joint_limit"``); it ends without saturating
  when the output's speed along d stays below ``stall_fraction × V`` for ``stall_time``
  (``"stall"``: the allocator cannot follow).

Directions: in the plane (m = 2) ``θ_i = 2πi/N``, ``d_i = (cos θ_i, sin θ_i)``; in space
(m = 3) a deterministic Fibonacci sphere; on a line (m = 1) alternately +1 and −1.

Example
-------
>>> from overact_pin import Robot
>>> from overact_pin.maneuvers import ManeuverSuite
>>> suite = ManeuverSuite(n_directions=4)
>>> suite.directions(2).round(12).tolist()
[[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [-0.0, -1.0]]
>>> suite.n_steps_max, suite.saturation_radius(Robot.planar_3r())
(500, 1.194)
>>> suite.rule_for(Robot.planar_3r()), suite.rule_for(Robot.cmg_pyramid())
('radius', 'envelope')
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from ._validation import FloatArray, as_array, positive, positive_int
from .directions import unit_directions
from .exceptions import InvalidInput
from .robot import Robot, envelope_is_ball
from .robot_spec import PAPER_Q0, robot_default_q0, workspace_radius

#: The saturation rules of :class:`ManeuverSuite` (``"auto"`` picks one per robot).
SATURATION_RULES = ("auto", "radius", "envelope")

SaturationRuleName = Literal["auto", "radius", "envelope"]


def sample_directions(m: int, n_directions: int) -> FloatArray:
    """Deterministic unit directions ``(N, m)`` of the output space (spec §3).

    Parameters
    ----------
    m
        Output dimension: 1 (alternately +1, −1), 2 (``θ_i = 2πi/N``), 3 (Fibonacci sphere:
        ``z_i = 1 − (2i + 1)/N``, azimuth ``i × golden angle``) or more (e.g. a 6-D pose):
        :func:`overact_pin.directions.unit_directions`, which this delegates to (the same
        numbers, bit for bit, for m ≤ 3).
    n_directions
        Number of directions N ≥ 1.

    Returns
    -------
    numpy.ndarray
        ``(N, m)`` unit vectors.

    Example
    -------
    >>> d = sample_directions(3, 50)
    >>> d.shape, bool(np.allclose(np.linalg.norm(d, axis=1), 1.0))
    ((50, 3), True)
    """
    return unit_directions(m, n_directions)


@dataclasses.dataclass(frozen=True)
class ManeuverSuite:
    """The open-loop manoeuvres of the allocator tuning (paper §3.1, spec §3).

    Parameters
    ----------
    q0
        Initial configuration (n,) [rad]; ``None`` (the default) = the robot's own default,
        :func:`~overact_pin.robot_spec.robot_default_q0`: the paper's (5π/6, 2π/3, 2π/3) on the
        planar arm, a well-conditioned configuration within the joint limits on any other
        robot. So one suite runs on every robot; :meth:`initial_configuration` resolves it.
    n_directions
        Number of commanded directions N (spec §3: default 36).
    speed
        Commanded output speed V = Δy/Ts [m/s] (spec §3: default 1 m/s).
    ts
        Sampling period of the allocator and of the kinematic model [s] (paper §3.1: 0.01 s).
    saturation_fraction
        A manoeuvre saturates at this fraction of the distance to the envelope (spec §3:
        0.995): ``|y − base_output| ≥ saturation_fraction × reach`` under the ``"radius"``
        rule, ``(y − y0)·d ≥ saturation_fraction × envelope distance`` under ``"envelope"``.
    t_max
        Longest manoeuvre [s] (spec §3: 5 s).
    penalty_time
        Time to saturation [s] given to a manoeuvre that never saturates (stuck at a
        singularity, or failed) (spec §3: 10 s); must be ≥ ``t_max``.
    reach
        Distance [m] from the base to the workspace boundary; ``None`` = the robot's reachable
        radius (:func:`~overact_pin.robot_spec.workspace_radius`: the chain's total length, as
        spec §3 says, when the chain can stretch straight; less for a chain with lateral
        offsets such as the Panda's, whose manoeuvres would otherwise never saturate).

    Example
    -------
    >>> ManeuverSuite(n_directions=8, t_max=2.0).n_steps_max
    200
    """

    q0: tuple[float, ...] | None = None  # paper §3.1 via the robot's default (planar: PAPER_Q0)
    n_directions: int = 36  # spec §3 [resolved]: N is not given by the paper
    speed: float = 1.0  # spec §3: V = 1 m/s
    ts: float = 0.01  # paper §3.1: Ts = 0.01 s
    saturation_fraction: float = 0.995  # spec §3
    t_max: float = 5.0  # spec §3
    penalty_time: float = 10.0  # spec §3
    reach: float | None = None  # spec §3: None = the robot's total chain length
    # the general saturation (issues 13 item 5, 17 item 3); "auto" keeps spec §3 on the planar arm
    saturation_rule: SaturationRuleName = "auto"
    stall_fraction: float = 0.1  # a tenth of the command: "not following" (issue 13 item 5)
    stall_time: float = 1.5  # > the SR-dither's 1.04 s escape from a CMG internal singularity

    def __post_init__(self) -> None:
        if self.q0 is not None:
            q0 = as_array(self.q0, "q0", (None,))
            if q0.size == 0:
                raise InvalidInput("q0 is empty, expected one angle per joint", name="q0",
                                   value=q0)
            object.__setattr__(self, "q0", tuple(float(x) for x in q0))
        object.__setattr__(self, "n_directions", positive_int(self.n_directions, "n_directions"))
        object.__setattr__(self, "speed", positive(self.speed, "speed"))
        object.__setattr__(self, "ts", positive(self.ts, "ts"))
        frac = positive(self.saturation_fraction, "saturation_fraction")
        if frac > 1.0:
            raise InvalidInput(
                f"saturation_fraction = {frac!r}, expected a value in (0, 1]",
                name="saturation_fraction", value=frac,
            )
        object.__setattr__(self, "saturation_fraction", frac)
        t_max = positive(self.t_max, "t_max")
        if t_max < self.ts:
            raise InvalidInput(f"t_max = {t_max!r} s is shorter than one sample ts = {self.ts} s",
                               name="t_max", value=t_max)
        object.__setattr__(self, "t_max", t_max)
        pen = positive(self.penalty_time, "penalty_time")
        if pen < t_max:
            raise InvalidInput(
                f"penalty_time = {pen!r} s, expected >= t_max = {t_max} s (a manoeuvre that never "
                "saturates must not score better than one that does)",
                name="penalty_time", value=pen,
            )
        object.__setattr__(self, "penalty_time", pen)
        if self.reach is not None:
            object.__setattr__(self, "reach", positive(self.reach, "reach"))
        if self.saturation_rule not in SATURATION_RULES:
            raise InvalidInput(
                f"saturation_rule = {self.saturation_rule!r}, expected one of "
                + ", ".join(repr(r) for r in SATURATION_RULES),
                name="saturation_rule", value=self.saturation_rule,
            )
        if self.saturation_rule == "envelope" and self.reach is not None:
            raise InvalidInput(
                f"reach = {self.reach!r} is the radius rule's sphere, but saturation_rule = "
                "'envelope' estimates the envelope: give one or the other",
                name="reach", value=self.reach,
            )
        stall = positive(self.stall_fraction, "stall_fraction")
        if stall >= 1.0:
            raise InvalidInput(f"stall_fraction = {stall!r}, expected a value in (0, 1)",
                               name="stall_fraction", value=stall)
        object.__setattr__(self, "stall_fraction", stall)
        object.__setattr__(self, "stall_time", positive(self.stall_time, "stall_time"))

    # ------------------------------------------------------------------ constructors
    @classmethod
    def for_robot(cls, robot: Robot, q0: ArrayLike | None = None, **kwargs: Any) -> ManeuverSuite:
        """Build a suite for ``robot`` whose ``q0`` is explicit (given, or the robot's default).

        ``ManeuverSuite(**kwargs)`` runs on ``robot`` as well (its ``q0 = None`` is resolved on
        every run); this variant records the resolved q0 in the suite, so that its
        :meth:`to_dict` (settings hashes, saved results) names the start configuration. The
        default is :func:`~overact_pin.robot_spec.robot_default_q0`.

        Parameters
        ----------
        robot
            The robot the suite is run on.
        q0
            Initial configuration (n,) [rad]; checked against ``robot.n``.
        **kwargs
            The other fields of :class:`ManeuverSuite`.

        Example
        -------
        >>> from overact_pin import Robot
        >>> ManeuverSuite.for_robot(Robot.planar_3r()).q0 == tuple(PAPER_Q0)
        True
        """
        if q0 is None:
            q0 = robot_default_q0(robot)
        suite = cls(q0=tuple(np.asarray(q0, dtype=np.float64).reshape(-1).tolist()), **kwargs)
        suite.check_robot(robot)
        return suite

    # ------------------------------------------------------------------ derived values
    @property
    def n_steps_max(self) -> int:
        """Number of samples K of the longest manoeuvre: ``t_max / ts`` rounded up."""
        return max(1, int(math.ceil(self.t_max / self.ts - 1e-9)))

    @property
    def stall_steps(self) -> int:
        """Samples of a stall: ``stall_time / ts`` rounded up."""
        return max(1, int(math.ceil(self.stall_time / self.ts - 1e-9)))

    def rule_for(self, robot: Robot) -> Literal["radius", "envelope"]:
        """Return the saturation rule this suite applies on ``robot`` (``saturation_rule``).

        Example
        -------
        >>> from overact_pin import Robot
        >>> ManeuverSuite(reach=1.0).rule_for(Robot.cmg_pyramid())
        'radius'
        """
        if self.saturation_rule == "radius":
            return "radius"
        if self.saturation_rule == "envelope":
            return "envelope"
        return "radius" if self.reach is not None or envelope_is_ball(robot) else "envelope"

    def directions(self, m: int) -> FloatArray:
        """Return the commanded unit directions (N, m) for an output of dimension ``m``."""
        return sample_directions(m, self.n_directions)

    def initial_configuration(self, robot: Robot) -> FloatArray:
        """Return the start configuration (n,) [rad] of the manoeuvres on ``robot``.

        The suite's ``q0`` when it has one (checked against ``robot.n``), else the robot's
        default :func:`~overact_pin.robot_spec.robot_default_q0`. A fresh array.

        Raises
        ------
        InvalidInput
            ``q0`` does not have one entry per joint of the robot.

        Example
        -------
        >>> from overact_pin import Robot
        >>> ManeuverSuite().initial_configuration(Robot.planar_3r()).round(4).tolist()
        [2.618, 2.0944, 2.0944]
        """
        if self.q0 is None:
            return robot_default_q0(robot)
        if len(self.q0) != robot.n:
            raise InvalidInput(
                f"suite q0 has {len(self.q0)} entries, robot {robot.name!r} has n = {robot.n} "
                "joints: give q0 of that length, or q0=None for the robot's default",
                name="q0", value=self.q0,
            )
        return np.asarray(self.q0, dtype=np.float64)

    def check_robot(self, robot: Robot) -> FloatArray:
        """Check the suite fits ``robot``; return its start configuration (n,) [rad].

        The same as :meth:`initial_configuration` (kept for the simulations that call it).
        """
        return self.initial_configuration(robot)

    def saturation_radius(self, robot: Robot) -> float:
        """Saturation distance [m] from ``robot.base_output``: fraction × reach (radius rule).

        The sphere of the ``"radius"`` rule (:meth:`rule_for`); under the ``"envelope"`` rule
        it is only a scale (plots).

        With ``reach=None`` the reach is :func:`~overact_pin.robot_spec.workspace_radius`: the
        chain length for a chain that can stretch straight (the planar arm: 1.2 m), the largest
        reachable distance otherwise (the Panda: 0.947 m against a 1.09 m chain length, which no
        manoeuvre would ever reach).
        """
        reach = workspace_radius(robot) if self.reach is None else self.reach
        return float(self.saturation_fraction * reach)

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form for JSON and settings hashes.

        The fields of the general saturation (``saturation_rule``, ``stall_fraction``,
        ``stall_time``) appear only where they differ from their defaults: the planar arm's
        numbers did not change with them, so neither do the hashes of its saved settings.
        """
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        for f in dataclasses.fields(self):
            if f.name in _GENERAL_SATURATION_FIELDS and out[f.name] == f.default:
                del out[f.name]
        return out


_GENERAL_SATURATION_FIELDS = ("saturation_rule", "stall_fraction", "stall_time")

__all__ = ["PAPER_Q0", "SATURATION_RULES", "ManeuverSuite", "sample_directions"]
