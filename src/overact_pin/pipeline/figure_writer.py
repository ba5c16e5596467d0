"""Write a run's figures, in forked processes when the run has more than one worker.

Drawing and encoding the six figures of ``reproduce`` costs about 1.2 CPU-s, all of it in
matplotlib's Python code under the GIL, so threads cannot share it. With ``workers ≥ 2`` on
Linux, :func:`save_figures` forks ``min(workers, len(figures)) − 1`` children; each draws an
interleaved share of the figures (every ``k``-th one) into its own files, while the parent draws
its share. :func:`start_figures` with ``in_background=True`` forks children for every figure
and returns at once: :func:`overact_pin.pipeline.reproduce` draws the tuning's, open loop's and
identification's figures that way while it designs the controller, on the second core, and
waits for them when it writes the report (:meth:`PendingFigures.finish`). A figure's file is
written atomically by whichever process draws it, so the bytes do not depend on the split
(tested).

The parent never relies on a child: if a child fails, is killed or has not ended within
:data:`CHILD_TIMEOUT_S` after the parent's share is done, the parent kills it and draws that
child's figures itself, so an error surfaces from the parent with its real traceback. With one
worker, off Linux (``fork`` is unsafe with macOS's system frameworks and absent on Windows) or
for a single figure, the figures are drawn one after another in this process.

Example
-------
>>> import tempfile
>>> from pathlib import Path
>>> from overact_pin.plots import MARGINS
>>> def figure():
...     fig = MARGINS["pareto"].figure((3.0, 2.0))
...     fig.subplots().plot([0, 1], [1, 0])
...     return fig
>>> folder = Path(tempfile.mkdtemp())
>>> written = save_figures({"a.png": figure, "b.png": figure}, folder, workers=2)
>>> [p.name for p in written], (folder / "a.png").read_bytes() == (folder / "b.png").read_bytes()
(['a.png', 'b.png'], True)
"""

from __future__ import annotations

import os
import signal
import sys
import time
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from .._validation import positive_int

#: How long [s] the parent waits for a child once its own share is drawn, before it kills the
#: child and draws the child's figures itself (a child draws about one second of figures).
CHILD_TIMEOUT_S = 60.0


def can_fork() -> bool:
    """Return whether figures may be drawn in forked processes here (Linux only)."""
    return sys.platform.startswith("linux") and hasattr(os, "fork")


def save_figures(figures: Mapping[str, Callable[[], Any]], folder: str | os.PathLike[str], *,
                 workers: int = 1) -> list[Path]:
    """Draw and save each ``figures[name]()`` as ``folder / name`` (PNG, atomically).

    Parameters
    ----------
    figures
        File name → a function returning the matplotlib ``Figure`` to save; the functions
        must not depend on each other (each may run in another process).
    folder
        The output folder (exists).
    workers
        Processes to draw in (this one and ``workers − 1`` forked children at most).

    Returns
    -------
    list of Path
        The files written, in the order of ``figures``.

    Raises
    ------
    InvalidInput
        ``workers`` is not an integer ≥ 1.
    """
    return start_figures(figures, folder, workers=workers).finish()


def start_figures(figures: Mapping[str, Callable[[], Any]], folder: str | os.PathLike[str], *,
                  workers: int = 1, in_background: bool = False) -> PendingFigures:
    """Fork the children that draw their shares of ``figures``; return the pending job.

    ``in_background=True`` leaves no share to this process: ``min(workers − 1, len(figures))``
    children draw every figure while this process goes on (the pipeline draws the first
    stages' figures while it designs the controller); with one worker, or where
    :func:`can_fork` is false, nothing is forked and :meth:`PendingFigures.finish` draws them.
    Otherwise as :func:`save_figures`, which is ``start_figures(...).finish()``.

    Raises
    ------
    InvalidInput
        ``workers`` is not an integer ≥ 1.
    """
    workers = positive_int(workers, "workers")
    items = list(figures.items())
    processes = min(workers, len(items) + (1 if in_background else 0)) if can_fork() else 1
    shares = processes - 1 if in_background else processes
    if processes <= 1:
        return PendingFigures(Path(folder), items, {})
    # Importing in the child would take the import lock, which a thread of the parent may
    # hold at the fork: everything a figure needs is imported before it.
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.pyplot  # noqa: F401

    first = 0 if in_background else 1
    children = {}
    for k in range(first, shares):
        share = items[k::shares]
        children[_fork(Path(folder), share)] = share
    return PendingFigures(Path(folder), [] if in_background else items[0::shares], children,
                          order=[name for name, _ in items])


class PendingFigures:
    """Figures being drawn by forked children, and this process's share (:func:`start_figures`).

    Call :meth:`finish` (it draws this process's share, waits for the children and redraws a
    failed child's share) or :meth:`cancel` (it kills the children; a figure a child has
    already written stays, complete: every file is written atomically).
    """

    def __init__(self, folder: Path, own: list[tuple[str, Callable[[], Any]]],
                 children: dict[int, list[tuple[str, Callable[[], Any]]]], *,
                 order: list[str] | None = None) -> None:
        self.folder = folder
        self._own = own
        self._children = children
        self._order = order if order is not None else [name for name, _ in own]

    @property
    def forked(self) -> int:
        """The number of children still to be waited for."""
        return len(self._children)

    def finish(self) -> list[Path]:
        """Draw this process's share, wait for the children; return every file, in order.

        A child that failed, was killed or has not ended :data:`CHILD_TIMEOUT_S` after this
        process's share is drawn is killed and its share drawn here (so a figure's error is
        raised here, with its traceback).
        """
        from ..plots import save_figure

        try:  # an error here (or in a redrawn share) leaves no child running
            for name, make in self._own:
                save_figure(make(), self.folder / name)
            self._own = []
            while self._children:
                pid, share = next(iter(self._children.items()))
                ok = _wait(pid, CHILD_TIMEOUT_S)
                del self._children[pid]
                if not ok:
                    for name, make in share:
                        save_figure(make(), self.folder / name)
        except BaseException:
            self.cancel()
            raise
        return [self.folder / name for name in self._order]

    def cancel(self) -> None:
        """Kill the children (this process's share is not drawn)."""
        for pid in self._children:
            _kill(pid)
        self._children = {}
        self._own = []


def _fork(folder: Path, share: list[tuple[str, Callable[[], Any]]]) -> int:
    """Fork a child that saves ``share`` into ``folder`` and exits (0 if all were written)."""
    from ..plots import save_figure

    sys.stdout.flush()
    sys.stderr.flush()
    with warnings.catch_warnings():
        # Python ≥ 3.12 warns of fork in a process with threads (numpy's BLAS pool, a progress
        # bar's monitor): the child takes no lock they could hold (imports done above), only
        # matplotlib's, and the parent redraws the share if the child does not finish.
        warnings.simplefilter("ignore", DeprecationWarning)
        pid = os.fork()
    if pid != 0:
        return pid
    code = 1
    try:
        for name, make in share:
            save_figure(make(), folder / name)
        code = 0
    except BaseException:  # noqa: BLE001 - the parent redraws this share and reports the error
        pass
    finally:
        os._exit(code)  # no atexit handlers, no flush of the parent's buffers
    return pid  # pragma: no cover - os._exit does not return


def _wait(pid: int, timeout: float) -> bool:
    """Wait up to ``timeout`` s for child ``pid``; return whether it exited with status 0."""
    deadline = time.monotonic() + timeout
    delay = 0.001
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            return os.waitstatus_to_exitcode(status) == 0
        if time.monotonic() > deadline:
            _kill(pid)
            return False
        time.sleep(delay)
        delay = min(2 * delay, 0.02)


def _kill(pid: int) -> None:
    """Kill child ``pid`` and reap it (no zombie is left)."""
    try:
        os.kill(pid, signal.SIGKILL)
    except ProcessLookupError:  # pragma: no cover - already gone
        pass
    try:
        os.waitpid(pid, 0)
    except ChildProcessError:  # pragma: no cover - already reaped
        pass


__all__ = ["CHILD_TIMEOUT_S", "PendingFigures", "can_fork", "save_figures", "start_figures"]
