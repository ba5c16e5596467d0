"""The cold start of ``reproduce`` (issue 16 item 4): what a first run compiles, the next loads.

- The closed-loop stage runs the numpy reference loop whatever the backend
  (:data:`overact_pin.pipeline.stages.CLOSED_LOOP_BACKEND`): none of the compiled closed loop's
  kernels is compiled for its two short ramps.
- A ``reproduce`` in a fresh process with an empty ``NUMBA_CACHE_DIR`` compiles the manoeuvre
  kernel and its callees only and fills the cache; a second process compiles nothing (slow,
  through ``benchmarks/bench_cold_start.py``'s own measurement, so that the benchmark's figures
  are those of this behaviour).
- With two workers, a cold run compiles the design stage's kernels in a background process
  (:mod:`overact_pin.pipeline.warmup`) that never outlives the run, and gets the same design.
"""

from __future__ import annotations

import importlib.util
import json
import os
from pathlib import Path

import numpy as np
import pytest

from overact_pin import Ramp, Robot, make_allocator, simulate_closed_loop
from overact_pin.allocators import EKFParams
from overact_pin.closed_loop import simulate
from overact_pin.exceptions import UnknownName
from overact_pin.maneuvers import ManeuverSuite
from overact_pin.open_loop import evaluate_open_loop
from overact_pin.pipeline import stages, warmup
from overact_pin.pipeline.schema import ClosedLoopConfig

ROOT = Path(__file__).resolve().parents[1]
#: The compiled closed loop's kernels (and the compiled single EKF step): not on reproduce's path.
CLOSED_LOOP_KERNELS = (
    "overact_pin.kernels.closed_loop.planar_ekf_loop",
    "overact_pin.kernels.dopri5.dopri5_planar_interval",
    "overact_pin.kernels.planar_dynamics.rhs_into",
    "overact_pin.kernels.planar_dynamics.planar_rnea",
    "overact_pin.kernels.planar_dynamics.planar_forward",
    "overact_pin.kernels.ekf.ekf_step",
)


def _bench():
    spec = importlib.util.spec_from_file_location("bench_cold_start",
                                                  ROOT / "benchmarks" / "bench_cold_start.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_closed_loop_stage_runs_the_numpy_loop_under_the_numba_backend(monkeypatch):
    monkeypatch.setenv("OVERACT_PIN_BACKEND", "numba")

    def refuse(*args, **kwargs):
        raise AssertionError("the closed-loop stage built the compiled plant")

    monkeypatch.setattr(simulate, "compiled_plant", refuse)
    robot = Robot.planar_3r()
    suite = ManeuverSuite(n_directions=4)
    params = EKFParams()
    ol = evaluate_open_loop(robot, params, suite, backend="numpy")
    cc = ClosedLoopConfig()
    run = stages.ramp_run(robot, cc, suite, allocator="ekf", params=params, open_loop=ol,
                          controller=None)
    assert stages.CLOSED_LOOP_BACKEND == "numpy"
    # the same run as the numpy backend's, bit for bit
    direction = ol.directions[ol.worst_direction]
    duration = stages.ramp_duration(robot, suite, direction, slope=suite.speed,
                                    radius=ol.saturation_radius)
    ref = simulate_closed_loop(
        robot, make_allocator("ekf", robot, ts=suite.ts, params=params, backend="numpy"), None,
        Ramp(tuple(direction), slope=suite.speed, origin=None), duration, kw=cc.kw,
        model_error=cc.model_error, integrator=cc.integrator,
        q0=suite.initial_configuration(robot), backend="numpy")
    assert run.q.shape[0] > 50  # a real ramp, not an empty run
    np.testing.assert_array_equal(run.q, ref.q)
    np.testing.assert_array_equal(run.qdot_d, ref.qdot_d)


def test_compile_times_charge_numba_helpers_to_the_package_function():
    bench = _bench()
    events = [
        (1, True, "overact_pin.kernels.a", 10.0),
        (1, True, "numba.np.helper", 11.0),  # compiled for a: charged to a
        (1, True, "overact_pin.kernels.b", 11.5),
        (1, False, "overact_pin.kernels.b", 12.5),
        (1, False, "numba.np.helper", 13.0),
        (2, True, "overact_pin.kernels.c", 0.0),  # another thread, its own clock
        (1, False, "overact_pin.kernels.a", 16.0),
        (2, False, "overact_pin.kernels.c", 2.0),
        (1, True, "numba.np.other", 20.0),  # outside any package function: total only
        (1, False, "numba.np.other", 20.5),
    ]
    total, own = bench.compile_times(events)
    assert total == pytest.approx(6.0 + 2.0 + 0.5)
    assert own == pytest.approx({"overact_pin.kernels.a": 5.0, "overact_pin.kernels.b": 1.0,
                                 "overact_pin.kernels.c": 2.0})


def test_compile_times_refuse_events_that_do_not_nest():
    bench = _bench()
    with pytest.raises(ValueError, match="not nested"):
        bench.compile_times([(1, True, "a", 0.0), (1, True, "b", 1.0), (1, False, "a", 2.0)])


@pytest.mark.slow
def test_a_cold_reproduce_compiles_the_manoeuvre_kernel_only_and_the_next_loads_it(tmp_path):
    bench = _bench()
    cache = tmp_path / "numba_cache"
    cold = bench.run_once(cache, tmp_path / "cold", workers=1, fast=True)
    compiled = set(cold["kernels"])
    assert "overact_pin.kernels.maneuver.maneuver_rows" in compiled
    assert not compiled & set(CLOSED_LOOP_KERNELS)
    assert "overact_pin.kernels.planar.planar_kinematics" not in compiled  # planar_row checks
    assert cold["compile_cpu_s"] > 0.5
    assert cold["budget"]["generations"] == 3  # --fast
    assert list(cache.rglob("*maneuver_rows*.nbi"))  # numba's index of the cached kernel
    warm = bench.run_once(cache, tmp_path / "warm", workers=1, fast=True)
    assert warm["kernels"] == {} and warm["compile_cpu_s"] == 0.0


def test_no_warmup_with_one_worker_the_numpy_backend_or_a_warm_cache(monkeypatch, tmp_path):
    monkeypatch.setenv("OVERACT_PIN_BACKEND", "numba")
    with warmup.background_warmup(("design",), workers=1) as warm:
        assert warm.started == () and not warm.wait("design")
    done = tmp_path / "marker"
    done.write_text("compiled\n")
    monkeypatch.setattr(warmup, "marker", lambda task: done)
    with warmup.background_warmup(("design",), workers=2) as warm:
        assert warm.started == ()
    monkeypatch.setenv("OVERACT_PIN_BACKEND", "numpy")
    monkeypatch.setattr(warmup, "marker", lambda task: tmp_path / "missing")
    with warmup.background_warmup(("design",), workers=2) as warm:
        assert warm.started == ()


def test_warmup_marker_names_the_task_and_refuses_unknown_ones():
    path = warmup.marker("design")
    assert path.name.startswith("overact_pin_warmup_design_") and path == warmup.marker("design")
    with pytest.raises(UnknownName, match="'tune'"):
        warmup.marker("tune")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_an_interrupted_run_leaves_no_warmup_process(monkeypatch, tmp_path):
    monkeypatch.setenv("OVERACT_PIN_BACKEND", "numba")
    monkeypatch.setattr(warmup, "marker", lambda task: tmp_path / "marker")  # a cold cache
    pids = {}
    with pytest.raises(KeyboardInterrupt):
        with warmup.background_warmup(("design",), workers=2) as warm:
            pids = warm.pids
            assert set(pids) == {"design"} and _alive(pids["design"])
            raise KeyboardInterrupt
    assert not _alive(pids["design"])  # ended and reaped
    assert not (tmp_path / "marker").exists()


def test_a_late_warmup_is_ended_and_the_stage_compiles_itself(monkeypatch, tmp_path):
    monkeypatch.setenv("OVERACT_PIN_BACKEND", "numba")
    monkeypatch.setattr(warmup, "marker", lambda task: tmp_path / "marker")
    with warmup.background_warmup(("design",), workers=2) as warm:
        assert warm.wait("design", timeout=0.01) is False
        assert not _alive(warm.pids["design"])


@pytest.mark.slow
def test_a_cold_run_with_two_workers_compiles_the_design_kernels_in_the_background(tmp_path):
    bench = _bench()
    cache = tmp_path / "numba_cache"
    cold = bench.run_once(cache, tmp_path / "cold", workers=2, fast=True)
    assert "overact_pin.kernels.maneuver.maneuver_rows" in cold["kernels"]
    assert not [k for k in cold["kernels"] if k.startswith("overact_pin.structured.")]
    assert list(cache.rglob("overact_pin_warmup_design_*"))  # the background process's marker
    assert list(cache.rglob("*siso.candidates*.nbi"))
    warm = bench.run_once(cache, tmp_path / "warm", workers=2, fast=True)
    assert warm["kernels"] == {}
    # the same design whichever process compiled its kernels
    cold_json = json.loads((tmp_path / "cold" / "results.json").read_text(encoding="utf-8"))
    warm_json = json.loads((tmp_path / "warm" / "results.json").read_text(encoding="utf-8"))
    assert cold_json["design"] == warm_json["design"]
