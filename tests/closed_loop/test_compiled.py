"""The closed loop on the numba backend (compiled planar plant and loop) against numpy's.

The numpy backend integrates Pinocchio's RNEA/ABA and steps the numpy EKF; the numba backend the
closed-form planar dynamics (:mod:`overact_pin.kernels.planar_dynamics`) and the compiled
filter. Both are the same equations, rounded differently (~1e-16 per evaluation); on the
paper's run (the worst direction's ramp until 90 % of the way to the saturation sphere, as the
pipeline runs it) the runs stay within round-off: 1e-12 relative on the samples (measured
1.2e-14 rad on q, 2.7e-13 on q̇) and the same accepted and rejected integration steps. Driven on
to 3 s the arm reaches its workspace boundary (σ_min(J) = 2e-3) and the run turns chaotic:
round-off of either part alone (the numpy EKF with the compiled plant, or the reverse) grows
from 1e-14 at 2 s to 1e-2 rad at 3 s, so no bound below the trajectory's own sensitivity holds
there.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from overact_pin import Robot
from overact_pin.allocators import make_allocator
from overact_pin.closed_loop import ClosedLoopResult, simulate_closed_loop
from overact_pin.closed_loop.compiled import CompiledPlant, compiled_plant
from overact_pin.exceptions import SolverError
from overact_pin.maneuvers import ManeuverSuite
from overact_pin.open_loop import evaluate_open_loop
from overact_pin.pipeline.stages import ramp_duration
from overact_pin.references import Ramp

PAPER_PI = control.tf([6.56, 13.74], [1, 0])  # paper §5


@pytest.fixture(scope="module")
def worst_ramp(planar: Robot) -> tuple[Ramp, float]:
    """Paper Fig 12's reference: the EKF's worst direction, the pipeline's duration (1.07 s)."""
    suite = ManeuverSuite()
    ol = evaluate_open_loop(planar, "ekf", suite, backend="numpy")
    direction = ol.directions[ol.worst_direction]
    duration = ramp_duration(planar, suite, direction, slope=suite.speed,
                             radius=ol.saturation_radius)
    return Ramp(direction=tuple(direction), slope=suite.speed), duration


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(1.0, float(np.abs(b).max())))


def _agree(a: ClosedLoopResult, b: ClosedLoopResult, bound: float = 1e-12) -> None:
    for name in ("q", "qdot", "y", "ydot_d", "qdot_d", "tau"):
        assert _rel(getattr(a, name), getattr(b, name)) <= bound, name
    assert a.rhs_evaluations == b.rhs_evaluations  # the same accepted and rejected steps


@pytest.mark.parametrize("controller", [PAPER_PI, None], ids=["closed", "open"])
def test_paper_run_agrees_with_numpy(planar: Robot, worst_ramp: tuple[Ramp, float],
                                     controller: control.TransferFunction | None) -> None:
    """Paper Fig 12's run (EKF, the whole loop in one kernel), 20 % model error."""
    ramp, duration = worst_ramp
    runs = [simulate_closed_loop(planar, make_allocator("ekf", planar, backend=b), controller,
                                 ramp, duration, model_error=0.2, backend=b)
            for b in ("numpy", "numba")]
    _agree(runs[1], runs[0])
    assert runs[1].max_path_deviation == pytest.approx(runs[0].max_path_deviation, rel=1e-9)


def test_noise_delay_feedforward_and_limits_agree(planar: Robot) -> None:
    ramp = Ramp.from_angle(0.3, slope=1.0)
    kw = {"model_error": [0.1, -0.2, 0.3], "noise": (1e-4, 1e-3), "delay": 0.02, "rng": 5,
          "feedforward": True, "rate_limits": True}
    runs = [simulate_closed_loop(planar, make_allocator("ekf", planar, backend=b), PAPER_PI,
                                 ramp, 1.0, backend=b, **kw) for b in ("numpy", "numba")]
    _agree(runs[1], runs[0])


def test_joint_limit_end_stop_agrees(planar: Robot) -> None:
    q0 = np.array([6.1, 0.5, 0.5])  # joint 1 near its 2π stop, driven into it
    ramp = Ramp.from_angle(1.5, slope=1.0)
    runs = [simulate_closed_loop(planar, make_allocator("ekf", planar, backend=b), PAPER_PI,
                                 ramp, 1.0, q0=q0, backend=b) for b in ("numpy", "numba")]
    assert (np.abs(runs[0].q[:, 0] - planar.q_limits[0, 1]) < 1e-12).any()  # the stop acts
    _agree(runs[1], runs[0])


@pytest.mark.parametrize("name", ["pinv", "dls"])
def test_other_allocators_use_the_compiled_intervals(planar: Robot,
                                                     worst_ramp: tuple[Ramp, float],
                                                     name: str) -> None:
    runs = [simulate_closed_loop(planar, name, PAPER_PI, worst_ramp[0], worst_ramp[1],
                                 model_error=0.2, backend=b) for b in ("numpy", "numba")]
    _agree(runs[1], runs[0])


def test_the_fused_ekf_continues_as_if_stepped(planar: Robot,
                                              worst_ramp: tuple[Ramp, float]) -> None:
    a, b = (make_allocator("ekf", planar, backend=x) for x in ("numpy", "numba"))
    for alloc, backend in ((a, "numpy"), (b, "numba")):
        simulate_closed_loop(planar, alloc, PAPER_PI, worst_ramp[0], 0.5, backend=backend)
    ma, mb = a.monitor(), b.monitor()
    assert len(mb["kappa"]) == len(ma["kappa"]) == 50
    np.testing.assert_allclose(mb["kappa"], ma["kappa"], rtol=1e-12)
    np.testing.assert_allclose(mb["p_eig_max"], ma["p_eig_max"], rtol=1e-10)
    np.testing.assert_allclose(b.covariance, a.covariance, rtol=0,
                               atol=1e-12 * np.abs(a.covariance).max())
    q = np.full(3, 0.4)  # and steps on from there
    np.testing.assert_allclose(b.step(q, np.array([0.1, 0.0])), a.step(q, np.array([0.1, 0.0])),
                               rtol=1e-10)


def test_only_planar_arms_get_the_compiled_plant(planar: Robot, panda: Robot) -> None:
    assert isinstance(compiled_plant(planar, planar, 100.0, rtol=1e-4, atol=1e-7),
                      CompiledPlant)
    assert compiled_plant(panda, panda, 100.0, rtol=1e-4, atol=1e-7) is None
    ramp = Ramp(direction=(0.0, 0.6, 0.8), slope=0.2)  # the Panda on numba: Pinocchio's plant
    runs = [simulate_closed_loop(panda, "ekf", PAPER_PI, ramp, 0.2, backend=b)
            for b in ("numpy", "numba")]
    _agree(runs[1], runs[0])


def test_a_diverging_interval_raises(planar: Robot) -> None:
    plant = compiled_plant(planar, planar, 100.0, rtol=1e-4, atol=1e-7)
    assert plant is not None
    zero = np.zeros(3)
    with pytest.raises(SolverError, match="compiled RK45 integration diverged"):
        plant.interval(zero, np.array([np.inf, 0.0, 0.0]), 0.0, 0.01, zero, zero, zero, False)
