"""A cold run's later kernels compiled in a background process (issue 16 item 4).

The first ``reproduce`` after an install compiles the numba kernels. Numba compiles under one
lock per process, so a process compiles one kernel at a time, and while the tuning's manoeuvre
kernel compiles the second core idles. :func:`background_warmup` uses it: on a cold cache it
starts ``python -m overact_pin.pipeline.warmup design MARKER``, a process that compiles the
design stage's kernels (:mod:`overact_pin.structured.siso`, by running a small
:func:`~overact_pin.hinf.synthesize_pi` with the numba backend) into numba's cache
(``cache=True``) and then writes ``MARKER``; the run waits for it before its design stage, which
then loads them from the cache. Compiled code is the same whichever process compiled it, so the
numbers do not depend on it.

The cache counts as cold when the marker is missing: a file in the kernels' own cache folder
(``Dispatcher.stats.cache_path``: ``$NUMBA_CACHE_DIR`` or ``__pycache__`` beside the module)
whose name holds a hash of the package's and numba's versions and the kernels' source. A
marker without its kernels (a cache emptied by hand) only costs the in-process compilation.
Nothing starts with ``workers < 2`` (the run may use one core), the numpy backend, or a warm
cache. The process never outlives the run: the context manager ends it (``terminate``, then
``kill``) on every way out, errors and Ctrl-C included, and the process ends itself when its
parent dies (:func:`_exit_with_parent`). If it fails or is late (:data:`WAIT_S`), the design
stage compiles in its own process as without it.

Example
-------
>>> with background_warmup(("design",), workers=1) as warm:  # one worker: nothing starts
...     warm.started
()
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import subprocess
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from types import ModuleType

from .._version import __version__
from ..exceptions import UnknownName

#: The tasks: the modules whose kernels each compiles.
TASKS = {"design": "overact_pin.structured.siso"}
#: Seconds the run waits for a task before its stage compiles by itself.
WAIT_S = 120.0


def _module(task: str) -> ModuleType:
    if task not in TASKS:
        raise UnknownName(f"warm-up task {task!r} is unknown; valid tasks: "
                          f"{', '.join(TASKS)}", name=task, valid=list(TASKS))
    import importlib

    return importlib.import_module(TASKS[task])


def marker(task: str) -> Path:
    """Return the marker file of ``task``: present once its kernels are in numba's cache.

    Example
    -------
    >>> marker("design").name.startswith("overact_pin_warmup_design_")
    True
    """
    import numba

    module = _module(task)
    source = Path(str(module.__file__)).read_bytes()
    key = hashlib.sha256(f"{__version__}|{numba.__version__}|{sys.version}|".encode()
                         + source).hexdigest()[:20]
    dispatchers = [v for v in vars(module).values() if hasattr(v, "stats")
                   and getattr(v, "__module__", None) == module.__name__]
    return Path(dispatchers[0].stats.cache_path) / f"overact_pin_warmup_{task}_{key}"


class Warmup:
    """The background processes of :func:`background_warmup` (one per started task)."""

    def __init__(self) -> None:
        self._procs: dict[str, subprocess.Popen[bytes]] = {}

    @property
    def started(self) -> tuple[str, ...]:
        """The tasks that got a background process."""
        return tuple(self._procs)

    @property
    def pids(self) -> dict[str, int]:
        """Process id of each started task."""
        return {task: proc.pid for task, proc in self._procs.items()}

    def wait(self, task: str, *, timeout: float = WAIT_S) -> bool:
        """Wait for ``task``'s process; return True if it compiled (False: none, failed, late).

        A process still running after ``timeout`` seconds is ended.
        """
        proc = self._procs.get(task)
        if proc is None:
            return False
        try:
            code = proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            _end(proc)
            return False
        return code == 0

    def close(self) -> None:
        """End every process still running and reap them all."""
        for proc in self._procs.values():
            _end(proc)


def _end(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@contextlib.contextmanager
def background_warmup(tasks: Sequence[str], *, workers: int) -> Iterator[Warmup]:
    """Start a compiling process per task whose kernels are not cached; end them all on exit.

    Nothing starts with ``workers < 2``, with the numpy backend, or for a task whose
    :func:`marker` exists.
    """
    from ..kernels.backend import resolve_backend

    warm = Warmup()
    try:
        if workers >= 2 and resolve_backend(None) == "numba":
            for task in tasks:
                path = marker(task)
                if path.exists():
                    continue
                env = {**os.environ, "OVERACT_PIN_BACKEND": "numba"}
                warm._procs[task] = subprocess.Popen(
                    [sys.executable, "-m", __name__, task, str(path), str(os.getpid())],
                    env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL)
        yield warm
    finally:
        warm.close()


def _design_task() -> None:
    """Compile the design stage's kernels: a small PI synthesis with the numba backend."""
    from ..hinf import synthesize_pi

    synthesize_pi((100.0, 115.0), (105.0, 120.0), 0.05, grid=(2, 2), n_starts=1, n_freq=200,
                  validation_grid=(2, 2))


def _exit_with_parent(parent: int) -> None:
    """End this process as soon as the process ``parent`` is gone (a daemon thread polls)."""
    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="overact-warmup-watchdog", daemon=True).start()


def _main(argv: Sequence[str]) -> int:
    task, path, parent = argv
    _exit_with_parent(int(parent))
    {"design": _design_task}[task]()
    done = Path(path)
    tmp = done.with_name(done.name + f".{os.getpid()}.tmp")
    tmp.write_text("compiled\n", encoding="utf-8")
    os.replace(tmp, done)
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))


__all__ = ["TASKS", "WAIT_S", "Warmup", "background_warmup", "marker"]
