"""Rows split over threads: every row once, any split the same numbers, bad worker counts."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from overact_pin import Robot
from overact_pin.exceptions import InvalidInput
from overact_pin.kernels.threads import chunk_bounds, run_in_threads, thread_count


@pytest.mark.parametrize(("rows", "chunks"), [(1, 4), (7, 3), (100, 16), (16, 16), (5, 1)])
def test_chunks_cover_every_row_once(rows: int, chunks: int) -> None:
    bounds = chunk_bounds(rows, chunks)
    assert bounds[0][0] == 0 and bounds[-1][1] == rows
    assert all(a[1] == b[0] for a, b in zip(bounds, bounds[1:], strict=False))
    assert len(bounds) == min(rows, chunks) and all(b > a for a, b in bounds)


def test_threads_run_every_chunk_and_use_several_threads() -> None:
    seen: set[int] = set()
    out = np.zeros(1000)

    def work(bounds: tuple[int, int]) -> None:
        seen.add(threading.get_ident())
        out[bounds[0]:bounds[1]] += 1.0
        time.sleep(0.005)  # long enough that the second thread takes chunks too

    run_in_threads(work, 1000, 2)
    np.testing.assert_array_equal(out, 1.0)
    assert len(seen) == 2 and threading.get_ident() not in seen


def test_the_manoeuvre_kernel_does_not_depend_on_the_split(planar: Robot) -> None:
    from overact_pin.allocators import EKFParams
    from overact_pin.kernels.maneuver import planar_maneuvers
    from overact_pin.maneuvers import ManeuverSuite

    suite = ManeuverSuite(n_directions=12, t_max=1.0)
    dirs = suite.directions(2)
    rows = [EKFParams()] * len(dirs)
    one = planar_maneuvers(planar, rows, dirs, suite, workers=1)
    two = planar_maneuvers(planar, rows, dirs, suite, workers=2)
    for a, b in zip(one, two, strict=True):
        np.testing.assert_array_equal(a, b)


def test_an_exception_propagates() -> None:
    def fail(bounds: tuple[int, int]) -> None:
        raise RuntimeError(f"rows {bounds}")

    with pytest.raises(RuntimeError, match="rows"):
        run_in_threads(fail, 10, 2)


@pytest.mark.parametrize("workers", [0, -1, 1.5, True, "2"])
def test_bad_worker_counts_are_refused(workers: object) -> None:
    with pytest.raises(InvalidInput, match="expected an integer >= 1"):
        run_in_threads(lambda b: None, 3, workers)  # type: ignore[arg-type]
    with pytest.raises(InvalidInput, match="expected an integer >= 1"):
        thread_count(workers)  # type: ignore[arg-type]


def test_thread_count_defaults_to_numbas() -> None:
    import numba

    assert thread_count(None) == numba.get_num_threads()
    assert thread_count(3) == 3
