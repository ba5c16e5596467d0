"""Which run an output folder holds: the marker file that lets a command write there.

Every command that writes (``reproduce``, ``tune``, ``identify``, ``design``) first claims its
output folder with :func:`claim`. The claim succeeds when the folder

- does not exist or is empty;
- holds a marker (:data:`MARKER`) recording a run of the same command with the same settings
  (a re-run or a resume: the files it rewrites are its own, with the same numbers);
- holds a marker of runs this command may join (``identify`` and ``design`` beside a ``tune``
  run, ``design`` beside an ``identify`` run), and none of the files it writes belongs to them;
- (``identify`` only) holds saved results but no marker and none of the files ``identify``
  writes: it adds the identification beside the result it read, overwriting nothing.

Anything else is refused with an :class:`~overact_pin.exceptions.OutputError` that names what
the folder holds and the flag that overrides (``--restart`` for ``reproduce``, ``--force``
for the others). Overriding replaces the recorded runs: the files they wrote (listed in the
marker) are removed first, so a folder never mixes two runs. A folder that is not empty and
carries no marker holds someone else's files and is never written into.

The marker is JSON: ``{"format": 1, "written_by": "overact_pin", "version": ...,
"runs": {command: {"settings": hash, "files": [names written]}}}``.

Example
-------
>>> import tempfile
>>> from pathlib import Path
>>> out = Path(tempfile.mkdtemp()) / "run"
>>> _ = claim(out, "design", "abc", files=["design.json"])
>>> sorted(read_marker(out)["runs"])
['design']
>>> _ = claim(out, "design", "abc", files=["design.json"])  # the same run again: fine
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from .._io import atomic_write_json, ensure_dir, read_json, to_jsonable
from .._version import __version__
from ..exceptions import CheckpointError, OutputError

#: The marker file of a run folder.
MARKER = "overact_pin_run.json"
FORMAT = 1

#: The flag of each command that replaces the run(s) in its output folder.
OVERRIDE_FLAG = {"reproduce": "--restart", "tune": "--force", "identify": "--force",
                 "design": "--force", "compare": "--restart"}

#: Runs a command may write beside (files disjoint): the later stages of a tuning run.
JOINS: Mapping[str, frozenset[str]] = {
    "identify": frozenset({"tune"}),
    "design": frozenset({"tune", "identify"}),
}


def settings_digest(data: Any) -> str:
    """Return a short hash of JSON-able ``data`` (and the package version): a run's settings.

    Example
    -------
    >>> settings_digest({"a": 1}) == settings_digest({"a": 1}) != settings_digest({"a": 2})
    True
    """
    blob = json.dumps({"settings": to_jsonable(data), "version": __version__}, sort_keys=True)
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()[:16]


def read_marker(folder: str | os.PathLike[str]) -> dict[str, Any] | None:
    """Return the marker of ``folder`` (``None`` if there is none).

    Raises
    ------
    CheckpointError
        The marker is unreadable or not one this package wrote.
    """
    path = Path(folder) / MARKER
    if not path.is_file():
        return None
    data = read_json(path, what="run marker")
    runs = data.get("runs")
    if (data.get("written_by") != "overact_pin" or data.get("format") != FORMAT
            or not isinstance(runs, dict)
            or not all(isinstance(r, dict) and isinstance(r.get("settings"), str)
                       and isinstance(r.get("files"), list) for r in runs.values())):
        raise CheckpointError(f"run marker {str(path)!r} is corrupted or not written by "
                              "overact_pin; remove the folder or use another output folder",
                              path=path)
    return data


def _describe(runs: Mapping[str, Any]) -> str:
    return " and ".join(f"a {cmd!r} run (settings {r['settings']})" for cmd, r in runs.items())


def _others(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name != MARKER)


def claim(
    out: str | os.PathLike[str],
    command: str,
    settings: str,
    *,
    files: Iterable[str],
    overwrite: bool = False,
    add_to_unmarked: bool = False,
) -> Path:
    """Make ``out`` the folder of the run ``(command, settings)`` or refuse (see the module).

    Parameters
    ----------
    out
        The output folder (created if missing).
    command
        The command that writes (``"reproduce"``, ``"tune"``, ...).
    settings
        Hash of every setting that changes what it writes (:func:`settings_digest`).
    files
        Names (relative to ``out``, folders allowed) of everything the run may write.
    overwrite
        Replace whatever run the folder holds (the override flag of the command).
    add_to_unmarked
        Allow a folder without marker as long as none of ``files`` exists in it.

    Returns
    -------
    Path
        The folder.

    Raises
    ------
    OutputError
        The folder cannot be written, holds files of no run, or holds another run (the
        message names it and the flag that overrides).
    """
    folder = Path(out)
    flag = OVERRIDE_FLAG.get(command, "--force")
    names = sorted(set(files))
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"output path {str(folder)!r} exists and is not a folder", path=folder)
    marker = read_marker(folder) if folder.is_dir() else None
    runs: dict[str, Any] = dict(marker["runs"]) if marker else {}
    present = _others(folder) if folder.is_dir() else []
    if marker is None and present:
        clash = [n for n in names if (folder / n).exists()]
        if not add_to_unmarked or clash:
            shown = ", ".join((clash or present)[:6]) + (" ..." if len(clash or present) > 6
                                                          else "")
            raise OutputError(
                f"{str(folder)!r} is not empty and is not an overact_pin run folder (it holds "
                f"{shown}); {command} writes only into an empty folder or its own run "
                "folder: give another output folder", path=folder, found=present)
    mine = runs.get(command)
    others = {c: r for c, r in runs.items() if c != command}
    owned = {n for r in others.values() for n in r["files"]}
    same = mine is not None and mine["settings"] == settings
    joinable = set(others) <= JOINS.get(command, frozenset()) and not owned & set(names)
    if runs and not ((same or mine is None) and joinable):
        if not overwrite:
            raise OutputError(
                f"{str(folder)!r} holds {_describe(runs)}, not this {command!r} run (settings "
                f"{settings}); {command} never mixes runs: give another output folder, or "
                f"{flag} to replace it", path=folder, runs=sorted(runs))
        for run in runs.values():  # replace: remove the recorded runs' files first
            _remove(folder, run["files"])
        runs, mine, same = {}, None, False
    previous = set(mine["files"]) if same and mine is not None else set()
    runs[command] = {"settings": settings, "files": sorted(previous | set(names))}
    ensure_dir(folder)
    atomic_write_json(folder / MARKER, {"format": FORMAT, "written_by": "overact_pin",
                                        "version": __version__, "runs": runs})
    return folder


def _remove(folder: Path, names: Iterable[str]) -> None:
    """Remove the files (and emptied folders) a replaced run wrote."""
    for name in sorted(set(names), reverse=True):
        path = folder / name
        try:
            if path.is_dir():
                for child in sorted(path.rglob("*"), reverse=True):
                    child.unlink() if not child.is_dir() else child.rmdir()
                path.rmdir()
            elif path.exists():
                path.unlink()
        except OSError as e:
            raise OutputError(f"cannot remove {str(path)!r} of the replaced run: {e.strerror}",
                              path=path) from e


__all__ = ["FORMAT", "JOINS", "MARKER", "OVERRIDE_FLAG", "claim", "read_marker",
           "settings_digest"]
