"""Hygiene of the package's worker processes: the ``__main__`` guard check and a parent watchdog.

With the ``spawn`` and ``forkserver`` start methods every worker (and the fork server) imports
the user's script again, as ``__mp_main__``, before it runs anything. A script that starts a
parallel run at its top level, without ``if __name__ == "__main__":``, therefore starts it again
in every child, which fails during its bootstrapping. :func:`check_main_guard` refuses such a
call with one clear error: in the parent, before any process starts, when the caller's line of
the script is not under the guard; in a child, when the call comes from the re-import.

:func:`watch_parent` runs in each worker (from the pool's initializer) and ends the worker when
the process that created it dies, so a ``kill -9`` of a run leaves no worker behind.
"""

from __future__ import annotations

import ast
import inspect
import multiprocessing
import multiprocessing.connection
import os
import sys
import threading
from pathlib import Path
from types import FrameType

from .exceptions import InvalidInput

#: Start methods whose children import the main script again.
REIMPORTING = ("spawn", "forkserver")


def pool_context(method: str | None = None) -> multiprocessing.context.BaseContext:
    """Return the multiprocessing context of a pool: ``method``, else forkserver, else spawn.

    Example
    -------
    >>> pool_context("spawn").get_start_method()
    'spawn'
    """
    if method is None:
        methods = multiprocessing.get_all_start_methods()
        method = "forkserver" if "forkserver" in methods else "spawn"
    return multiprocessing.get_context(method)


def _module_frames() -> list[FrameType]:
    """Return the frames of the call stack that run a module's top-level code, innermost first."""
    frames = []
    frame = inspect.currentframe()
    while frame is not None:
        if frame.f_code.co_name == "<module>":
            frames.append(frame)
        frame = frame.f_back
    return frames


def _is_main_test(test: ast.expr) -> bool:
    """Tell whether ``test`` is ``__name__ == "__main__"`` (either side)."""
    if not (isinstance(test, ast.Compare) and len(test.ops) == 1
            and isinstance(test.ops[0], ast.Eq)):
        return False
    sides = (test.left, test.comparators[0])
    names = [s for s in sides if isinstance(s, ast.Name) and s.id == "__name__"]
    consts = [s for s in sides if isinstance(s, ast.Constant) and s.value == "__main__"]
    return len(names) == 1 and len(consts) == 1


def unguarded_line(path: str | os.PathLike[str], line: int) -> bool:
    r"""Tell whether line ``line`` of script ``path`` is outside ``if __name__ == "__main__":``.

    The top-level statement holding the line is looked up; it is guarded when it is that ``if``
    and the line lies in its body. A file that cannot be read or parsed counts as guarded.

    Example
    -------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "s.py"
    >>> _ = p.write_text('run()\nif __name__ == "__main__":\n    run()\n')
    >>> unguarded_line(p, 1), unguarded_line(p, 3)
    (True, False)
    """
    try:
        tree = ast.parse(Path(path).read_text(encoding="utf-8"))
    except (OSError, SyntaxError, ValueError, UnicodeDecodeError):
        return False
    for stmt in tree.body:
        end = stmt.end_lineno if stmt.end_lineno is not None else stmt.lineno
        if not stmt.lineno <= line <= end:
            continue
        if isinstance(stmt, ast.If) and _is_main_test(stmt.test):
            body_end = stmt.body[-1].end_lineno or stmt.body[-1].lineno
            return not stmt.body[0].lineno <= line <= body_end
        return True
    return False


def _message(caller: str, workers: int, method: str, where: str) -> str:
    return (f"{caller}(workers={workers}) was called {where}; with the start method "
            f"{method!r} every worker process imports your script again and would run it "
            "again: put the call under 'if __name__ == \"__main__\":' (or use workers=1)")


def check_main_guard(caller: str, workers: int, method: str) -> None:
    """Refuse a parallel call that the workers' re-import of the main script would repeat.

    Parameters
    ----------
    caller
        Name of the public function, for the message (e.g. ``"tune_allocator"``).
    workers
        Worker processes asked for; nothing is checked for ``workers <= 1``.
    method
        The pool's start method; nothing is checked for ``fork``.

    Raises
    ------
    InvalidInput
        The call runs at the top level of a script without the ``__main__`` guard (in the
        parent), or during a worker's re-import of the script (in a child).

    Example
    -------
    >>> check_main_guard("tune_allocator", 1, "spawn")  # one process: nothing to check
    """
    if workers <= 1 or method not in REIMPORTING:
        return
    frames = _module_frames()
    for frame in frames:
        if frame.f_globals.get("__name__") == "__mp_main__":
            raise InvalidInput(_message(caller, workers, method,
                                        "while a worker process was importing your script"),
                               name="workers", value=workers)
    main = sys.modules.get("__main__")
    spec_name = getattr(getattr(main, "__spec__", None), "name", None) or ""
    if main is None or spec_name == "__main__" or spec_name.endswith(".__main__"):
        return  # embedded, or a package's __main__ run with -m: children do not re-import it
    main_file = getattr(main, "__file__", None)
    for frame in frames:
        if frame.f_globals is main.__dict__ and main_file is not None:
            line = frame.f_lineno
            if unguarded_line(main_file, line):
                raise InvalidInput(
                    _message(caller, workers, method,
                             f"at the top level of the script {main_file!r} (line {line})"),
                    name="workers", value=workers)


def watch_parent() -> None:
    """In a worker process: end it (exit code 1) as soon as its parent process is gone.

    A daemon thread waits on the parent's sentinel (:func:`multiprocessing.parent_process`),
    which becomes ready when the parent exits or is killed; outside a multiprocessing child
    nothing happens. Called from a pool's initializer.

    Example
    -------
    >>> watch_parent()  # the main process has no parent to watch
    """
    parent = multiprocessing.parent_process()
    if parent is None:
        return

    def wait() -> None:
        multiprocessing.connection.wait([parent.sentinel])
        os._exit(1)

    threading.Thread(target=wait, name="overact-parent-watchdog", daemon=True).start()


__all__ = ["REIMPORTING", "check_main_guard", "pool_context", "unguarded_line", "watch_parent"]
