"""The output folder of a pipeline run: which stages are done, under which settings.

The folder is claimed through its run marker (:mod:`~overact_pin.pipeline.marker`): empty, or
a ``reproduce`` run of the same settings. ``stages/state.json`` holds the settings hash, the
finished stages, the SHA-256 of each stage's files and the compute backend each stage ran with
(``"backends"``, :func:`stage_backend`); a stage whose files changed since it was saved is
refused rather than loaded, so a run never combines stages of different settings (a resumed run
may combine backends, whose numbers agree to ~1e-12: its ``results.json`` says which). The
tuning's own checkpoint is ``stages/tuning_checkpoint.ckpt``.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

from .._io import atomic_write_json, atomic_write_text, read_json
from ..config import dump_toml
from ..exceptions import CheckpointError
from .cluster_layout import CLUSTER_FIGURES, CLUSTER_STAGE_FILES
from .cluster_layout import stage_files as cluster_stage_files
from .marker import claim
from .report import FIGURES
from .schema import ReproduceConfig, TuningConfig

#: The genetic tuning's checkpoint inside a run folder.
TUNING_CHECKPOINT = Path("stages") / "tuning_checkpoint.ckpt"
#: The backend reported for a loaded stage whose run state recorded none (a folder written by
#: a version that did not record backends).
UNKNOWN_BACKEND = "unknown (loaded)"


def _state_path(folder: Path) -> Path:
    return folder / "stages" / "state.json"


def _read_state(folder: Path) -> dict[str, Any]:
    path = _state_path(folder)
    if not path.exists():
        return {}
    state = read_json(path, what="run state")
    if ("settings" not in state or not isinstance(state.get("done"), list)
            or not isinstance(state.get("files", {}), dict)
            or not isinstance(state.get("backends", {}), dict)):
        raise CheckpointError(f"run state {str(path)!r} is corrupted; remove the folder or "
                              "use --restart", path=path)
    return state


def stage_files(name: str, *, cluster: bool = False) -> tuple[str, ...]:
    """Return the files (relative to the run folder) the stage ``name`` saves.

    ``cluster=True``: the CMG cluster's run (:mod:`~overact_pin.pipeline.cluster_layout`).
    """
    if cluster:
        return cluster_stage_files(name)
    return tuple(f"{stem}{ext}" for stem in _STAGE_STEMS[name] for ext in (".json", ".npz"))


_STAGE_STEMS = {
    "tuning": ("tuning",),
    "open_loop": ("open_loop", "open_loop_default"),
    "identification": ("identification",),
    "design": ("design",),
    "closed_loop": ("closed_loop", "closed_loop_open"),
    "design_mimo": ("design_mimo",),  # [design] method = "both" | "mimo" only
    "closed_loop_other": ("closed_loop_other",),
}

#: Everything ``reproduce`` may write into its folder (recorded in the run marker).
#: The CMG cluster's run writes its own figures and stage files (one list: a folder's marker
#: names everything a ``reproduce`` run may write there, whatever the robot).
RUN_FILES: tuple[str, ...] = tuple(dict.fromkeys((
    "stages", "reproduce.toml", "tuning.toml", "results.json", "report.md", *FIGURES,
    *(f for name in _STAGE_STEMS for f in stage_files(name)),
    *CLUSTER_FIGURES, *CLUSTER_STAGE_FILES,
)))


def _digest(path: Path) -> str:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError as e:
        raise CheckpointError(f"stage file {str(path)!r} cannot be read: {e.strerror}; "
                              "use --restart", path=path) from e


def prepare(out: str | os.PathLike[str], cfg: ReproduceConfig, *, resume: bool) -> Path:
    """Create or reopen the run folder ``out`` for ``cfg``; return it (see the module).

    The folder is claimed first (:func:`~overact_pin.pipeline.marker.claim`): it must be empty
    or the marked folder of a ``reproduce`` run with the same settings; ``resume=False``
    (``--restart``) replaces whatever run it holds.

    Raises
    ------
    OutputError
        The folder holds another run or files of no run (see the marker module).
    """
    settings = cfg.settings_hash()
    folder = claim(out, "reproduce", settings, files=RUN_FILES, overwrite=not resume)
    state = _read_state(folder)
    if state and state["settings"] != settings:
        if resume:
            raise CheckpointError(
                f"{str(folder)!r} holds a run with other settings ({state['settings']} ≠ "
                f"{settings}); use another --out folder, or --restart to overwrite it",
                path=folder,
            )
        state = {}
    if not resume:
        state = {}
        ckpt = folder / TUNING_CHECKPOINT
        if ckpt.exists():
            ckpt.unlink()
    atomic_write_json(_state_path(folder), {"settings": settings,
                                            "done": state.get("done", []),
                                            "files": state.get("files", {}),
                                            "backends": state.get("backends", {})})
    _write_configs(folder, cfg)
    return folder


def _write_configs(folder: Path, cfg: ReproduceConfig) -> None:
    """Write the effective configuration.

    ``reproduce.toml`` holds all of it and ``tuning.toml`` the tables that ``tune``,
    ``identify`` and ``view`` read, so they work on this folder too.
    """
    atomic_write_text(folder / "reproduce.toml", dump_toml(cfg))
    tuning = TuningConfig(robot=cfg.robot, suite=cfg.suite, search=cfg.search, ga=cfg.ga)
    atomic_write_text(folder / "tuning.toml", dump_toml(tuning))


def is_done(folder: Path | None, name: str) -> bool:
    """Whether the stage ``name`` of the run in ``folder`` is finished, its files unchanged.

    Raises
    ------
    CheckpointError
        The stage is recorded as finished but its files changed since (another command or a
        hand edit wrote them): the run would combine results of different settings.
    """
    if folder is None:
        return False
    state = _read_state(folder)
    if name not in state.get("done", []):
        return False
    recorded = state.get("files", {}).get(name)
    if not isinstance(recorded, dict):
        raise CheckpointError(f"run state of {str(folder)!r} records stage {name!r} without "
                              "the checksums of its files; use --restart", path=folder)
    for fname, digest in recorded.items():
        if _digest(folder / fname) != digest:
            raise CheckpointError(
                f"stage {name!r} of the run in {str(folder)!r}: {fname} changed since the stage "
                "was saved (written by another run or by hand); reproduce never combines "
                "stages of different runs: use --restart or another --out folder",
                path=folder / fname)
    return True


def mark_done(folder: Path, name: str, cfg: ReproduceConfig, *,
              backend: str | None = None) -> None:
    """Record that the stage ``name`` of the run in ``folder`` is finished (with checksums).

    ``backend``: the compute backend the stage ran with, read back by :func:`stage_backend`
    when a later run loads the stage (``None``: none recorded).
    """
    state = _read_state(folder)
    done = [s for s in state.get("done", []) if s != name] + [name]
    files = dict(state.get("files", {}))
    files[name] = {f: _digest(folder / f)
                   for f in stage_files(name, cluster=cfg.robot.is_cluster)}
    backends = {s: b for s, b in state.get("backends", {}).items() if s != name}
    if backend is not None:
        backends[name] = backend
    atomic_write_json(_state_path(folder), {"settings": cfg.settings_hash(), "done": done,
                                            "files": files, "backends": backends})


def stage_backend(folder: Path, name: str) -> str:
    """Return the backend the finished stage ``name`` of ``folder`` was computed with.

    :data:`UNKNOWN_BACKEND` when the run state recorded none (a folder of an older version).
    """
    backend = _read_state(folder).get("backends", {}).get(name)
    return backend if isinstance(backend, str) else UNKNOWN_BACKEND


__all__ = ["RUN_FILES", "TUNING_CHECKPOINT", "UNKNOWN_BACKEND", "is_done", "mark_done", "prepare",
           "stage_backend", "stage_files"]
