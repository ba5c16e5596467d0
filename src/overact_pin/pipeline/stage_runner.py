"""Run or load one stage of a reproduce run folder: the rule both orchestrations share.

A stage whose completion is marked in the run folder (:func:`~overact_pin.pipeline.folder.is_done`)
is loaded instead of recomputed, so an interrupted run resumes; a computed stage is saved and then
marked done (:func:`~overact_pin.pipeline.folder.mark_done`), so a stage is never marked before its
file is written. Each stage's wall time is kept in :attr:`StageRunner.timings`, the compute backend
it ran with in :attr:`StageRunner.backends` (recorded with its completion mark, so a loaded stage
reports the backend of the run that computed it), and progress events ("start", "loaded",
"done") go to the caller's ``progress`` callback.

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
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from .folder import is_done, mark_done, stage_backend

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
    backends
        The compute backend each stage computes with in this process (stage name →
        ``"numba"`` | ``"numpy"``); a stage not named is reported in no backend.
    """

    def __init__(self, folder: Path | None, cfg: Any, progress: Progress, *,
                 backends: Mapping[str, str] | None = None) -> None:
        self.folder = folder
        self.cfg = cfg
        self.progress = progress
        self._backends = dict(backends or {})
        #: Wall time of each stage run so far [s] (0 for a loaded stage).
        self.timings: dict[str, float] = {}
        #: Backend each stage run so far was computed with: this process's for a computed
        #: stage, the one its completion mark recorded for a loaded stage
        #: (:func:`~overact_pin.pipeline.folder.stage_backend`).
        self.backends: dict[str, str] = {}

    def __call__(self, name: str, compute: Callable[[], Any], load: Callable[[Path], Any],
                 save: Callable[[Any, Path], Any]) -> Any:
        """Load stage ``name`` if the folder marks it done, else compute, save and mark it."""
        folder = self.folder
        path = folder / name if folder is not None else None
        if folder is not None and path is not None and is_done(folder, name):
            self.progress(name, {"event": "loaded"})
            self.timings[name] = 0.0
            if name in self._backends:
                self.backends[name] = stage_backend(folder, name)
            return load(path)
        self.progress(name, {"event": "start"})
        start = time.perf_counter()
        value = compute()
        self.timings[name] = time.perf_counter() - start
        backend = self._backends.get(name)
        if backend is not None:
            self.backends[name] = backend
        if folder is not None and path is not None:
            save(value, path)
            mark_done(folder, name, self.cfg, backend=backend)
        self.progress(name, {"event": "done", "seconds": self.timings[name]})
        return value
