"""Robot options shared by the sub-commands, and finding the robot a saved run was made on."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

RobotOptions = tuple[str | None, str | None, str | None, str | None]


def add_robot_options(parser: argparse.ArgumentParser, title: str | None = None) -> None:
    """Add ``--urdf``, ``--example-robot``, ``--ee-frame``, ``--output`` (in a group)."""
    g = parser.add_argument_group(title or "robot (default: the built-in planar arm)")
    g.add_argument("--urdf", help="URDF file")
    g.add_argument("--example-robot", help="example-robot-data name, e.g. panda")
    g.add_argument("--ee-frame", help="end-effector frame (default: the tip of the longest chain)")
    g.add_argument("--output", default=None, help="'xy', 'position' or rows like 0,1")


def robot_options(args: argparse.Namespace) -> RobotOptions:
    """Return the robot options of ``args``: ``(urdf, example_robot, ee_frame, output)``."""
    return (args.urdf, args.example_robot, args.ee_frame, args.output)


def spec_from_options(options: RobotOptions) -> Any:
    """Return the :class:`~overact_pin.robot_spec.RobotSpec` of :func:`robot_options`."""
    from ..robot_spec import RobotSpec

    urdf, example, ee_frame, output = options
    return RobotSpec.from_cli(urdf, example, ee_frame=ee_frame, output=output)


def run_robot(folder: Path, saved: str | None, *, options: RobotOptions, what: str) -> Any:
    """Build the robot a saved result was computed on, checked against its recorded name.

    From the command-line ``options`` if any is given, else the ``[robot]`` table of the
    folder's ``tuning.toml`` (``tune`` and ``reproduce`` write it), else the built-in planar
    arm. ``saved`` is the robot name the result records (``None``: unknown); ``what`` names
    the result in messages.

    Raises
    ------
    InvalidInput
        The robot cannot be found, or is not the one the result was computed on.
    """
    from ..exceptions import InvalidInput
    from ..pipeline.schema import load_tuning_config
    from ..robot_spec import RobotSpec

    if any(o is not None for o in options):
        spec, origin = spec_from_options(options), "the command-line options"
    elif (folder / "tuning.toml").is_file():
        spec = load_tuning_config(folder / "tuning.toml").robot
        origin = str(folder / "tuning.toml")
    elif saved is None or saved == RobotSpec().label:
        spec, origin = RobotSpec(), "the built-in planar arm"
    else:
        raise InvalidInput(
            f"{what} was computed on robot {saved!r}: give it with --urdf FILE or "
            "--example-robot NAME (no tuning.toml in the folder)",
            name="robot", value=saved)
    robot = spec.build()
    if saved is not None and robot.name != saved:
        raise InvalidInput(f"{what} was computed on robot {saved!r}, but {origin} give robot "
                           f"{robot.name!r}", name="robot", value=robot.name)
    return robot
