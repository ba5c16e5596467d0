"""Saved results the viewer can play: finding them in a run folder and loading them."""

from __future__ import annotations

import collections
import importlib
import os
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from .._io import load_dataclass, read_json
from ..exceptions import CheckpointError, UnknownName

#: Saved result kinds the viewer knows: (file stem, module, class name), in the order
#: :func:`find_results` lists them.
KNOWN_RESULTS: tuple[tuple[str, str, str], ...] = (
    ("open_loop", "overact_pin.open_loop", "OpenLoopResult"),
    ("closed_loop", "overact_pin.closed_loop", "ClosedLoopResult"),
    ("kinematic", "overact_pin.kinematic", "KinematicResult"),
    ("slew", "overact_pin.spacecraft.slew", "SlewResult"),
)



# ---------------------------------------------------------------------- saved runs
def find_results(folder: str | os.PathLike[str]) -> dict[str, Path]:
    """List the saved results with joint trajectories in a run folder.

    Returns ``{name: path without suffix}``: the known kinds first (``open_loop``,
    ``closed_loop``, ``kinematic``: :data:`KNOWN_RESULTS`), then any other saved result
    (``NAME.json`` + ``NAME.npz`` written by ``save``) whose fields include ``t`` and ``q``, or
    ``t``, ``attitude`` and ``delta`` (a spacecraft slew, e.g. ``singular_slew_ekf``).

    Raises
    ------
    CheckpointError
        ``folder`` does not exist or is not a folder.
    """
    root = Path(folder)
    if not root.is_dir():
        raise CheckpointError(f"run folder {str(root)!r} not found", path=root)
    found: dict[str, Path] = {}
    for stem, _, _ in KNOWN_RESULTS:
        if (root / f"{stem}.json").is_file() and (root / f"{stem}.npz").is_file():
            found[stem] = root / stem
    for jpath in sorted(root.glob("*.json")):
        if jpath.stem in found or not jpath.with_suffix(".npz").is_file():
            continue
        try:
            meta = read_json(jpath)
        except CheckpointError:
            continue  # not a saved result: nothing to view
        fields = meta.get("fields")
        if isinstance(fields, dict) and "t" in fields and (
                "q" in fields or {"attitude", "delta"} <= set(fields)):  # a slew
            found[jpath.stem] = jpath.with_suffix("")
    return found


def load_result(path: str | os.PathLike[str]) -> Any:
    """Load a saved result (``path`` with or without ``.json``) for :func:`show`.

    A result of a known kind is loaded by its class's ``load`` (:data:`KNOWN_RESULTS`); any
    other saved result (or a known one whose module is not installed) is loaded as a
    ``SimpleNamespace`` of its fields, which :func:`show` accepts all the same.

    Raises
    ------
    CheckpointError
        The files are missing or corrupted.
    """
    base = Path(path)
    if base.suffix in (".json", ".npz"):
        base = base.with_suffix("")
    kind = read_json(base.with_suffix(".json"), what="saved result").get("kind")
    for _, module_name, class_name in KNOWN_RESULTS:
        if kind != class_name:
            continue
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as e:
            if e.name != module_name:
                raise
            break
        cls = getattr(module, class_name, None)
        if cls is not None and hasattr(cls, "load"):
            return cls.load(base)
        break
    factories: dict[str, Any] = collections.defaultdict(lambda: SimpleNamespace)
    return load_dataclass(base, factories)


def load_run(folder: str | os.PathLike[str], name: str | None = None) -> tuple[str, Any]:
    """Load the result to view from a run folder: ``(name, result)``.

    Parameters
    ----------
    folder
        A folder written by ``overact-pin tune``/``reproduce`` (or any folder of saved results),
        or one saved result (``NAME.json``, ``NAME.npz`` or the base path ``NAME``).
    name
        Which result (e.g. ``"closed_loop"``); ``None`` = the first of :func:`find_results`.

    Raises
    ------
    CheckpointError
        The folder has no viewable result.
    UnknownName
        ``name`` is not one of the folder's viewable results (the message lists them).
    """
    path = Path(folder)
    base = path.with_suffix("") if path.suffix in (".json", ".npz") else path
    if not path.is_dir() and base.with_suffix(".json").is_file():  # one saved result
        if name is not None and name != base.name:
            raise UnknownName(f"{str(path)!r} is the saved result {base.name!r}, not {name!r}",
                              name=name, valid=[base.name])
        return base.name, load_result(base)
    found = find_results(folder)
    if not found:
        known = ", ".join(f"{stem}.json" for stem, _, _ in KNOWN_RESULTS)
        raise CheckpointError(
            f"no viewable result in {str(folder)!r}: expected a saved result with joint "
            f"trajectories ({known}, or any saved result with fields t and q)",
            path=Path(folder))
    if name is None:
        name = next(iter(found))
    if name not in found:
        raise UnknownName(f"no result {name!r} in {str(folder)!r}; viewable results: "
                          f"{', '.join(found)}", name=name, valid=list(found))
    return name, load_result(found[name])
