"""Which robot to run on, as plain data (config files, the CLI, the pipeline).

A :class:`RobotSpec` names a built-in system (the paper's planar arm ``"planar_3r"``, the
four-CMG pyramid cluster ``"cmg_pyramid"``), a URDF file, or an example-robot-data robot, with
its end-effector frame, output and initial configuration, and builds the :class:`Robot`.

Example
-------
>>> from overact_pin.robot_spec import RobotSpec
>>> spec = RobotSpec()                      # the paper's planar arm
>>> spec.build().n
3
>>> RobotSpec(example_robot_data="panda", ee_frame="panda_hand_tcp").build().n
7
>>> cluster = RobotSpec(builtin="cmg_pyramid")
>>> cluster.build().m, cluster.is_cluster
(3, True)
"""

from __future__ import annotations

import dataclasses
import weakref
from collections.abc import Mapping
from typing import Any, cast

import numpy as np

from ._validation import FloatArray, as_vector
from .exceptions import ConfigError
from .robot import OutputSpec, Robot, shipped_urdf
from .robot.workspace import default_q0, workspace_radius

#: The paper's initial configuration (paper §3.1, spec §0): an equilateral triangle, y0 = (0, 0).
PAPER_Q0 = (5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3)

#: The built-in systems (``[robot] builtin``).
BUILTINS = ("planar_3r", "cmg_pyramid")

#: The cluster's start: every gimbal at 0, the zero-momentum configuration h(0) = 0 with
#: det AAᵀ = 1.19 h0⁶ (spec/cmg.md), where the spacecraft's slews start (issue 14).
CMG_Q0 = (0.0, 0.0, 0.0, 0.0)


@dataclasses.dataclass(frozen=True)
class RobotSpec:
    """A robot description: exactly one of built-in / ``urdf`` / ``example_robot_data``.

    Parameters
    ----------
    builtin
        When neither ``urdf`` nor ``example_robot_data`` is set: ``"planar_3r"`` (the paper's
        arm) or ``"cmg_pyramid"`` (:meth:`Robot.cmg_pyramid`, q = the 4 gimbal angles, y = the
        rotor momentum; ``reproduce`` then closes the loop on the spacecraft's slews, see
        :mod:`overact_pin.pipeline.cluster`). The cluster takes no ``ee_frame``, ``output``
        nor ``fixed_base``.
    urdf
        Path of a URDF file.
    example_robot_data
        A robot name of ``example-robot-data-loaders`` (e.g. ``"panda"``).
    ee_frame
        End-effector frame; ``None`` = the loader's default (the tip of the longest chain,
        :func:`~overact_pin.robot.chains.default_end_effector`).
    output
        ``"xy"``, ``"position"`` or a list of rows; default ``"xy"`` for the planar arm,
        ``"position"`` otherwise.
    q0
        Initial configuration [rad]; default the paper's q0 for the planar arm, δ = 0 for the
        cluster (:data:`CMG_Q0`), else a configuration chosen by :meth:`initial_configuration`.
    fixed_base
        Lock a floating root joint (so100, so101); a no-op, recorded in ``robot.chain``, on a
        fixed-base model.
    """

    builtin: str = "planar_3r"
    urdf: str | None = None
    example_robot_data: str | None = None
    ee_frame: str | None = None
    output: str | tuple[int, ...] | None = None
    q0: tuple[float, ...] | None = None
    fixed_base: bool = False

    def __post_init__(self) -> None:
        if self.urdf is not None and self.example_robot_data is not None:
            raise ConfigError("robot: give either 'urdf' or 'example_robot_data', not both",
                              key="robot")
        if self.fixed_base and not (self.urdf or self.example_robot_data):
            raise ConfigError("robot: 'fixed_base' applies to 'urdf' or 'example_robot_data' "
                              f"robots, not to the built-in {self.builtin!r}", key="fixed_base")
        if self.builtin not in BUILTINS and not (self.urdf or self.example_robot_data):
            raise ConfigError(f"robot: unknown built-in robot {self.builtin!r}; expected one "
                              f"of {', '.join(map(repr, BUILTINS))}", key="builtin",
                              value=self.builtin, valid=list(BUILTINS))
        if self.is_cluster:
            for key in ("ee_frame", "output"):
                if getattr(self, key) is not None:
                    raise ConfigError(f"robot: {key!r} does not apply to the built-in "
                                      "'cmg_pyramid' (its output is the rotor momentum)",
                                      key=key, value=getattr(self, key))
        if isinstance(self.output, list):
            object.__setattr__(self, "output", tuple(self.output))
        if self.q0 is not None:
            object.__setattr__(self, "q0", tuple(float(x) for x in self.q0))

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> RobotSpec:
        """Build from a config-file table, rejecting unknown keys."""
        valid = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(data) - set(valid))
        if unknown:
            raise ConfigError(f"robot: unknown key(s) {unknown}; valid keys: {', '.join(valid)}",
                              key=unknown[0], valid=valid)
        return cls(**dict(data))

    @classmethod
    def named(cls, name: str, *, fixed_base: bool = False) -> RobotSpec:
        """Describe the robot called ``name``: ``"planar_3r"`` or an example-robot-data name.

        Loaded with the defaults (end effector: the tip of the longest chain); ``fixed_base``
        locks a floating root. The name is checked when the robot is built.

        Example
        -------
        >>> RobotSpec.named("ur5").example_robot_data
        'ur5'
        """
        if name in BUILTINS:
            return cls(builtin=name, fixed_base=fixed_base)
        return cls(example_robot_data=name, fixed_base=fixed_base)

    @classmethod
    def from_cli(cls, urdf: str | None, example: str | None, *, ee_frame: str | None = None,
                 output: str | None = None) -> RobotSpec:
        """Build from command-line options (``--output 0,1`` gives rows)."""
        out: str | tuple[int, ...] | None = output
        if output and output not in ("xy", "position"):
            try:
                out = tuple(int(r) for r in output.split(","))
            except ValueError as e:
                raise ConfigError(f"--output {output!r}: expected 'xy', 'position' or rows like "
                                  "0,1", key="output", value=output) from e
        return cls(urdf=urdf, example_robot_data=example, ee_frame=ee_frame, output=out)

    @property
    def is_builtin(self) -> bool:
        """True for a built-in system (the planar arm or the CMG cluster)."""
        return self.urdf is None and self.example_robot_data is None

    @property
    def is_cluster(self) -> bool:
        """True for the built-in CMG pyramid cluster."""
        return self.is_builtin and self.builtin == "cmg_pyramid"

    @property
    def label(self) -> str:
        """Short name for reports."""
        return self.urdf or self.example_robot_data or self.builtin

    def build(self) -> Robot:
        """Construct the :class:`Robot`."""
        output = cast(OutputSpec, self.output or "position")
        if self.urdf is not None:
            return Robot.from_urdf(self.urdf, self.ee_frame, output=output,
                                   fixed_base=self.fixed_base)
        if self.example_robot_data is not None:
            return Robot.from_example_robot_data(self.example_robot_data, self.ee_frame,
                                                 output=output, fixed_base=self.fixed_base)
        if self.is_cluster:
            return Robot.cmg_pyramid()
        if self.output is None or self.output == "xy":
            return Robot.planar_3r()
        return Robot.from_urdf(shipped_urdf(self.builtin), "ee", output=output, name=self.builtin)

    def initial_configuration(self, robot: Robot) -> FloatArray:
        """Return the manoeuvres' start configuration (n,) [rad].

        ``q0`` if given, the paper's for the planar arm, δ = 0 for the cluster
        (:data:`CMG_Q0`), else a well-conditioned configuration (see
        :func:`~overact_pin.robot.workspace.default_q0`).
        """
        if self.q0 is not None:
            return as_vector(self.q0, "q0", robot.n)
        if self.is_cluster:
            return np.array(CMG_Q0)
        if self.is_builtin:
            return np.array(PAPER_Q0)
        return default_q0(robot)


#: robot -> its default start configuration (computed once per Robot object; a Robot is frozen)
_DEFAULT_Q0: weakref.WeakKeyDictionary[Robot, FloatArray] = weakref.WeakKeyDictionary()


def robot_default_q0(robot: Robot) -> FloatArray:
    """Return the robot's documented default start configuration (n,) [rad].

    The paper's q0 = (5π/6, 2π/3, 2π/3) (paper §3.1, spec §0) for a robot with n = 3 joints and
    m = 2 outputs (the planar arm); otherwise :func:`default_q0` with its defaults: a
    well-conditioned configuration within the joint limits, about half the reach from the base.
    Deterministic, computed once per robot object; a fresh array on every call. This is the
    q0 of :class:`~overact_pin.maneuvers.ManeuverSuite` when the suite gives none.

    Example
    -------
    >>> robot_default_q0(Robot.planar_3r()).round(4).tolist()
    [2.618, 2.0944, 2.0944]
    """
    q0 = _DEFAULT_Q0.get(robot)
    if q0 is None:
        q0 = (np.array(PAPER_Q0) if robot.n == len(PAPER_Q0) and robot.m == 2
              else default_q0(robot))
        _DEFAULT_Q0[robot] = q0
    return q0.copy()


__all__ = ["BUILTINS", "CMG_Q0", "PAPER_Q0", "RobotSpec", "default_q0", "robot_default_q0",
           "workspace_radius"]
