"""``overact-pin info``: describe a robot (the built-in planar arm, a URDF, or an example robot)."""

from __future__ import annotations

import argparse

from ._robot import add_robot_options, robot_options, spec_from_options


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``info`` sub-command."""
    p = sub.add_parser("info", help="print a robot's summary (joints, reach, Jacobian at q0)",
                       description="Print a robot's summary.")
    add_robot_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the robot summary."""
    import numpy as np

    spec = spec_from_options(robot_options(args))
    robot = spec.build()
    print(robot.summary())
    q0 = spec.initial_configuration(robot)
    y, J, _ = robot.kinematics(q0)
    np.set_printoptions(precision=4, suppress=True)
    print(f"  q0 = {q0}")
    print(f"  y(q0) = {y} m")
    print(f"  det(J Jᵀ)(q0) = {np.linalg.det(J @ J.T):.6g}")
    return 0
