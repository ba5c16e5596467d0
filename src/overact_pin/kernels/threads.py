"""Rows of a compiled batch kernel split over Python threads (the kernels release the GIL).

The batch kernels (the manoeuvre batch, the EKF and classical batches) are compiled with
``nogil=True`` and take a row range ``[r0, r1)``; :func:`run_in_threads` cuts the rows into
chunks and runs them on at most ``workers`` threads. This replaces numba's ``parallel=True``
(``prange``), whose parallel lowering multiplied the compile time of a kernel (the cold start
of issue 16) for no speed the threads do not also give: every row is independent, so a row's
numbers do not depend on the split, bit for bit.

Rows of a manoeuvre batch end at very different steps (saturation, failure), so the rows are
cut into :data:`CHUNKS_PER_WORKER` chunks per thread and handed out as threads free up.

A kernel called without ``workers`` uses :func:`thread_count`'s default: the innermost
:func:`threads_scope` of the calling thread (the tuning and the pipeline open one with their
``workers``, so a run asked for one worker never starts a second thread), else numba's thread
count.

Example
-------
>>> import numpy as np
>>> out = np.zeros(10)
>>> def square(bounds):
...     r0, r1 = bounds
...     out[r0:r1] = np.arange(r0, r1) ** 2
>>> run_in_threads(square, 10, workers=2)
>>> out.tolist()[:4]
[0.0, 1.0, 4.0, 9.0]
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from contextvars import ContextVar

from ..exceptions import InvalidInput

#: Chunks per thread: small enough to balance rows of unequal length, large enough that the
#: Python call per chunk (≈ 10 µs) stays negligible.
CHUNKS_PER_WORKER = 8


def chunk_bounds(rows: int, chunks: int) -> list[tuple[int, int]]:
    """Split ``range(rows)`` into at most ``chunks`` contiguous, non-empty ranges.

    Example
    -------
    >>> chunk_bounds(7, 3)
    [(0, 3), (3, 5), (5, 7)]
    """
    chunks = max(1, min(chunks, rows))
    size, extra = divmod(rows, chunks)
    out, start = [], 0
    for c in range(chunks):
        stop = start + size + (1 if c < extra else 0)
        out.append((start, stop))
        start = stop
    return [b for b in out if b[1] > b[0]]


#: The thread bound of the innermost :func:`threads_scope` (``None``: none open).
_SCOPE: ContextVar[int | None] = ContextVar("overact_pin_kernel_threads", default=None)


def _checked(workers: int) -> int:
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidInput(f"workers = {workers!r}, expected an integer >= 1",
                           name="workers", value=workers)
    return workers


def thread_count(workers: int | None) -> int:
    """Return ``workers``, or for ``None`` the default thread bound of the calling thread.

    The default is the innermost :func:`threads_scope`'s bound, else numba's thread count
    (``numba.get_num_threads()``).

    :func:`overact_pin.kernels.backend.set_workers` sets the latter for the calling thread.

    Raises
    ------
    InvalidInput
        ``workers`` is not ``None`` or an integer ≥ 1.
    """
    if workers is not None:
        return _checked(workers)
    scoped = _SCOPE.get()
    if scoped is not None:
        return scoped
    import numba

    return int(numba.get_num_threads())


@contextmanager
def threads_scope(workers: int | None) -> Iterator[int | None]:
    """Bound the threads of the kernels called in the block without ``workers`` (this thread).

    ``None`` leaves the current bound as it is. Nested scopes restore the outer bound.

    Example
    -------
    >>> with threads_scope(1):
    ...     thread_count(None)
    1
    >>> with threads_scope(3), threads_scope(None):
    ...     thread_count(None)
    3

    Raises
    ------
    InvalidInput
        ``workers`` is not ``None`` or an integer ≥ 1.
    """
    if workers is None:
        yield _SCOPE.get()
        return
    token = _SCOPE.set(_checked(workers))
    try:
        yield workers
    finally:
        _SCOPE.reset(token)


def run_in_threads(fn: Callable[[tuple[int, int]], None], rows: int, workers: int) -> None:
    """Call ``fn((r0, r1))`` over chunks covering ``range(rows)``, on ≤ ``workers`` threads.

    ``workers = 1`` (or a single chunk) runs in the calling thread. Exceptions propagate.

    Raises
    ------
    InvalidInput
        ``workers`` is not an integer ≥ 1.
    """
    _checked(workers)
    if rows <= 0:
        return
    if workers == 1:
        fn((0, rows))
        return
    bounds = chunk_bounds(rows, workers * CHUNKS_PER_WORKER)
    with ThreadPoolExecutor(max_workers=min(workers, len(bounds))) as pool:
        for future in [pool.submit(fn, b) for b in bounds]:
            future.result()


__all__ = ["CHUNKS_PER_WORKER", "chunk_bounds", "run_in_threads", "thread_count",
           "threads_scope"]
