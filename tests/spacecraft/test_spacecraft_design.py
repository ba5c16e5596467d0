"""The attitude PD from the structured tuner: requirements on a denser grid than tuned on
(checked independently with python-control frequency responses), and the slews complete."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from overact_pin.exceptions import InvalidInput
from overact_pin.spacecraft import Slew, SRDitherSteering, simulate_slew
from overact_pin.spacecraft.design import (
    GAIN_MARGIN_DB,
    PHASE_MARGIN_DEG,
    design_attitude_pd,
    design_from_identification,
    sensitivity_template,
)
from overact_pin.spacecraft.identify import identify_steering
from overact_pin.spacecraft.slew import singular_slew

#: The stated requirement on the soft sensitivity objective (measured γ = 1.012).
GAMMA_REQUIRED = 1.05


@pytest.fixture(scope="module")
def design(sc):
    ident = identify_steering(sc, SRDitherSteering(h0=sc.h0), n_directions=6)
    return design_from_identification(ident, sc.total_inertia(sc.configuration()))


def test_design_is_feasible_over_the_identified_box(design):
    assert design.feasible
    assert 99.0 < design.t2_bounds[0] <= design.t2_bounds[1] < 101.0
    assert 0.0 < design.c_max < 0.02
    assert design.gamma < GAMMA_REQUIRED
    assert design.coupling <= 1.0 and design.margins <= 1.0
    kp, kd = design.controller.kp, design.controller.kd
    np.testing.assert_allclose(np.array(kp) / np.array(design.inertia), design.kp_hat)
    np.testing.assert_allclose(np.array(kd) / np.array(design.inertia), design.kd_hat)
    assert design.result.model_labels and len(design.result.model_labels) == 27   # 3 per axis


def test_requirements_hold_on_a_denser_grid(design):
    """5 points per axis (125 models; tuned on 2, certified on 3), evaluated from the
    transfer functions written here with python-control, on a dense frequency grid."""
    kp, kd = design.kp_hat, design.kd_hat
    w = np.logspace(-3, 4, 3000)
    s = 1j * w
    template = np.abs(control.frequency_response(sensitivity_template(design.omega_d,
                                                                      design.zeta), w)
                      .magnitude).ravel()
    worst = 0.0
    for t1 in np.linspace(*design.t1_bounds, 5):
        for t2 in np.linspace(*design.t2_bounds, 5):
            for rho in np.linspace(*design.inertia_range, 5):
                p_theta = t1 / ((s + t2) * rho * s**2)          # u -> θ
                S = (1 + kd * s * p_theta) / (1 + kd * s * p_theta + kp * p_theta)
                worst = max(worst, float(np.max(np.abs(S) / template)))
                C = (kp + kd * s) / (rho * s**2)
                T_wz = (t1 * C + t2) / (s + t2 + t1 * C)
                assert np.max(np.abs(T_wz)) < 1.0 / design.c_max
                L = control.tf([t1 * kd, t1 * kp], [rho, rho * t2, 0.0, 0.0])
                gm, pm, _, _ = control.stability_margins(L)[:4]
                assert 20 * math.log10(gm) >= GAIN_MARGIN_DB and pm >= PHASE_MARGIN_DEG
                poles = control.feedback(L, 1).poles()
                assert np.all(poles.real < 0)
    assert worst < GAMMA_REQUIRED
    assert worst == pytest.approx(design.gamma, rel=0.02)


#: Completion statement: measured 17.33 s (30°) and 18.78 s (singular) with the SR dither
#: (the robust design is better damped than the default ω_n = 0.4, ζ = 0.9 PD: 14.20 / 15.91 s).
DESIGNED_SLEW_TIME = 20.0


@pytest.mark.parametrize(("which", "measured"), [("30deg", 17.33), ("singular", 18.78)])
def test_slews_complete_with_the_designed_controller(sc, design, which, measured):
    slew = Slew((1.0, 0.0, 0.0), math.radians(30.0)) if which == "30deg" else singular_slew()
    res = simulate_slew(sc, SRDitherSteering(h0=sc.h0), slew, duration=25.0,
                        controller=design.controller)
    assert res.completed and res.slew_time < DESIGNED_SLEW_TIME
    assert res.slew_time == pytest.approx(measured, abs=0.05)
    assert res.final_error_deg < 0.02                 # measured 0.003° / 0.005° at 25 s
    assert res.controller == design.controller.describe()


@pytest.mark.parametrize(("args", "match"), [
    (((10.0, 5.0), (1.0, 2.0), 0.1), "t1_bounds"),
    (((1.0, 2.0), (1.0, 2.0), 1.0), "c_max"),
])
def test_bad_input(args, match):
    with pytest.raises(InvalidInput, match=match):
        design_attitude_pd(*args, np.eye(3))


def test_responses_match_the_tuners_values_at_the_vertices(design):
    """The design's own |S|, |T_wz| (from the gains alone, for loaded designs and Fig 11)
    give the tuner's certified γ and coupling on the box's vertices."""
    w = np.logspace(-4, 4, 20000)
    S, T = design.responses(w)
    template = np.abs(sensitivity_template(design.omega_d, design.zeta)(1j * w))
    res = design.result
    row = {label: i for i, label in enumerate(res.labels)}
    vertex = [k for k, m in enumerate(res.model_labels)
              if m["t1"] in design.t1_bounds and m["t2"] in design.t2_bounds
              and m["rho"] in design.inertia_range]
    assert len(vertex) == 8
    np.testing.assert_allclose(np.sort((S / template).max(axis=1)),
                               np.sort(res.values[row["S at y"], vertex]), rtol=1e-5)
    np.testing.assert_allclose(np.sort(design.c_max * T.max(axis=1)),
                               np.sort(res.values[row["coupling"], vertex]), rtol=1e-5)


def test_save_load_round_trip(design, tmp_path):
    from overact_pin.exceptions import CheckpointError
    from overact_pin.spacecraft.design import AttitudeDesign

    design.save(tmp_path / "design")
    back = AttitudeDesign.load(tmp_path / "design.json")
    assert back == design   # every field but the tuner's result (compared below)
    np.testing.assert_array_equal(back.result.x, design.result.x)
    fig = back.plot()
    assert len(fig.axes) == 2
    import matplotlib.pyplot as plt

    plt.close(fig)
    (tmp_path / "design.json").write_text('{"format": 1, "kind": "SlewResult"}')
    with pytest.raises(CheckpointError, match="expected an 'AttitudeDesign'"):
        AttitudeDesign.load(tmp_path / "design")
