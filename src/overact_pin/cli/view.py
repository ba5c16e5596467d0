"""``overact-pin view DIR``: play a saved run's manoeuvres in the browser (Meshcat).

Loads a result with joint trajectories from the run folder (``open_loop.json``,
``closed_loop.json``, ... written by ``tune``/``reproduce``; see
:func:`overact_pin.viewer.find_results`) on the run's robot (``--urdf``/``--example-robot``/
``--ee-frame``/``--output``, else the ``[robot]`` of the folder's ``tuning.toml``, else the
built-in planar arm if that is the robot the result names), starts a Meshcat server on
127.0.0.1, prints the URL, opens it (unless ``--no-open``) and serves until Ctrl-C
(``--no-wait``: exit at once, for scripts and tests).

Example
-------
``overact-pin view runs/paper --direction 9 --no-open --port 7010``
"""

from __future__ import annotations

import argparse
import sys
import time
import urllib.parse
from pathlib import Path
from typing import Any

from ._robot import add_robot_options, robot_options

#: Seconds between two checks that the server is still alive while serving.
POLL_PERIOD = 0.5


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``view`` sub-command."""
    p = sub.add_parser(
        "view", help="play a saved run's manoeuvres in the browser (meshcat)",
        description="Play a saved run (open-loop manoeuvres, closed-loop run, ...) in a Meshcat "
                    "browser viewer served on 127.0.0.1; serve until Ctrl-C.")
    p.add_argument("run_dir", metavar="DIR",
                   help="run folder written by 'tune'/'reproduce', or one saved result (.json)")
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
    add_robot_options(p, "robot (default: the [robot] of DIR/tuning.toml, or the planar arm)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Load the run, start the viewer, print its URL and serve until Ctrl-C."""
    from ..exceptions import InvalidInput
    from ..viewer import load_run, show

    name, result = load_run(args.run_dir, args.result)
    run_dir = Path(args.run_dir)
    robot = _robot(run_dir if run_dir.is_dir() else run_dir.parent, result, name,
                   robot_options(args))
    try:
        handle = show(robot, result, direction=args.direction, open=not args.no_open,
                      port=args.port)
    except InvalidInput as e:
        raise InvalidInput(f"{name}: {e}", **e.data) from e
    try:
        what = f"{name}" + ("" if args.direction is None else f", direction {args.direction}")
        print(f"viewer ({what}): {handle.url}", flush=True)
        if not args.no_open and not handle.opened:
            port = urllib.parse.urlsplit(handle.url).port
            print("no web browser could be opened here: open the URL above in one (from another "
                  f"machine, forward the port first: ssh -L {port}:127.0.0.1:{port} HOST)",
                  file=sys.stderr)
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


def _robot(folder: Path, result: Any, name: str, options: tuple[str | None, ...]) -> Any:
    """Build the run's robot, checked against the robot name the result records (if any)."""
    from ._robot import run_robot

    saved = getattr(result, "robot", None)
    saved = saved if isinstance(saved, str) and saved else None
    return run_robot(folder, saved, options=options, what=name)  # type: ignore[arg-type]
