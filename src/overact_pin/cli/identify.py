"""``overact-pin identify``: identify the block "allocator + robot" from an open-loop result.

Reads a saved :class:`~overact_pin.open_loop.OpenLoopResult` (``NAME.json`` + ``NAME.npz`` from
its ``save()``; give either file or the common base path), or a run folder holding one (any
``*.json`` of kind ``OpenLoopResult``, ``open_loop.json`` first), or a tuning folder from
``overact-pin tune`` (``tuning.json``, a :class:`~overact_pin.tuning.TuningResult`): its chosen
design point is re-evaluated on the open loop with the run's manoeuvre suite (the robot is the
one given by ``--urdf``/``--example-robot``/``--ee-frame``/``--output``, else the ``[robot]`` of
a ``tuning.toml`` in the folder, else the built-in planar arm if that is the run's robot), and
that open loop is saved as ``open_loop.json`` (+ ``.npz``) in the output folder.
Prints t1/t2 nominal and bounds and c_max, and writes ``identification.json`` (+ ``.npz``),
``identification_params.png`` (paper Fig 8) and ``identification_worst.png`` (paper Fig 9).

The output folder must be new or empty, an identify run of the same source and window, the
folder of a ``tune`` run (beside which it adds the identification), or a folder of saved
results without run marker that holds none of the files it writes: nothing is overwritten
(:mod:`overact_pin.pipeline.marker`; ``--force`` replaces another run).

Example
-------
``overact-pin identify runs/tune --window 0.9 --out runs/identify``
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from ..exceptions import CheckpointError, InvalidInput
from ._robot import add_robot_options, robot_options

#: File names written by the command.
OUTPUT_JSON = "identification"
FIG_PARAMS = "identification_params.png"
FIG_WORST = "identification_worst.png"
#: Everything the command writes (recorded in the run marker), but the re-evaluated open loop.
FILES = (f"{OUTPUT_JSON}.json", f"{OUTPUT_JSON}.npz", FIG_PARAMS, FIG_WORST)


def _fingerprint(result: Any) -> str:
    """SHA-256 of the open-loop result identified (its trajectories and parameters)."""
    import hashlib

    import numpy as np

    h = hashlib.sha256()
    for arr in (result.t, result.y, result.directions):
        h.update(np.ascontiguousarray(arr).tobytes())
    h.update(json.dumps(getattr(result, "params", None), sort_keys=True, default=str).encode())
    return h.hexdigest()


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``identify`` sub-command."""
    p = sub.add_parser(
        "identify",
        help="identify t1, t2, c of the allocator + robot from an open-loop or tuning result",
        description="Fit the coupled first-order model of spec §5 (paper §4) per direction and "
                    "write identification.json and the paper's Fig 8 and Fig 9.",
    )
    p.add_argument("source", metavar="RUN_DIR_or_FILE",
                   help="a saved OpenLoopResult (.json/.npz or base path), a folder holding one, "
                        "or a tuning folder (tuning.json)")
    p.add_argument("--out", default=None,
                   help="output folder (default: the run folder, or the file's folder)")
    p.add_argument("--force", action="store_true",
                   help="replace the run in --out (another command's, or other settings')")
    p.add_argument("--window", default=None, type=parse_window,
                   help="fit window: a fraction of the peak along-track speed in (0, 1] "
                        "(default 0.9) or a time span T0:T1 [s]")
    add_robot_options(p, "robot of a tuning folder (default: its tuning.toml, or the "
                             "planar arm)")
    p.set_defaults(func=run)


def parse_window(text: str) -> float | tuple[float, float]:
    """Parse ``--window``: ``"0.9"`` (fraction) or ``"0:0.5"`` (time span [s])."""
    from ..identification import validate_window

    try:
        if ":" in text:
            lo, hi = text.split(":", 1)
            value: Any = (float(lo), float(hi))
        else:
            value = float(text)
        return validate_window(value)
    except (ValueError, InvalidInput) as e:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a fraction in (0, 1] or a time span T0:T1 with 0 <= T0 < T1"
        ) from e


def run(args: argparse.Namespace) -> int:
    """Identify, print the summary, write the JSON and the two figures."""
    from ..identification import DEFAULT_WINDOW, identify
    from ..pipeline.marker import claim, settings_digest
    from ..plots import save_figure

    source = Path(args.source)
    out = Path(args.out) if args.out else (source if source.is_dir() else source.parent)
    result, evaluated = load_open_loop_source(source, robot_options(args))
    window = DEFAULT_WINDOW if args.window is None else args.window
    ident = identify(result, window=window)
    files = list(FILES) + (["open_loop.json", "open_loop.npz"] if evaluated else [])
    settings = settings_digest({"source": _fingerprint(result), "window": window})
    claim(out, "identify", settings, files=files, overwrite=args.force, add_to_unmarked=True)
    if evaluated:
        print(f"re-evaluated the open loop of the tuning's chosen point: "
              f"{result.save(out / 'open_loop')}")
    json_path = ident.save(out / OUTPUT_JSON)
    save_figure(ident.plot("params"), out / FIG_PARAMS)
    save_figure(ident.plot("worst"), out / FIG_WORST)
    print(f"identification of {ident.n_directions} directions"
          + (f" ({ident.allocator})" if ident.allocator else ""))
    print(ident.summary())
    print(f"wrote {json_path}, {out / FIG_PARAMS}, {out / FIG_WORST}")
    return 0


def load_open_loop_source(
    source: Path, robot_options: tuple[str | None, ...] = (None, None, None, None)
) -> tuple[Any, bool]:
    """Return ``(open-loop result, re-evaluated?)`` from a file, a run folder or a tuning folder.

    ``robot_options`` = ``(urdf, example_robot, ee_frame, output)`` of the CLI, used only to
    rebuild a tuning run's robot.

    Raises
    ------
    CheckpointError
        Nothing usable at ``source`` (missing path, no open-loop or tuning result inside).
    """
    if source.is_dir():
        return _from_dir(source, robot_options)
    base = source.with_suffix("") if source.suffix in (".json", ".npz") else source
    jpath = base.with_suffix(".json")
    if not jpath.exists():
        raise CheckpointError(f"{str(source)!r} not found (expected a saved OpenLoopResult, "
                              "a run folder or a tuning folder)", path=source)
    kind = _kind(jpath)
    if kind == "OpenLoopResult":
        return _load_open_loop(base), False
    if kind == "TuningResult":
        return _from_tuning(base, robot_options), True
    raise CheckpointError(f"{str(jpath)!r} holds a {kind!r}, expected an OpenLoopResult or a "
                          "TuningResult", path=jpath)


def _kind(jpath: Path) -> str | None:
    from .._io import read_json

    kind = read_json(jpath, what="saved result").get("kind")
    return kind if isinstance(kind, str) else None


def _load_open_loop(base: Path) -> Any:
    from ..open_loop import OpenLoopResult

    return OpenLoopResult.load(base)


def _from_dir(folder: Path, robot_options: tuple[str | None, ...]) -> tuple[Any, bool]:
    candidates = sorted(folder.glob("*.json"), key=lambda p: (p.name != "open_loop.json", p.name))
    for jpath in candidates:
        if _kind(jpath) == "OpenLoopResult":
            return _load_open_loop(jpath.with_suffix("")), False
    if (folder / "tuning.json").exists():
        return _from_tuning(folder / "tuning", robot_options), True
    raise CheckpointError(f"folder {str(folder)!r} holds no saved OpenLoopResult (*.json of kind "
                          "OpenLoopResult) and no tuning.json", path=folder)


def _from_tuning(base: Path, robot_options: tuple[str | None, ...]) -> Any:
    """Re-evaluate the open loop of a tuning run's chosen design point on its suite."""
    from ..open_loop import evaluate_open_loop
    from ..tuning import TuningResult

    tuning = TuningResult.load(base)
    robot = _tuning_robot(base.parent, tuning.robot, robot_options)
    return evaluate_open_loop(robot, tuning.chosen, tuning.suite)


def _tuning_robot(folder: Path, name: str, robot_options: tuple[str | None, ...]) -> Any:
    from ._robot import run_robot

    return run_robot(folder, name, options=robot_options, what="the tuning")  # type: ignore[arg-type]
