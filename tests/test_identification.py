"""Tests of overact_pin.identification (spec §5, paper §4)."""

from __future__ import annotations

import dataclasses
import json
from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")

import control  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import scipy.signal  # noqa: E402

from overact_pin.exceptions import CheckpointError, InvalidInput, UnknownName  # noqa: E402
from overact_pin.identification import (  # noqa: E402
    DEFAULT_WINDOW,
    MIN_FIT_SAMPLES,
    Identification,
    averaged_step_response,
    coupled_model,
    coupling_matrix,
    identify,
    model_step_response,
    validate_window,
)

TS = 0.01
V = 1.0


# ----------------------------------------------------------------------------- synthetic data
def simulate_positions(t1: float, t2: float, c: float, k_steps: int, *, speed: float = V,
                       ts: float = TS, fine: int = 10) -> np.ndarray:
    """Aligned-frame positions (K+1, 2) of the continuous spec §5 model under ẏ_d = V e_a.

    Independent of the code under test: scipy.signal.lsim of the continuous 2×2 model
    augmented with the position (ẋ = C_c(t1 u − t2 x), ṗ = x) on a grid ``fine`` times finer
    than Ts, then read at the samples k·Ts; (p_{k+1} − p_k)/Ts is the average of ẏ over the
    interval, as an open loop measures it.
    """
    cc = np.array([[1.0, c], [c, 1.0]])
    a = np.block([[-t2 * cc, np.zeros((2, 2))], [np.eye(2), np.zeros((2, 2))]])
    b = np.vstack([t1 * cc, np.zeros((2, 2))])
    sys = scipy.signal.StateSpace(a, b, np.hstack([np.zeros((2, 2)), np.eye(2)]),
                                  np.zeros((2, 2)))
    t = np.arange(k_steps * fine + 1) * ts / fine
    u = np.zeros((t.size, 2))
    u[:, 0] = speed
    _, p, _ = scipy.signal.lsim(sys, u, t)
    return p[::fine]


def synthetic_result(params, *, m: int = 2, k_max: int = 150, n_steps=None, deviation=None,
                     collapse_at=None, speed: float = V, ts: float = TS, rng=0):
    """A duck-typed open-loop result whose manoeuvre i follows the model params[i]."""
    gen = np.random.default_rng(rng)
    n = len(params)
    if m == 2:
        theta = 2 * np.pi * np.arange(n) / n
        d = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    else:
        d = gen.normal(size=(n, m))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
    n_steps = np.full(n, k_max) if n_steps is None else np.asarray(n_steps)
    y = np.full((n, k_max + 1, m), np.nan)
    for i, (t1, t2, c) in enumerate(params):
        p = simulate_positions(t1, t2, c, k_max, speed=speed, ts=ts)
        if collapse_at is not None:  # the arm stops dead at sample collapse_at (saturation)
            p[collapse_at:] = p[collapse_at]
        if m == 1:
            e_c = np.zeros(1)
        elif m == 2:
            e_c = np.array([-d[i, 1], d[i, 0]])
        else:  # a random cross-track axis orthogonal to d
            v = gen.normal(size=m)
            v -= (v @ d[i]) * d[i]
            e_c = v / np.linalg.norm(v)
        yi = 0.3 + p[:, :1] * d[i] + p[:, 1:] * e_c
        y[i, : n_steps[i] + 1] = yi[: n_steps[i] + 1]
    if deviation is None:
        deviation = np.degrees(np.arctan(np.abs([p[2] for p in params])))
    return SimpleNamespace(
        directions=d, t=ts * np.arange(k_max + 1), y=y, n_steps=n_steps,
        deviation_deg=np.asarray(deviation, dtype=float),
        suite=SimpleNamespace(speed=speed, ts=ts), allocator="synthetic",
        params={"gain": 1.0},
    )


PARAMS = [(9.0, 10.0, 0.3), (9.0, 10.0, -0.3), (20.0, 25.0, 0.66), (5.0, 4.0, 0.0),
          (60.0, 70.0, 0.1), (12.0, 11.0, -0.5)]


# ----------------------------------------------------------------------------- the model
def test_coupled_model_matches_spec_transfer_matrix():
    t1, t2, c = 9.0, 10.0, 0.3
    sys = coupled_model(t1, t2, c)
    assert isinstance(sys, control.StateSpace)
    for w in (0.1, 1.0, 7.0, 50.0):
        s = 1j * w
        den = s**2 + 2 * t2 * s + t2**2 * (1 - c**2)
        expected = t1 / den * np.array([[s + t2 * (1 - c**2), c * s], [c * s, s + t2 * (1 - c**2)]])
        np.testing.assert_allclose(sys(s), expected, rtol=1e-12)
    np.testing.assert_allclose(sys.dcgain(), t1 / t2 * np.eye(2), rtol=1e-12)
    np.testing.assert_allclose(np.sort(sys.poles().real), [-t2 * (1 + c), -t2 * (1 - c)],
                               rtol=1e-12)


@pytest.mark.parametrize("m", [1, 2, 3, 4])
def test_coupling_matrix_norm_is_c(m):
    c = 0.4
    cc = coupling_matrix(c, m)
    np.testing.assert_allclose(cc, cc.T, atol=0)
    np.testing.assert_allclose(np.diag(cc), 1.0, atol=0)
    expected = 0.0 if m == 1 else c
    np.testing.assert_allclose(np.linalg.norm(cc - np.eye(m), 2), expected, atol=1e-14)
    assert np.all(np.linalg.eigvalsh(cc) > 0)


def test_model_and_transfer_function_of_identification():
    ident = identify(synthetic_result(PARAMS))
    ss = ident.model()
    np.testing.assert_allclose(ss.dcgain(), ident.static_gain * np.eye(2), rtol=1e-10, atol=1e-14)
    tf = ident.transfer_function()
    assert isinstance(tf, control.TransferFunction)
    for w in (0.5, 5.0):
        np.testing.assert_allclose(tf(1j * w), ss(1j * w), rtol=1e-9)
    other = ident.model(t1=3.0, t2=4.0, c=0.0)
    np.testing.assert_allclose(other.dcgain(), 0.75 * np.eye(2), rtol=1e-12)


def test_averaged_response_is_interval_average_of_continuous_response():
    t1, t2, c, k, fine = 9.0, 10.0, 0.3, 50, 200
    along, cross = averaged_step_response(t1, t2, c, speed=V, ts=TS, n=k)
    t = np.arange(k * fine + 1) * TS / fine
    continuous = model_step_response(t1, t2, c, speed=V, t=t)  # python-control simulation
    for got, sig in zip((along, cross), continuous, strict=True):
        seg = np.stack([sig[j * fine:(j + 1) * fine + 1] for j in range(k)])
        ref = np.trapezoid(seg, dx=TS / fine, axis=1) / TS  # average over [kTs, (k+1)Ts]
        np.testing.assert_allclose(got, ref, atol=1e-6)
    # the average leads the point samples: z_0 > 0 although ẏ(0) = 0
    assert along[0] > 0.02 and continuous[0][0] == 0.0


# ----------------------------------------------------------------------------- recovery
def test_identify_recovers_known_parameters_planar():
    res = synthetic_result(PARAMS)
    ident = identify(res)
    true = np.array(PARAMS)
    np.testing.assert_allclose(ident.t1, true[:, 0], rtol=1e-3)
    np.testing.assert_allclose(ident.t2, true[:, 1], rtol=1e-3)
    np.testing.assert_allclose(ident.c, true[:, 2], rtol=1e-3, atol=1e-6)
    assert np.all(ident.residual < 1e-6) and np.all(ident.residual_rel < 1e-6)
    # aggregates (paper §4): mean, min/max, c_max of the worst-deviation manoeuvre
    assert ident.t1_nominal == pytest.approx(true[:, 0].mean(), rel=1e-3)
    assert ident.t2_nominal == pytest.approx(true[:, 1].mean(), rel=1e-3)
    assert ident.t1_bounds == pytest.approx((5.0, 60.0), rel=1e-3)
    assert ident.t2_bounds == pytest.approx((4.0, 70.0), rel=1e-3)
    assert ident.worst_direction == 2  # largest |c| → largest synthetic deviation
    assert ident.c_max == pytest.approx(0.66, rel=1e-3)
    assert ident.c_max_all == pytest.approx(0.66, rel=1e-3)
    assert ident.static_gain == pytest.approx(ident.t1_nominal / ident.t2_nominal)
    assert ident.allocator == "synthetic" and ident.allocator_params == {"gain": 1.0}
    assert ident.worst_t.shape == ident.worst_along.shape == ident.worst_cross.shape == (150,)


def test_c_max_is_from_worst_deviation_not_max_over_directions():
    dev = [1.0, 30.0, 2.0, 3.0, 4.0, 5.0]  # worst deviation on direction 1 (c = −0.3)
    ident = identify(synthetic_result(PARAMS, deviation=dev))
    assert ident.worst_direction == 1
    assert ident.c_max == pytest.approx(0.3, rel=1e-3)
    assert ident.worst_c == pytest.approx(-0.3, rel=1e-3)
    assert ident.c_max_all == pytest.approx(0.66, rel=1e-3)


def test_identify_recovers_known_parameters_in_space():
    params = [(9.0, 10.0, 0.3), (20.0, 25.0, 0.66), (15.0, 12.0, 0.05), (9.0, 10.0, 0.0)]
    ident = identify(synthetic_result(params, m=3))
    true = np.array(params)
    np.testing.assert_allclose(ident.t1, true[:, 0], rtol=1e-3)
    np.testing.assert_allclose(ident.t2, true[:, 1], rtol=1e-3)
    # m = 3: principal cross-track axis oriented so that c >= 0
    np.testing.assert_allclose(ident.c, np.abs(true[:, 2]), rtol=1e-3, atol=1e-6)
    assert ident.model().nstates == 3


def test_identify_one_output_has_no_coupling():
    params = [(9.0, 10.0, 0.0), (30.0, 28.0, 0.0)]
    ident = identify(synthetic_result(params, m=1))
    np.testing.assert_allclose(ident.t1, [9.0, 30.0], rtol=1e-3)
    np.testing.assert_allclose(ident.t2, [10.0, 28.0], rtol=1e-3)
    np.testing.assert_array_equal(ident.c, 0.0)
    assert ident.c_max == 0.0


def test_window_stops_at_speed_collapse():
    # the arm stops dead at t = 0.8 s (saturation): the fraction rule must cut there exactly
    res = synthetic_result(PARAMS[:3], collapse_at=80, k_max=120)
    ident = identify(res)
    np.testing.assert_array_equal(ident.n_fit, 80)
    np.testing.assert_allclose(ident.window_end, 0.80, rtol=1e-12)
    np.testing.assert_allclose(ident.t1, [p[0] for p in PARAMS[:3]], rtol=1e-3)
    # without a window the collapse biases the fit
    biased = identify(res, window=(0.0, 1.2))
    assert np.all(biased.n_fit == 120)
    assert np.max(np.abs(biased.t1 / ident.t1 - 1)) > 1e-2
    assert np.all(biased.residual > 10 * ident.residual)


def test_time_span_window_and_ragged_manoeuvres():
    res = synthetic_result(PARAMS[:3], n_steps=[150, 60, 100])
    ident = identify(res, window=(0.0, 0.5))
    np.testing.assert_array_equal(ident.n_fit, [50, 50, 50])
    np.testing.assert_allclose(ident.t2, [p[1] for p in PARAMS[:3]], rtol=1e-3)
    ident = identify(res)  # padding NaN beyond each end is not used
    np.testing.assert_array_equal(ident.n_fit, [150, 60, 100])
    assert ident.window == DEFAULT_WINDOW


def test_window_validation_table():
    assert validate_window(1) == 1.0
    assert validate_window((0, 2)) == (0.0, 2.0)


@pytest.mark.parametrize(
    ("window", "match"),
    [
        (0.0, r"window = 0.0, expected a fraction"),
        (1.5, r"window = 1.5, expected a fraction"),
        (-0.1, r"expected a fraction"),
        (float("nan"), r"expected a fraction"),
        (True, r"expected a fraction in \(0, 1\] or a time span"),
        ("0.9", r"expected a fraction in \(0, 1\] or a time span"),
        ((0.5, 0.2), r"expected a time span 0 <= t_start < t_end"),
        ((-1.0, 0.2), r"expected a time span"),
        ((0.0, 0.2, 0.3), r"or a time span"),
        ((0.0, float("inf")), r"non-finite"),
    ],
)
def test_invalid_window(window, match):
    with pytest.raises(InvalidInput, match=match):
        identify(synthetic_result(PARAMS[:2]), window=window)


# ----------------------------------------------------------------------------- invalid input
def _without(res, name):
    return SimpleNamespace(**{k: v for k, v in vars(res).items() if k != name})


@pytest.mark.parametrize("field", ["directions", "t", "y", "n_steps", "deviation_deg", "suite"])
def test_missing_field(field):
    with pytest.raises(InvalidInput, match=rf"has no attribute\(s\) {field}"):
        identify(_without(synthetic_result(PARAMS[:2]), field))


def test_invalid_results():
    res = synthetic_result(PARAMS[:2])
    with pytest.raises(InvalidInput, match=r"suite.ts"):
        identify(SimpleNamespace(**{**vars(res), "suite": SimpleNamespace(speed=1.0)}))
    with pytest.raises(InvalidInput, match=r"has no attribute"):
        identify(object())
    zero = SimpleNamespace(**{**vars(res), "n_steps": np.zeros(2, dtype=int)})
    with pytest.raises(InvalidInput, match=r"zero valid steps"):
        identify(zero)
    short = SimpleNamespace(**{**vars(res), "n_steps": np.array([150, 3])})
    with pytest.raises(InvalidInput, match=rf"manoeuvre 1 .* has 3 steps in the fit window .* "
                                           rf"at least {MIN_FIT_SAMPLES}"):
        identify(short)
    with pytest.raises(InvalidInput, match=r"has 2 steps in the fit window"):
        identify(res, window=(0.0, 0.025))
    bad_y = SimpleNamespace(**{**vars(res), "y": res.y[:, :, :1]})
    with pytest.raises(InvalidInput, match=r"y has shape \(2, 151, 1\), expected \(2, 151, 2\)"):
        identify(bad_y)
    bad_d = SimpleNamespace(**{**vars(res), "directions": 2 * res.directions})
    with pytest.raises(InvalidInput, match=r"expected unit vectors"):
        identify(bad_d)
    bad_t = SimpleNamespace(**{**vars(res), "t": 2 * res.t})
    with pytest.raises(InvalidInput, match=r"t is not sampled every suite.ts"):
        identify(bad_t)
    bad_v = SimpleNamespace(**{**vars(res), "suite": SimpleNamespace(speed=-1.0, ts=TS)})
    with pytest.raises(InvalidInput, match=r"suite.speed = -1.0"):
        identify(bad_v)
    nan_dev = SimpleNamespace(**{**vars(res), "deviation_deg": np.full(2, np.nan)})
    with pytest.raises(InvalidInput, match=r"deviation_deg has no finite value"):
        identify(nan_dev)
    stuck_y = res.y.copy()
    stuck_y[1] = stuck_y[1, :1]
    stuck = SimpleNamespace(**{**vars(res), "y": stuck_y})
    with pytest.raises(InvalidInput, match=r"manoeuvre 1 .* does not move"):
        identify(stuck)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: coupling_matrix(1.0), r"expected \|c\| < 1"),
        (lambda: coupling_matrix(0.1, 0), r"m = 0, expected an integer >= 1"),
        (lambda: coupled_model(-1.0, 1.0), r"t1 = -1.0, expected a finite value > 0"),
        (lambda: coupled_model(1.0, 1.0, c=float("nan")), r"expected \|c\| < 1"),
        (lambda: averaged_step_response(1.0, 1.0, 0.0, speed=1.0, ts=0.01, n=-1), r"n = -1"),
        (lambda: model_step_response(1.0, 1.0, 0.0, speed=1.0, t=[0.0]),
         r"at least 2 increasing"),
    ],
)
def test_invalid_model_arguments(call, match):
    with pytest.raises(InvalidInput, match=match):
        call()


def test_identification_validates_fields():
    ident = identify(synthetic_result(PARAMS[:2]))
    with pytest.raises(InvalidInput, match=r"t1 has shape \(3,\), expected \(2,\)"):
        dataclasses.replace(ident, t1=np.ones(3))
    with pytest.raises(InvalidInput, match=r"c_max = 1.2, expected a value in \[0, 1\)"):
        dataclasses.replace(ident, c_max=1.2)
    with pytest.raises(InvalidInput, match=r"t2_bounds = \(5.0, 1.0\), expected 0 < lo <= hi"):
        dataclasses.replace(ident, t2_bounds=(5.0, 1.0))
    with pytest.raises(InvalidInput, match=r"worst_direction = 7"):
        dataclasses.replace(ident, worst_direction=7)
    with pytest.raises(InvalidInput, match=r"expected every \|c\| < 1"):
        dataclasses.replace(ident, c=np.array([0.1, 1.0]))


# ----------------------------------------------------------------------------- I/O and plots
def test_save_load_roundtrip(tmp_path):
    ident = identify(synthetic_result(PARAMS[:3]), window=(0.0, 1.0))
    path = ident.save(tmp_path / "identification")
    assert path.name == "identification.json" and (tmp_path / "identification.npz").exists()
    back = Identification.load(tmp_path / "identification")
    for f in dataclasses.fields(Identification):
        a, b = getattr(ident, f.name), getattr(back, f.name)
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b)
        else:
            assert a == b, f.name
    meta = json.loads(path.read_text())
    assert meta["kind"] == "Identification"
    assert meta["fields"]["c_max"] == pytest.approx(0.66, rel=1e-3)
    d = ident.to_dict()
    json.dumps(d)
    assert d["static_gain"] == pytest.approx(ident.static_gain)
    with pytest.raises(CheckpointError, match=r"not found"):
        Identification.load(tmp_path / "missing")


def test_plots():
    ident = identify(synthetic_result(PARAMS))
    fig8 = ident.plot()
    fig9 = ident.plot("worst")
    try:
        assert len(fig8.axes) == 3 and len(fig9.axes) == 2
        assert fig8.axes[0].get_ylabel() == "t1 [1/s]"
        # Fig 9 model curves start at rest and reach the static gain
        fit_line = fig9.axes[0].get_lines()[0]
        assert fit_line.get_ydata()[0] == 0.0
    finally:
        plt.close(fig8)
        plt.close(fig9)
    with pytest.raises(UnknownName, match=r"plot kind 'bode'"):
        ident.plot("bode")
    fit = ident.worst_response(np.linspace(0, 3, 301))
    assert fit[0][-1] == pytest.approx(ident.t1[2] / ident.t2[2], rel=1e-6)


# ----------------------------------------------------------------------------- planar arm
@pytest.fixture(scope="module")
def planar_open_loop():
    from overact_pin import Robot
    from overact_pin.allocators import make_allocator
    from overact_pin.maneuvers import ManeuverSuite
    from overact_pin.open_loop import evaluate_open_loop

    robot = Robot.planar_3r()
    return evaluate_open_loop(robot, make_allocator("ekf", robot), ManeuverSuite())


def test_planar_arm_ekf_default(planar_open_loop):
    res = planar_open_loop
    ident = identify(res)
    assert ident.n_directions == 36 and ident.allocator == "ekf"
    assert np.all(np.isfinite(ident.residual)) and np.all(np.isfinite(ident.residual_rel))
    assert np.all(ident.residual_rel < 0.2)
    assert 0.5 <= ident.static_gain <= 1.2
    assert ident.t1_bounds[0] <= ident.t1_nominal <= ident.t1_bounds[1]
    assert ident.t2_bounds[0] <= ident.t2_nominal <= ident.t2_bounds[1]
    assert ident.worst_direction == int(np.argmax(res.deviation_deg))
    assert 0.0 <= ident.c_max <= ident.c_max_all < 1.0
    assert np.all(ident.n_fit >= MIN_FIT_SAMPLES) and np.all(ident.n_fit <= res.n_steps)
    # the rates identify() derives from y are the result's own ydot, one sample later
    w = ident.worst_direction
    n = res.n_steps[w]
    np.testing.assert_allclose(ident.worst_along, res.ydot[w, 1:n + 1] @ res.directions[w],
                               rtol=1e-12, atol=1e-12)


# ----------------------------------------------------------------------------- CLI
def test_cli_identify_run_dir_and_file(planar_open_loop, tmp_path, capsys):
    from overact_pin.cli import main

    run = tmp_path / "run"
    planar_open_loop.save(run / "open_loop")
    assert main(["identify", str(run)]) == 0
    out = capsys.readouterr().out
    assert "t1 nominal" in out and "c_max" in out
    for name in ("identification.json", "identification.npz", "identification_params.png",
                 "identification_worst.png"):
        assert (run / name).stat().st_size > 0, name
    ident = Identification.load(run / "identification")
    assert ident.window == DEFAULT_WINDOW
    other = tmp_path / "other"
    assert main(["identify", str(run / "open_loop.json"), "--out", str(other),
                 "--window", "0:0.5"]) == 0
    assert Identification.load(other / "identification").window == (0.0, 0.5)
    assert (other / "identification_worst.png").exists()


def test_cli_identify_errors(tmp_path, capsys):
    from overact_pin.cli import main

    assert main(["identify", str(tmp_path / "nope")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("overact-pin identify: error:") and "not found" in err
    assert "\n" not in err
    assert main(["identify", str(tmp_path)]) == 2  # an empty folder
    assert "holds no saved OpenLoopResult" in capsys.readouterr().err
    ident_dir = tmp_path / "ident"
    identify(synthetic_result(PARAMS[:2])).save(ident_dir / "identification")
    assert main(["identify", str(ident_dir / "identification.json")]) == 2
    assert "holds a 'Identification', expected an OpenLoopResult" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["identify", str(tmp_path), "--window", "1.5"])
    assert exc.value.code == 2
    assert "not a fraction in (0, 1] or a time span" in capsys.readouterr().err


def test_cli_identify_tuning_folder(tmp_path, capsys):
    from overact_pin import Robot
    from overact_pin.cli import main
    from overact_pin.maneuvers import ManeuverSuite
    from overact_pin.open_loop import OpenLoopResult
    from overact_pin.tuning import SearchSpace, tune_allocator

    robot = Robot.planar_3r()
    tuning = tune_allocator(robot, ManeuverSuite(n_directions=6),
                            SearchSpace.default(robot, form="tied"), generations=1,
                            population=4, rng=0)
    tuning.save(tmp_path / "tuning")
    assert main(["identify", str(tmp_path)]) == 0
    assert "re-evaluated the open loop" in capsys.readouterr().out
    ident = Identification.load(tmp_path / "identification")
    assert ident.n_directions == 6 and ident.allocator == "ekf"
    ol = OpenLoopResult.load(tmp_path / "open_loop")  # the chosen point's open loop
    chosen = tuning.chosen.to_dict()
    assert (ol.params["qd"], ol.params["rd"]) == (chosen["qd"], chosen["rd"])
    assert ident.deviation_deg.max() == pytest.approx(tuning.chosen_criteria[0], rel=1e-12)
    # a tuning run on another robot needs the robot options
    assert main(["identify", str(tmp_path / "tuning.json"), "--out", str(tmp_path / "o"),
                 "--example-robot", "panda", "--ee-frame", "panda_hand_tcp"]) == 2
    assert "computed on robot 'planar_3r'" in capsys.readouterr().err


# ----------------------------------------------------------------------------- docs
@pytest.mark.parametrize("module", ["", ".model", ".window", ".result", ".fit"])
def test_module_examples_run(module):
    import doctest
    import importlib

    mod = importlib.import_module("overact_pin.identification" + module)
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0 and result.attempted >= 1


def test_window_mask_ends_at_the_first_drop_below_the_running_peak():
    from overact_pin.identification.window import window_mask

    along = np.array([0.2, 0.6, 1.0, 0.95, 0.85, 1.0])
    tk = TS * np.arange(along.size)
    assert window_mask(0.9, along, tk, ts=TS).tolist() == [True] * 4 + [False] * 2
    assert window_mask((0.01, 0.04), along, tk, ts=TS).tolist() == [False, True, True, True,
                                                                 False, False]
