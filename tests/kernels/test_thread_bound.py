"""The run's ``workers`` bound every compiled kernel's threads, and pick threads or processes.

Issue 16: the manoeuvre batch runs "parallel over rows, threads bounded by ``workers``". The
planar arm's EKF runs as one compiled kernel on ``workers`` threads; every other robot or
allocator runs a Python driver over the allocator's compiled batch step, whose threads follow
the enclosing :func:`overact_pin.kernels.threads.threads_scope`, and whose generation the tuner
spreads over ``workers`` processes (the driver alone would hold one core).
"""

from __future__ import annotations

import numpy as np
import pytest

import overact_pin.kernels.ekf as kernel_ekf
from overact_pin import Robot
from overact_pin.allocators import EKFParams
from overact_pin.exceptions import InvalidInput
from overact_pin.kernels.threads import thread_count, threads_scope
from overact_pin.maneuvers import ManeuverSuite
from overact_pin.open_loop import evaluate_batch
from overact_pin.open_loop.evaluate import uses_maneuver_kernel
from overact_pin.tuning import tune_allocator
from overact_pin.tuning.evaluators import PoolEvaluator, SerialEvaluator, make_evaluator
from overact_pin.tuning.parameters import space_for

SUITE = ManeuverSuite(n_directions=4)


@pytest.fixture(scope="module")
def cmg() -> Robot:
    return Robot.cmg_pyramid()


def test_scopes_nest_and_restore() -> None:
    outer = thread_count(None)
    with threads_scope(1):
        assert thread_count(None) == 1
        with threads_scope(3):
            assert thread_count(None) == 3
            assert thread_count(2) == 2  # an explicit count wins
        with threads_scope(None):  # leaves the bound as it is
            assert thread_count(None) == 1
        assert thread_count(None) == 1
    assert thread_count(None) == outer


@pytest.mark.parametrize("workers", [0, -1, 1.5, True, "2"])
def test_bad_scope_is_refused(workers: object) -> None:
    with pytest.raises(InvalidInput, match=r"workers = .*expected an integer >= 1"):
        with threads_scope(workers):  # type: ignore[arg-type]
            pass


def _record_ekf_threads(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    seen: list[int] = []
    run = kernel_ekf.run_in_threads

    def recording(fn, rows, workers):  # type: ignore[no-untyped-def]
        seen.append(workers)
        return run(fn, rows, workers)

    monkeypatch.setattr(kernel_ekf, "run_in_threads", recording)
    return seen


def _rows_for_two_threads() -> int:
    return 2 * kernel_ekf.THREAD_MIN_ROWS  # enough rows that the batch would take 2 threads


@pytest.mark.skipif(thread_count(None) < 2, reason="numba has a single thread on this machine")
def test_batch_evaluation_of_a_general_robot_runs_on_the_threads_asked_for(
        cmg: Robot, monkeypatch: pytest.MonkeyPatch) -> None:
    seen = _record_ekf_threads(monkeypatch)
    params = [EKFParams()] * (_rows_for_two_threads() // SUITE.directions(cmg.m).shape[0] + 1)
    one = evaluate_batch(cmg, params, SUITE, backend="numba", workers=1)
    assert seen and max(seen) == 1  # was numba's thread count (every core) before
    seen.clear()
    two = evaluate_batch(cmg, params, SUITE, backend="numba", workers=2)
    assert max(seen) == 2
    np.testing.assert_array_equal(one.criteria, two.criteria)  # the split changes no number


@pytest.mark.skipif(thread_count(None) < 2, reason="numba has a single thread on this machine")
def test_one_worker_tuning_of_a_general_robot_starts_no_second_thread(
        cmg: Robot, monkeypatch: pytest.MonkeyPatch) -> None:
    seen = _record_ekf_threads(monkeypatch)
    population = _rows_for_two_threads() // SUITE.directions(cmg.m).shape[0] + 2
    tune_allocator(cmg, SUITE, generations=1, population=population, rng=0, workers=1,
                   backend="numba")
    assert seen and max(seen) == 1


def test_the_kernel_predicate(planar: Robot, cmg: Robot) -> None:
    assert uses_maneuver_kernel(planar, SUITE, backend="numba")
    assert not uses_maneuver_kernel(planar, SUITE, backend="numpy")
    assert not uses_maneuver_kernel(planar, SUITE, allocator="dls", backend="numba")
    assert not uses_maneuver_kernel(cmg, SUITE, backend="numba")


@pytest.mark.parametrize(("robot", "allocator", "backend", "workers", "kind"), [
    ("planar", "ekf", "numba", 2, SerialEvaluator),  # the one kernel, on 2 threads
    ("planar", "ekf", "numba", 1, SerialEvaluator),
    ("planar", "ekf", "numpy", 2, PoolEvaluator),
    ("planar", "dls", "numba", 2, PoolEvaluator),  # a Python driver: processes
    ("cmg", "ekf", "numba", 2, PoolEvaluator),
    ("cmg", "ekf", "numba", 1, SerialEvaluator),
])
def test_threads_or_processes(request: pytest.FixtureRequest, robot: str, allocator: str,
                              backend: str, workers: int, kind: type) -> None:
    r = request.getfixturevalue(robot)
    space = space_for(r, allocator)
    ev = make_evaluator(r, SUITE, space, workers=workers, backend=backend)
    try:
        assert type(ev) is kind
        assert ev.backend == backend  # the run's backend, in this process or the workers
        if kind is SerialEvaluator:
            assert ev.workers == workers
    finally:
        ev.close()


def test_worker_processes_run_the_compiled_backend_and_change_no_number(cmg: Robot) -> None:
    kw = {"generations": 2, "population": 4, "rng": 3, "backend": "numba"}
    serial = tune_allocator(cmg, SUITE, workers=1, **kw)
    pooled = tune_allocator(cmg, SUITE, workers=2, **kw)
    np.testing.assert_array_equal(pooled.individuals.criteria, serial.individuals.criteria)
    np.testing.assert_array_equal(pooled.individuals.genes, serial.individuals.genes)



@pytest.mark.skipif(thread_count(None) < 2, reason="numba has a single thread on this machine")
@pytest.mark.parametrize("robot", ["planar_3r", "cmg_pyramid"])
@pytest.mark.filterwarnings("ignore::overact_pin.exceptions.RunWarning")  # a tiny budget
def test_reproduce_bounds_the_threads_of_every_stage(robot: str) -> None:
    """A kernel called anywhere in the run without ``workers`` gets the run's bound."""
    from overact_pin.pipeline import GAConfig, ReproduceConfig, SuiteConfig, reproduce
    from overact_pin.robot_spec import RobotSpec

    bounds: dict[str, set[int]] = {}

    def progress(stage: str, info: dict) -> None:  # type: ignore[type-arg]
        bounds.setdefault(stage, set()).add(thread_count(None))

    cfg = ReproduceConfig(robot=RobotSpec(builtin=robot), suite=SuiteConfig(n_directions=8),
                          ga=GAConfig(generations=1, population=4))
    reproduce(cfg, None, workers=1, progress=progress)
    assert {"tuning", "open_loop", "design"} <= set(bounds)
    assert set().union(*bounds.values()) == {1}, bounds
