"""Rows of a compiled batch kernel split over Python threads (the kernels release the GIL).

The batch kernels (the manoeuvre batch, the EKF and classical batches) are compiled with
``nogil=True`` and take a row range ``[r0, r1)``; :func:`run_in_threads` cuts the rows into
chunks and runs them on at most ``workers`` threads. This replaces numba's ``parallel=True``
(``prange``), whose parallel lowering multiplied the compile time of a kernel (the cold start
of issue 16) for no speed the threads do not also give: every row is independent, so a row's
numbers do not depend on the split, bit for bit.

Rows of a manoeuvre batch end at very different steps (saturation, failure), so the rows are
cut into :data:`CHUNKS_PER_WORKER` chunks per thread and handed out as threads free up.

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

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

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


def thread_count(workers: int | None) -> int:
    """Return ``workers``, or numba's thread count (``numba.get_num_threads()``) for ``None``.

    :func:`overact_pin.kernels.backend.set_workers` sets the latter for the calling thread.

    Raises
    ------
    InvalidInput
        ``workers`` is not ``None`` or an integer ≥ 1.
    """
    if workers is None:
        import numba

        return int(numba.get_num_threads())
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidInput(f"workers = {workers!r}, expected an integer >= 1",
                           name="workers", value=workers)
    return workers


def run_in_threads(fn: Callable[[tuple[int, int]], None], rows: int, workers: int) -> None:
    """Call ``fn((r0, r1))`` over chunks covering ``range(rows)``, on ≤ ``workers`` threads.

    ``workers = 1`` (or a single chunk) runs in the calling thread. Exceptions propagate.

    Raises
    ------
    InvalidInput
        ``workers`` is not an integer ≥ 1.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidInput(f"workers = {workers!r}, expected an integer >= 1",
                           name="workers", value=workers)
    if rows <= 0:
        return
    if workers == 1:
        fn((0, rows))
        return
    bounds = chunk_bounds(rows, workers * CHUNKS_PER_WORKER)
    with ThreadPoolExecutor(max_workers=min(workers, len(bounds))) as pool:
        for future in [pool.submit(fn, b) for b in bounds]:
            future.result()


__all__ = ["CHUNKS_PER_WORKER", "chunk_bounds", "run_in_threads", "thread_count"]
