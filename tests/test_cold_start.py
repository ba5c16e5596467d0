"""The cold start of ``reproduce`` (issue 16 item 4): what a first run compiles, the next loads.

- The closed-loop stage runs the numpy reference loop whatever the backend
  (:data:`overact_pin.pipeline.stages.CLOSED_LOOP_BACKEND`): none of the compiled closed loop's
  kernels is compiled for its two short ramps.
- A ``reproduce`` in a fresh process with an empty ``NUMBA_CACHE_DIR`` compiles the manoeuvre
  kernel and its callees only and fills the cache; a second process compiles nothing (slow,
  through ``benchmarks/bench_cold_start.py``'s own measurement, so that the benchmark's figures
  are those of this behaviour).
- The design stage runs on numpy too (:data:`overact_pin.pipeline.stages.DESIGN_BACKEND`):
  none of the structured tuner's compiled kernels is compiled for its one ``synthesize_pi``,
  which gives the numba engine's design bit for bit.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from overact_pin import Ramp, Robot, hinf, make_allocator, simulate_closed_loop
from overact_pin.allocators import EKFParams
from overact_pin.closed_loop import simulate
from overact_pin.exceptions import UnknownName
from overact_pin.kernels.backend import backend_scope, default_backend
from overact_pin.maneuvers import ManeuverSuite
from overact_pin.open_loop import evaluate_open_loop
from overact_pin.pipeline import stages
from overact_pin.pipeline.schema import ClosedLoopConfig, DesignConfig
from scripts import load_script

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
    return load_script("benchmarks/bench_cold_start.py")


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
    assert not [k for k in compiled if k.startswith("overact_pin.structured.")]  # numpy design
    assert cold["compile_cpu_s"] > 0.5
    assert cold["budget"]["generations"] == 3  # --fast
    assert list(cache.rglob("*maneuver_rows*.nbi"))  # numba's index of the cached kernel
    warm = bench.run_once(cache, tmp_path / "warm", workers=1, fast=True)
    assert warm["kernels"] == {} and warm["compile_cpu_s"] == 0.0


def test_backend_scope_sets_the_default_inside_its_block_only(monkeypatch):
    monkeypatch.setenv("OVERACT_PIN_BACKEND", "numba")
    with backend_scope("numpy") as inside:
        assert inside == "numpy" and default_backend() == "numpy"
        with backend_scope("numba"):
            assert default_backend() == "numba"
        assert default_backend() == "numpy"
    assert default_backend() == "numba"
    with pytest.raises(UnknownName, match="'fortran'"), backend_scope("fortran"):
        pass  # pragma: no cover
    assert default_backend() == "numba"


class _Box:
    """The attributes of an identification the design stage reads."""

    t1_bounds = (8.0, 12.0)
    t2_bounds = (8.0, 12.0)
    c_max = 0.66
    worst_cross_peak = 0.7


def test_design_stage_runs_on_numpy_under_the_numba_backend(monkeypatch):
    monkeypatch.setenv("OVERACT_PIN_BACKEND", "numba")
    seen = []

    def record(*args, **kwargs):
        seen.append(default_backend())
        return "design"

    monkeypatch.setattr(stages, "synthesize_pi", record)
    assert stages.design(DesignConfig(), _Box()) == "design"
    assert stages.DESIGN_BACKEND == "numpy" and seen == ["numpy"]
    assert default_backend() == "numba"  # the scope ends with the stage


def test_the_numpy_design_is_the_numba_engines_bit_for_bit():
    designs = []
    for backend in ("numba", "numpy"):
        with backend_scope(backend):
            designs.append(hinf.synthesize_pi((8.0, 12.0), (8.0, 12.0), 0.66, grid=(2, 2),
                                              n_freq=400))
    numba_design, numpy_design = designs
    assert numba_design.kp == numpy_design.kp and numba_design.ki == numpy_design.ki
    assert numba_design.gamma_perf == numpy_design.gamma_perf
    assert numba_design.gamma_coupling == numpy_design.gamma_coupling
