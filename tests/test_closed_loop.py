"""Closed-loop simulation on the rigid-body dynamics (paper §5, Fig 12; spec §1, §7)."""

from __future__ import annotations

import math
from pathlib import Path

import control
import matplotlib
import numpy as np
import pytest

from overact_pin import Robot
from overact_pin.allocators import make_allocator
from overact_pin.closed_loop import ClosedLoopResult, MeasurementNoise, simulate_closed_loop
from overact_pin.closed_loop.plant import RigidBody, integrate
from overact_pin.exceptions import CheckpointError, InvalidInput, SolverError, UnknownName
from overact_pin.maneuvers import PAPER_Q0, ManeuverSuite
from overact_pin.open_loop import evaluate_open_loop
from overact_pin.references import Ramp, Step, Trajectory

matplotlib.use("Agg")

TS = 0.01  # paper §3.1
KW = 100.0  # spec §1
PAPER_PI = control.tf([6.56, 13.74], [1, 0])  # paper §5: K = 6.56 + 13.74/s
TIGHT = {"rtol": 1e-10, "atol": 1e-12}


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.planar_3r()


@pytest.fixture(scope="module")
def worst(robot: Robot) -> tuple[np.ndarray, ClosedLoopResult, ClosedLoopResult]:
    """The EKF's worst open-loop direction (Stage 3) and the closed/open-loop runs along it."""
    suite = ManeuverSuite()
    d = evaluate_open_loop(robot, "ekf", suite).directions
    ol_eval = evaluate_open_loop(robot, "ekf", suite)
    direction = d[ol_eval.worst_direction]
    ramp = Ramp(direction=tuple(direction), slope=suite.speed)  # paper §5: 1 m/s
    closed = simulate_closed_loop(robot, "ekf", PAPER_PI, ramp, 1.0)
    opened = simulate_closed_loop(robot, "ekf", None, ramp, 1.0)
    return direction, closed, opened


def kinetic_energy(robot: Robot, q: np.ndarray, v: np.ndarray) -> float:
    return 0.5 * float(v @ robot.mass_matrix(q) @ v)


def lag_prediction(res: ClosedLoopResult) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH solution of q̈ = k_w(q̇_d − q̇) over each interval, from the recorded samples."""
    u = res.qdot_d  # no delay: applied over interval k
    decay = math.exp(-res.kw * res.ts)
    v_next = u + (res.qdot[:-1] - u) * decay
    q_next = res.q[:-1] + u * res.ts + (res.qdot[:-1] - u) * (1 - decay) / res.kw
    return q_next, v_next


def predicted_ramp_error(speed: float, t: np.ndarray, kw: float, method: str) -> np.ndarray:
    """Along-track error of the linear sampled loop: plant ZOH of t1/(s(s + t2)) with
    t1 = t2 = k_w (pseudo-inverse + ideal lag: per axis ẏ = k_w/(s + k_w) ẏ_d), PI discretised
    with ``method``, ramp r = V t."""
    plant = control.c2d(control.tf([kw], [1, kw, 0]), TS, "zoh")
    sens = control.feedback(1, plant * control.c2d(PAPER_PI, TS, method))
    return control.forced_response(sens, T=t, U=speed * t).outputs


# ---------------------------------------------------------------------- the true dynamics
@pytest.mark.parametrize("method", ["DOP853", "RK45"])
def test_free_dynamics_conserve_kinetic_energy(robot: Robot, method: str) -> None:
    # τ = 0 on the horizontal planar arm: no gravity work, so ½ q̇ᵀ M q̇ is constant
    np.testing.assert_array_equal(robot.gravity(np.array(PAPER_Q0)), np.zeros(3))
    plant = RigidBody(robot, None, KW)  # no model: no torque
    x = np.concatenate((PAPER_Q0, [1.0, -2.0, 3.0]))
    e0 = kinetic_energy(robot, x[:3], x[3:])
    t = np.arange(201) * TS  # 2 s, integrated interval by interval as the closed loop does
    energies = []
    for k in range(200):
        x, _ = integrate(plant, x, t[k], t[k + 1], method, **TIGHT)
        energies.append(kinetic_energy(robot, x[:3], x[3:]))
    np.testing.assert_allclose(energies, e0, rtol=1e-6)
    # the motion is not trivial: the joint rates exchange energy through the Coriolis terms
    assert np.max(np.abs(x[3:] - [1.0, -2.0, 3.0])) > 0.5


@pytest.mark.parametrize("delay", [0.0, 2 * TS])
def test_exact_model_gives_the_first_order_lag(robot: Robot, delay: float) -> None:
    ramp = Ramp.from_angle(0.8, slope=1.0)
    res = simulate_closed_loop(robot, "ekf", PAPER_PI, ramp, 0.4, delay=delay, **TIGHT)
    d = res.delay_steps
    applied = np.vstack([np.zeros((d, 3)), res.qdot_d[: res.n_steps - d]])
    decay = math.exp(-KW * TS)
    v_next = applied + (res.qdot[:-1] - applied) * decay
    q_next = res.q[:-1] + applied * TS + (res.qdot[:-1] - applied) * (1 - decay) / KW
    np.testing.assert_allclose(res.qdot[1:], v_next, rtol=0, atol=1e-6)
    np.testing.assert_allclose(res.q[1:], q_next, rtol=0, atol=1e-6)
    # and the whole run equals the exact-ZOH lag model
    lag = simulate_closed_loop(robot, "ekf", PAPER_PI, ramp, 0.4, delay=delay, dynamics="lag")
    np.testing.assert_allclose(res.q, lag.q, rtol=0, atol=1e-6)
    np.testing.assert_allclose(res.qdot, lag.qdot, rtol=0, atol=1e-6)
    # the torque is the model's k_w M(q)(q̇_d − q̇) + C(q, q̇) q̇ at t_k⁺
    k = 7
    expected = robot.mass_matrix(res.q[k]) @ (KW * (applied[k] - res.qdot[k])) + \
        robot.nonlinear_effects(res.q[k], res.qdot[k])
    np.testing.assert_allclose(res.tau[k], expected, rtol=1e-10, atol=1e-12)


def test_gravity_is_compensated_on_panda(panda: Robot) -> None:
    step = Step(amplitude=(0.05, 0.0, -0.05))
    ctrl = control.tf([5.0, 10.0], [1, 0])
    rigid = simulate_closed_loop(panda, "pinv", ctrl, step, 0.15, **TIGHT)
    lag = simulate_closed_loop(panda, "pinv", ctrl, step, 0.15, dynamics="lag")
    assert np.abs(rigid.tau).max() > 1.0  # gravity torques are held (tens of N m)
    np.testing.assert_allclose(rigid.q, lag.q, rtol=0, atol=1e-6)


def test_default_rk45_takes_the_same_steps_as_solve_ivp_rk45(robot: Robot) -> None:
    ramp = Ramp.from_angle(2.0, slope=0.5)
    runs = [simulate_closed_loop(robot, "ekf", PAPER_PI, ramp, 0.5, model_error=0.2,
                                 integrator=method) for method in ("solve_ivp:RK45", "RK45")]
    assert runs[0].rhs_evaluations == runs[1].rhs_evaluations > 0
    np.testing.assert_allclose(runs[1].q, runs[0].q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(runs[1].qdot, runs[0].qdot, rtol=0, atol=1e-10)


def test_default_tolerances_are_accurate(robot: Robot) -> None:
    ramp = Ramp.from_angle(1.0, slope=0.5)
    default = simulate_closed_loop(robot, "ekf", PAPER_PI, ramp, 1.0, model_error=0.2)
    tight = simulate_closed_loop(robot, "ekf", PAPER_PI, ramp, 1.0, model_error=0.2,
                                 integrator="DOP853", **TIGHT)
    np.testing.assert_allclose(default.y, tight.y, rtol=0, atol=1e-6)  # [m]


# ---------------------------------------------------------------------- paper §5 / Fig 12
def test_kinematic_open_loop_reproduces_the_stage3_manoeuvre(robot: Robot) -> None:
    suite = ManeuverSuite()
    ol = evaluate_open_loop(robot, "ekf", suite)
    i = ol.worst_direction
    k = int(ol.n_steps[i])
    res = simulate_closed_loop(robot, "ekf", None, Ramp(direction=tuple(ol.directions[i])),
                               k * TS, dynamics="kinematic")
    np.testing.assert_allclose(res.q, ol.q[i, : k + 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.max_direction_deviation_deg, ol.deviation_deg[i], rtol=1e-9)
    np.testing.assert_array_equal(res.ydot_d, res.ydot_ref[:-1])  # open loop: feed-forward only
    assert np.all(np.isnan(res.tau))  # no torque in the kinematic model


def test_closed_loop_deviates_less_than_open_loop_on_the_worst_direction(worst) -> None:
    direction, closed, opened = worst
    assert closed.closed_loop and not opened.closed_loop
    assert closed.dynamics == opened.dynamics == "rigid"
    # paper Fig 12: "the deviation becomes very limited thanks to the closed-loop control law"
    assert closed.max_path_deviation < 0.9 * opened.max_path_deviation
    assert closed.max_direction_deviation_deg < opened.max_direction_deviation_deg
    # the path deviation is the perpendicular distance to the ramp's line through y(q0) = 0
    y = closed.y
    along = y @ direction
    np.testing.assert_allclose(closed.path_deviation,
                               np.linalg.norm(y - np.outer(along, direction), axis=1), atol=1e-15)
    assert closed.max_path_deviation == closed.path_deviation.max()


@pytest.mark.parametrize("method", ["tustin", "zoh"])
def test_ramp_tracking_matches_the_linear_prediction(robot: Robot, method: str) -> None:
    theta = 1.0
    d = np.array([math.cos(theta), math.sin(theta)])
    # slow ramp: the linear model holds (the kinematic nonlinearity scales with V²), and the
    # type-2 loop (plant integrator + PI) tracks the ramp with zero steady-state error
    res = simulate_closed_loop(robot, "pinv", PAPER_PI, Ramp.from_angle(theta, slope=0.1), 4.0,
                               dynamics="lag", discretization=method)
    err = res.error @ d
    pred = predicted_ramp_error(0.1, res.t, KW, method)
    peak = np.abs(pred).max()  # ≈ 11 mm at 0.1 m/s
    assert peak > 5e-3
    np.testing.assert_allclose(err, pred, rtol=0, atol=2e-3 * peak)
    late = res.t >= 3.0
    assert np.abs(err[late]).max() < 1e-5  # [m]: the ramp error has died out
    assert res.max_path_deviation < 1e-4  # cross-track error stays tiny
    # at the paper's 1 m/s on the true dynamics: within 3 % of the peak error (the rest is the
    # second-order kinematics, which the linear model leaves out)
    fast = simulate_closed_loop(robot, "pinv", PAPER_PI, Ramp.from_angle(theta), 1.0,
                                discretization=method)
    pred_fast = predicted_ramp_error(1.0, fast.t, KW, method)
    np.testing.assert_allclose(fast.error @ d, pred_fast, rtol=0,
                               atol=0.03 * np.abs(pred_fast).max())


def test_feedforward_removes_most_of_the_ramp_error(robot: Robot) -> None:
    ramp = Ramp.from_angle(1.0, slope=0.5)
    pi_only = simulate_closed_loop(robot, "pinv", PAPER_PI, ramp, 1.0)
    with_ff = simulate_closed_loop(robot, "pinv", PAPER_PI, ramp, 1.0, feedforward=True)
    assert not pi_only.feedforward and with_ff.feedforward
    e_pi, e_ff = np.abs(pi_only.error).max(), np.abs(with_ff.error).max()
    assert e_ff < 0.1 * e_pi
    # without feedback the feed-forward alone is the open loop
    opened = simulate_closed_loop(robot, "pinv", None, ramp, 1.0, feedforward=True)
    np.testing.assert_array_equal(opened.ydot_d, opened.ydot_ref[:-1])


# ---------------------------------------------------------------------- robustness
def test_model_error_breaks_the_lag_and_moves_the_path(robot: Robot) -> None:
    ramp = Ramp.from_angle(2 * math.pi / 3)
    exact = simulate_closed_loop(robot, "ekf", PAPER_PI, ramp, 1.0, **TIGHT)
    wrong = simulate_closed_loop(robot, "ekf", PAPER_PI, ramp, 1.0, model_error=0.2, **TIGHT)
    assert wrong.model_error == (0.2, 0.2, 0.2)
    assert np.all(np.isfinite(wrong.q)) and np.all(np.isfinite(wrong.tau))
    # from rest the first torque is k_w M̂(q0) q̇_d: the model's inertia in the gain, 1.2 × true
    np.testing.assert_allclose(wrong.qdot_d[0], exact.qdot_d[0], rtol=1e-12)
    np.testing.assert_allclose(wrong.tau[0], 1.2 * exact.tau[0], rtol=1e-10)
    # the joint rates no longer follow the ideal lag, and the output leaves the exact-model path
    res_exact = np.abs(exact.qdot[1:] - lag_prediction(exact)[1]).max()
    res_wrong = np.abs(wrong.qdot[1:] - lag_prediction(wrong)[1]).max()
    assert res_exact < 1e-6 and res_wrong > 1e-2
    assert np.abs(wrong.y - exact.y).max() > 1e-3  # [m]
    # per-link errors are accepted as well
    mixed = simulate_closed_loop(robot, "ekf", PAPER_PI, ramp, 0.2, model_error=[0.2, -0.2, 0.1])
    assert mixed.model_error == (0.2, -0.2, 0.1)


def test_delay_holds_the_commands_back_by_whole_samples(robot: Robot) -> None:
    ramp = Ramp.from_angle(0.5)
    res = simulate_closed_loop(robot, "pinv", PAPER_PI, ramp, 0.3, delay=3 * TS,
                               dynamics="kinematic")
    assert res.delay_steps == 3
    steps = np.diff(res.q, axis=0) / TS  # the rate actually applied over each interval
    np.testing.assert_array_equal(steps[:3], np.zeros((3, 3)))
    np.testing.assert_allclose(steps[3:], res.qdot_d[:-3], rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(res.qdot[1:], np.vstack([np.zeros((3, 3)), res.qdot_d[:-3]]))
    undelayed = simulate_closed_loop(robot, "pinv", PAPER_PI, ramp, 0.3, dynamics="kinematic")
    assert np.abs(res.error).max() > np.abs(undelayed.error).max()


def test_noise_is_reproducible_with_a_seed(robot: Robot) -> None:
    ramp = Ramp.from_angle(0.5)
    noise = MeasurementNoise(q_std=1e-3, qdot_std=1e-2)
    a = simulate_closed_loop(robot, "ekf", PAPER_PI, ramp, 0.3, noise=noise, rng=7)
    b = simulate_closed_loop(robot, "ekf", PAPER_PI, ramp, 0.3, noise=(1e-3, 1e-2),
                             rng=np.random.default_rng(7))
    c = simulate_closed_loop(robot, "ekf", PAPER_PI, ramp, 0.3, noise=noise, rng=8)
    clean = simulate_closed_loop(robot, "ekf", PAPER_PI, ramp, 0.3)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)
    assert a.noise == (1e-3, 1e-2)
    assert np.abs(a.q - c.q).max() > 1e-5
    assert np.abs(a.q - clean.q).max() > 1e-5
    # zero noise is no noise, whatever the seed
    zero = simulate_closed_loop(robot, "ekf", PAPER_PI, ramp, 0.3, noise=(0.0, 0.0), rng=3)
    np.testing.assert_array_equal(zero.q, clean.q)
    # per-joint standard deviations: only joint 3 measured with noise
    one = simulate_closed_loop(robot, "ekf", PAPER_PI, ramp, 0.3, dynamics="kinematic",
                               noise=MeasurementNoise(q_std=(0.0, 0.0, 1e-3)), rng=1)
    assert one.noise == ((0.0, 0.0, 1e-3), 0.0)


# ---------------------------------------------------------------------- controllers
def test_controller_forms_give_the_same_run(robot: Robot) -> None:
    ramp = Ramp.from_angle(1.2, slope=0.5)

    def run(ctrl):
        return simulate_closed_loop(robot, "pinv", ctrl, ramp, 0.3, dynamics="lag").q

    base = run(PAPER_PI)
    discrete = control.c2d(PAPER_PI, TS, "tustin")
    mimo = control.ss(control.append(control.ss(PAPER_PI), control.ss(PAPER_PI)))

    class Design:  # Stage 4's PIDesign carries its TransferFunction as .controller
        controller = PAPER_PI

    for other in (control.ss(PAPER_PI), discrete, mimo, Design()):
        np.testing.assert_allclose(run(other), base, rtol=0, atol=1e-12)
    # and the discretisation method is actually used
    zoh = simulate_closed_loop(robot, "pinv", PAPER_PI, ramp, 0.3, dynamics="lag",
                               discretization="zoh").q
    assert np.abs(zoh - base).max() > 1e-6


def test_callable_and_step_references(robot: Robot) -> None:
    y0 = robot.output(np.array(PAPER_Q0))

    def circle(t: float):
        c = y0 + 0.1 * np.array([np.cos(t) - 1.0, np.sin(t)])
        return c, 0.1 * np.array([-np.sin(t), np.cos(t)])

    res = simulate_closed_loop(robot, "ekf", PAPER_PI, circle, 0.5, feedforward=True)
    assert res.max_path_deviation < 2e-3  # distance to the sampled circle [m]
    traj = simulate_closed_loop(robot, "ekf", PAPER_PI, Trajectory(lambda t: circle(t)[0]), 0.5,
                                feedforward=True)
    np.testing.assert_allclose(traj.ydot_ref, res.ydot_ref, atol=1e-7)
    step = simulate_closed_loop(robot, "ekf", PAPER_PI, Step(amplitude=(0.05, 0.0)), 2.0)
    np.testing.assert_allclose(step.y[-1], y0 + [0.05, 0.0], atol=5e-4)


# ---------------------------------------------------------------------- result object
def test_result_shapes_save_load_and_plot(robot: Robot, worst, tmp_path) -> None:
    _, closed, opened = worst
    K = closed.n_steps
    assert K == 100 and closed.t[-1] == pytest.approx(1.0)
    assert closed.q.shape == closed.qdot.shape == (K + 1, 3)
    assert closed.y.shape == closed.y_d.shape == closed.ydot_ref.shape == (K + 1, 2)
    assert closed.ydot_d.shape == (K, 2) and closed.qdot_d.shape == closed.tau.shape == (K, 3)
    assert closed.direction_deviation_deg.shape == (K,)
    np.testing.assert_array_equal(closed.error, closed.y_d - closed.y)
    kinematic = simulate_closed_loop(robot, "pinv", None, Ramp.from_angle(0.0), 0.05,
                                     dynamics="kinematic",
                                     noise=MeasurementNoise(q_std=(0.0, 0.0, 1e-3)), rng=1)
    for res in (closed, kinematic):
        path = res.save(tmp_path / res.dynamics)
        back = ClosedLoopResult.load(path)
        for name in ("t", "q", "qdot", "y", "y_d", "ydot_d", "qdot_d", "tau", "path_deviation"):
            np.testing.assert_array_equal(getattr(back, name), getattr(res, name))
        for name in ("max_path_deviation", "ts", "kw", "dynamics", "controller", "reference",
                     "model_error", "noise", "closed_loop", "rhs_evaluations"):
            assert getattr(back, name) == getattr(res, name), name
    (tmp_path / "junk.json").write_text("{")
    with pytest.raises(CheckpointError):
        ClosedLoopResult.load(tmp_path / "junk")
    fig = closed.plot(open_loop=opened)
    try:
        assert len(fig.axes) == 3
        labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
        assert any("closed loop" in s for s in labels) and any("open loop" in s for s in labels)
    finally:
        matplotlib.pyplot.close(fig)
    fig = opened.plot()
    matplotlib.pyplot.close(fig)


def test_duration_is_rounded_up_to_whole_samples(robot: Robot) -> None:
    ramp = Ramp.from_angle(0.0)
    assert simulate_closed_loop(robot, "pinv", None, ramp, 0.1, dynamics="kinematic").n_steps == 10
    assert simulate_closed_loop(robot, "pinv", None, ramp, 0.105,
                                dynamics="kinematic").n_steps == 11


# ---------------------------------------------------------------------- failures and bad input
def test_solver_failures_raise_solver_error_with_scipy_message(robot: Robot,
                                                                monkeypatch) -> None:
    def nan_rhs(t, x):
        return np.full_like(x, np.nan)

    # a non-finite derivative is a divergence, reported at once (the step-size control would
    # otherwise shrink the step towards zero)
    for method in ("solve_ivp:RK45", "RK45", "DOP853"):
        with pytest.raises(SolverError, match="diverged"):
            integrate(nan_rhs, np.zeros(2), 0.0, TS, method, 1e-4, 1e-7)

    # a failure reported by scipy carries scipy's message
    import overact_pin.closed_loop.plant as cl

    class Failed:
        status, message, nfev = -1, "Required step size is less than spacing between numbers.", 3

    monkeypatch.setattr(cl, "solve_ivp", lambda *a, **k: Failed())
    with pytest.raises(SolverError, match="solve_ivp .RK45. failed.*Required step size is less"):
        integrate(lambda t, x: -x, np.ones(2), 0.0, TS, "solve_ivp:RK45", 1e-4, 1e-7)
    monkeypatch.undo()

    class Exploding:
        ts, n, m, name = TS, 3, 2, "exploding"

        def reset(self, q0):
            pass

        def step(self, q, ydot_d):
            return np.full(3, 1e200)

    # a robot without joint limits (continuous joints, no velocity limit): nothing saturates
    # the exploding rate, so the state diverges (with limits it is saturated: see
    # test_joint_limits_saturate_the_closed_loop)
    import re

    text = re.sub(r"<limit [^>]*/>", "", robot_urdf_text().replace('type="revolute"',
                                                                  'type="continuous"'))
    free = Robot.from_urdf(text, "ee", output="xy")
    assert np.isinf(free.q_limits).all() and np.isinf(free.velocity_limits).all()
    with pytest.raises(SolverError, match="diverged"):
        simulate_closed_loop(free, Exploding(), None, Ramp.from_angle(0.0), 0.1)
    res = simulate_closed_loop(robot, Exploding(), None, Ramp.from_angle(0.0), 0.1,
                               dynamics="kinematic", rate_limits=True)
    assert np.abs(np.diff(res.q, axis=0) / TS).max() <= 10.0 + 1e-9  # URDF: 10 rad/s

    class Broken(Exploding):
        def step(self, q, ydot_d):
            return np.array([0.0, np.nan, 0.0])

    with pytest.raises(SolverError, match="allocator returned"):
        simulate_closed_loop(robot, Broken(), None, Ramp.from_angle(0.0), 0.1)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"q0": [0.1, 0.2]}, InvalidInput, r"q0 has shape \(2,\), expected \(3,\)"),
        ({"kw": -5.0}, InvalidInput, "kw = -5.0"),
        ({"kw": 0.0}, InvalidInput, "kw = 0.0"),
        ({"duration": -1.0}, InvalidInput, "duration = -1.0"),
        ({"duration": math.nan}, InvalidInput, "duration"),
        ({"reference": lambda t: (np.array([t, math.inf]), np.zeros(2))}, InvalidInput,
         "non-finite"),
        ({"reference": Ramp(direction=(1.0, 0.0, 0.0))}, InvalidInput, "expected m = 2"),
        ({"reference": "ramp"}, InvalidInput, "expected a Ramp"),
        ({"delay": 0.015}, InvalidInput, "not a multiple of ts"),
        ({"delay": -0.01}, InvalidInput, "delay"),
        ({"model_error": [0.1, 0.2]}, InvalidInput, r"model_error has shape \(2,\)"),
        ({"model_error": -1.0}, InvalidInput, "> -1"),
        ({"model_error": 0.1, "dynamics": "lag"}, InvalidInput, "dynamics='rigid'"),
        ({"controller": 6.56}, InvalidInput, "TransferFunction"),
        ({"controller": control.tf([1, 0], [1])}, InvalidInput, "proper"),
        ({"controller": control.ss(np.zeros((1, 1)), np.zeros((1, 3)), np.zeros((3, 1)),
                                   np.eye(3))}, InvalidInput, "expected SISO"),
        ({"controller": control.c2d(PAPER_PI, 0.02)}, InvalidInput, "sampling time dt = 0.02"),
        ({"dynamics": "flexible"}, UnknownName, "dynamics = 'flexible'"),
        ({"integrator": "euler"}, UnknownName, "integrator = 'euler'"),
        ({"discretization": "matched"}, UnknownName, "discretization = 'matched'"),
        ({"noise": (-1e-3, 0.0)}, InvalidInput, "q_std"),
        ({"noise": (np.zeros(2), 0.0)}, InvalidInput, "q_std has 2 entries"),
        ({"noise": 0.1}, InvalidInput, "expected MeasurementNoise"),
        ({"rtol": 0.0}, InvalidInput, "rtol"),
        ({"robot": "planar"}, InvalidInput, "expected an overact_pin Robot"),
        ({"allocator": object()}, InvalidInput, "expected an Allocator"),
        ({"allocator": "nope"}, UnknownName, "nope"),
    ],
)
def test_bad_input(robot: Robot, kwargs, error, match) -> None:
    args = {"robot": robot, "allocator": "pinv", "controller": PAPER_PI,
            "reference": Ramp.from_angle(0.0), "duration": 0.05}
    args.update(kwargs)
    with pytest.raises(error, match=match):
        simulate_closed_loop(**args)


def test_allocator_of_another_robot_is_rejected(robot: Robot, panda: Robot) -> None:
    with pytest.raises(InvalidInput, match="allocator is built for a robot with "
                       "n = 7, m = 3; robot 'planar_3r' has n = 3"):
        simulate_closed_loop(robot, make_allocator("pinv", panda), PAPER_PI,
                             Ramp.from_angle(0.0), 0.05)


def robot_urdf_text() -> str:
    from overact_pin.robot import shipped_urdf

    return Path(shipped_urdf("planar_3r")).read_text()
