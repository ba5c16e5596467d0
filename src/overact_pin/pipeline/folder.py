"""The output folder of a pipeline run: which stages are done, under which settings.

``stages/state.json`` holds the settings hash of the run and the finished stages; a folder of a
run with other settings is refused on resume (or cleared with ``resume=False``). The tuning's
own checkpoint is ``stages/tuning_checkpoint.ckpt``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from .._io import atomic_write_json, atomic_write_text, ensure_dir
from ..config import dump_toml
from ..exceptions import CheckpointError
from .schema import ReproduceConfig, TuningConfig

#: The genetic tuning's checkpoint inside a run folder.
TUNING_CHECKPOINT = Path("stages") / "tuning_checkpoint.ckpt"


def _state_path(folder: Path) -> Path:
    return folder / "stages" / "state.json"


def _read_state(folder: Path) -> dict[str, Any]:
    path = _state_path(folder)
    if not path.exists():
        return {}
    try:
        state = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise CheckpointError(f"run state {str(path)!r} is corrupted: {e}; remove the folder "
                              "or use another --out", path=path) from e
    if not isinstance(state, dict) or "settings" not in state or "done" not in state:
        raise CheckpointError(f"run state {str(path)!r} is corrupted; remove the folder or "
                              "use another --out", path=path)
    return state


def prepare(out: str | os.PathLike[str], cfg: ReproduceConfig, *, resume: bool) -> Path:
    """Create or reopen the run folder ``out`` for ``cfg``; return it (see the module)."""
    folder = ensure_dir(out)
    state = _read_state(folder)
    settings = cfg.settings_hash()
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
    atomic_write_json(_state_path(folder), {"settings": settings, "done": state.get("done", [])})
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
    """Whether the stage ``name`` of the run in ``folder`` is finished."""
    return folder is not None and name in _read_state(folder).get("done", [])


def mark_done(folder: Path, name: str, cfg: ReproduceConfig) -> None:
    """Record that the stage ``name`` of the run in ``folder`` is finished."""
    state = _read_state(folder)
    done = [s for s in state.get("done", []) if s != name] + [name]
    atomic_write_json(_state_path(folder), {"settings": cfg.settings_hash(), "done": done})



__all__ = ["TUNING_CHECKPOINT", "is_done", "mark_done", "prepare"]
