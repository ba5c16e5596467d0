"""Run or load one stage of a reproduce run folder: the rule both orchestrations share.

A stage whose completion is marked in the run folder (:func:`~overact_pin.pipeline.folder.is_done`)
is loaded instead of recomputed, so an interrupted run resumes; a computed stage is saved and then
marked done (:func:`~overact_pin.pipeline.folder.mark_done`), so a stage is never marked before its
file is written. Each stage's wall time is kept in :attr:`StageRunner.timings` and progress events
("start", "loaded", "done") go to the caller's ``progress`` callback.

Example
-------
>>> from overact_pin.pipeline.stage_runner import StageRunner
>>> run = StageRunner(None, None, lambda name, info: None)  # no folder: compute only
>>> run("answer", lambda: 42, load=lambda path: None, save=lambda value, path: None)
42
>>> sorted(run.timings)
['answer']
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .folder import is_done, mark_done

#: ``progress(stage, info)``: the callback of :func:`~overact_pin.pipeline.run.reproduce`.
Progress = Callable[[str, dict[str, Any]], Any]


class StageRunner:
    """Compute, save and mark, or load, the stages of one run folder.

    Parameters
    ----------
    folder
        The run folder, or ``None`` to compute every stage without saving.
    cfg
        The run's settings, recorded with each completion mark.
    progress
        ``progress(stage, info)`` receives ``{"event": "start" | "loaded" | "done", ...}``.
    """

    def __init__(self, folder: Path | None, cfg: Any, progress: Progress) -> None:
        self.folder = folder
        self.cfg = cfg
        self.progress = progress
        #: Wall time of each stage run so far [s] (0 for a loaded stage).
        self.timings: dict[str, float] = {}

    def __call__(self, name: str, compute: Callable[[], Any], load: Callable[[Path], Any],
                 save: Callable[[Any, Path], Any]) -> Any:
        """Load stage ``name`` if the folder marks it done, else compute, save and mark it."""
        folder = self.folder
        path = folder / name if folder is not None else None
        if folder is not None and path is not None and is_done(folder, name):
            self.progress(name, {"event": "loaded"})
            self.timings[name] = 0.0
            return load(path)
        self.progress(name, {"event": "start"})
        start = time.perf_counter()
        value = compute()
        self.timings[name] = time.perf_counter() - start
        if folder is not None and path is not None:
            save(value, path)
            mark_done(folder, name, self.cfg)
        self.progress(name, {"event": "done", "seconds": self.timings[name]})
        return value
