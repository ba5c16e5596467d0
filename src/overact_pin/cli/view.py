"""``overact-pin view DIR``: play a saved run's manoeuvres in the browser (Meshcat).

Loads a result with joint trajectories from the run folder (``open_loop.json``,
``closed_loop.json``, ... written by ``tune``/``reproduce``; see
:func:`overact_pin.viewer.find_results`), starts a Meshcat server on 127.0.0.1, prints the URL,
opens it (unless ``--no-open``) and serves until Ctrl-C (``--no-wait``: exit at once, for
scripts and tests).

Example
-------
``overact-pin view runs/paper --direction 9 --no-open --port 7010``
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

#: Seconds between two checks that the server is still alive while serving.
POLL_PERIOD = 0.5


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``view`` sub-command."""
    p = sub.add_parser(
        "view", help="play a saved run's manoeuvres in the browser (meshcat)",
        description="Play a saved run (open-loop manoeuvres, closed-loop run, ...) in a Meshcat "
                    "browser viewer served on 127.0.0.1; serve until Ctrl-C.")
    p.add_argument("run_dir", metavar="DIR", help="run folder written by 'tune'/'reproduce'")
    p.add_argument("--result", metavar="NAME", default=None,
                   help="which saved result to play, e.g. open_loop or closed_loop "
                        "(default: the first found, open_loop first)")
    p.add_argument("--direction", metavar="K", type=int, default=None,
                   help="play only manoeuvre K of an open-loop result (default: all, in turn)")
    p.add_argument("--no-open", action="store_true", help="do not open a web browser")
    p.add_argument("--port", metavar="P", type=int, default=None,
                   help="web port of the viewer (default: the first free one from 7000)")
    p.add_argument("--no-wait", action="store_true",
                   help="exit once the scene is loaded instead of serving until Ctrl-C")
    p.add_argument("--urdf", help="URDF file of the robot (default: the built-in planar arm)")
    p.add_argument("--example-robot", help="example-robot-data name, e.g. panda")
    p.add_argument("--ee-frame", help="end-effector frame (required with --urdf/--example-robot)")
    p.add_argument("--output", default=None, help="'xy', 'position' or rows like 0,1")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Load the run, start the viewer, print its URL and serve until Ctrl-C."""
    from ..exceptions import InvalidInput
    from ..robot_spec import RobotSpec
    from ..viewer import load_run, show

    name, result = load_run(args.run_dir, args.result)
    spec = RobotSpec.from_cli(args.urdf, args.example_robot, args.ee_frame, args.output)
    _check_robot_name(spec, result, name)
    robot = spec.build()
    try:
        handle = show(robot, result, direction=args.direction, open=not args.no_open,
                      port=args.port)
    except InvalidInput as e:
        raise InvalidInput(f"{name}: {e}", **e.data) from e
    try:
        what = f"{name}" + ("" if args.direction is None else f", direction {args.direction}")
        print(f"viewer ({what}): {handle.url}", flush=True)
        if args.no_wait:
            return 0
        print("serving on 127.0.0.1; press Ctrl-C to stop", file=sys.stderr, flush=True)
        try:
            while handle.server is None or handle.server.alive:
                time.sleep(POLL_PERIOD)
        except KeyboardInterrupt:
            return 0
        print("overact-pin view: error: the meshcat server stopped unexpectedly",
              file=sys.stderr)
        return 2
    finally:
        handle.close()


def _check_robot_name(spec: Any, result: Any, name: str) -> None:
    """Refuse the default planar arm for a run saved on another (named) robot."""
    from ..exceptions import InvalidInput

    saved = getattr(result, "robot", None)
    default = spec.urdf is None and spec.example_robot_data is None
    if default and isinstance(saved, str) and saved and saved != spec.builtin:
        raise InvalidInput(
            f"{name} was computed on robot {saved!r}; give it with --urdf FILE or "
            f"--example-robot NAME, and --ee-frame", name="robot", value=saved)
