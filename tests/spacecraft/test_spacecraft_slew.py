"""Rest-to-rest slews on the full multibody dynamics: the nominal 30° slew, the slew through
the elliptic singularity (pinv stalls, SR dither completes), results, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from overact_pin.exceptions import CheckpointError, InvalidInput, SolverError, UnknownName
from overact_pin.spacecraft import (
    PseudoInverse,
    Slew,
    SlewResult,
    SRDitherSteering,
    simulate_slew,
    singular_slew,
)
from overact_pin.spacecraft.slew import settling_time
from overact_pin.systems import cmg

#: Completion statements of the tests below (pointing tolerance 0.1°, default PD ω_n = 0.4).
NOMINAL_SLEW_TIME = 16.0   # measured 14.20 s for both laws
SINGULAR_SLEW_TIME = 18.0  # measured 15.91 s (SR dither)


@pytest.fixture(scope="module")
def singular_runs(sc):
    slew = singular_slew()
    return {law.name: simulate_slew(sc, law, slew, duration=20.0)
            for law in (PseudoInverse(h0=sc.h0), SRDitherSteering(h0=sc.h0))}


@pytest.mark.parametrize("law", ["pinv", "sr_dither"])
def test_nominal_30_degree_slew_completes(sc, law):
    steer = PseudoInverse(h0=sc.h0) if law == "pinv" else SRDitherSteering(h0=sc.h0)
    res = simulate_slew(sc, steer, Slew([1.0, 0.0, 0.0], math.radians(30.0)), duration=20.0)
    assert res.pointing_error_deg[0] == pytest.approx(30.0)
    assert res.completed and res.slew_time < NOMINAL_SLEW_TIME
    assert res.slew_time == pytest.approx(14.20, abs=0.015)   # the figure in attitude.py
    assert np.abs(res.tau_d).max() == pytest.approx(0.835, abs=0.005)
    # ḣ_d = −τ_d − ω × h at every sample (h from the closed form at the measured δ)
    h = cmg.momentum(res.delta[:-1], h0=1.0)
    np.testing.assert_allclose(res.hdot_d, -res.tau_d - np.cross(res.omega[:-1], h),
                               atol=1e-14)
    assert res.final_error_deg < 0.05                     # measured 0.034° at 20 s
    assert np.linalg.norm(res.omega[-1]) < 2e-4          # rest to rest (1.1e-4 rad/s)
    assert not res.saturated.any() and res.max_gimbal_rate < cmg.GIMBAL_RATE_LIMIT
    assert res.min_det_aat > 0.5                          # far from singular
    assert res.max_torque_error < 1e-6                    # pinv 2e-16, SR dither 3e-7 [N m]
    # the cluster absorbed the bus's momentum: H stays 0 (started at rest, h = 0)
    assert res.momentum_drift < 1e-8                      # measured 2.6e-10 N m s


def test_singular_slew_pinv_stalls(singular_runs):
    res = singular_runs["pinv"]
    assert res.min_det_aat < 1e-20                        # starts at the singularity
    assert res.raw_rate_max.max() > 1e10                 # asks for ~1e16 rad/s ...
    assert res.saturation_fraction > 0.95                # ... limited at every sample
    sat = res.delta_dot_cmd[res.saturated]                # scaled down to the limit
    np.testing.assert_allclose(np.abs(sat).max(axis=1), cmg.GIMBAL_RATE_LIMIT, rtol=1e-12)
    assert np.all(np.abs(res.delta_dot_cmd) <= cmg.GIMBAL_RATE_LIMIT * (1 + 1e-12))
    assert not res.completed and res.final_error_deg > 28.0   # and the bus does not turn
    assert res.max_torque_error > 0.5                    # the demand is not delivered [N m]


def test_singular_slew_sr_dither_completes(singular_runs):
    res = singular_runs["sr_dither"]
    assert res.completed and res.slew_time < SINGULAR_SLEW_TIME
    assert res.slew_time == pytest.approx(15.91, abs=0.015)
    assert res.final_error_deg < 0.06                     # measured 0.046° at 20 s
    assert res.det_aat[-1] > 0.1                          # 0.19: it left the singularity
    assert res.max_gimbal_rate <= cmg.GIMBAL_RATE_LIMIT * 1.01
    assert res.momentum_drift_relative < 1e-9            # default dopri5: 2.7e-10 over 60 s


def test_allocator_object_is_driven_like_the_law(sc):
    class Stub:
        name = "stub_pinv"

        def step(self, q, ydot_d):
            return PseudoInverse(h0=sc.h0)(q, ydot_d, 0.0)

    slew = Slew([0.0, 1.0, 1.0], 0.3)
    a = simulate_slew(sc, Stub(), slew, duration=0.5)
    b = simulate_slew(sc, PseudoInverse(h0=sc.h0), slew, duration=0.5)
    assert a.steering == "stub_pinv"
    np.testing.assert_array_equal(a.attitude, b.attitude)


def test_save_load_and_plot(singular_runs, tmp_path):
    res = singular_runs["sr_dither"]
    path = res.save(tmp_path / "slew")
    back = SlewResult.load(path)
    np.testing.assert_array_equal(back.det_aat, res.det_aat)
    assert back.saturated.dtype == bool and back.slew_time == res.slew_time
    other = singular_runs["pinv"]
    loaded = SlewResult.load(other.save(tmp_path / "pinv"))
    assert math.isnan(loaded.slew_time)
    fig = res.plot(other)
    assert len(fig.axes) == 4
    with pytest.raises(CheckpointError):
        SlewResult.load(tmp_path / "missing")


def test_settling_time():
    t = np.arange(5.0)
    assert settling_time(t, np.array([5, 3, 0.05, 0.2, 0.01]), 0.1) == 4.0
    assert settling_time(t, np.array([5, 3, 0.05, 0.02, 0.01]), 0.1) == 2.0
    assert math.isnan(settling_time(t, np.array([5, 3, 2, 1, 0.5]), 0.1))


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"axis": (0.0, 0.0, 0.0), "angle": 0.5}, r"axis = \(0, 0, 0\) has zero length"),
    ({"axis": (1.0, 0.0, 0.0), "angle": 3.2}, r"angle = 3.2 rad, expected 0 <= angle <= pi"),
    ({"axis": (1.0, 0.0, 0.0), "angle": -0.1}, r"angle = -0.1 rad"),
    ({"axis": (1.0, 0.0, 0.0), "angle": float("nan")}, "angle = nan"),
    ({"axis": (1.0, 0.0), "angle": 0.5}, r"axis has shape \(2,\)"),
    ({"axis": (1.0, 0.0, 0.0), "angle": 0.5, "delta0": (0.0, 0.0)}, "delta0"),
    ({"axis": (1.0, 0.0, 0.0), "angle": 0.5, "attitude0": (0, 0, 0, 0)}, "attitude0"),
])
def test_bad_slews(kwargs, match):
    with pytest.raises(InvalidInput, match=match) as err:
        Slew(**kwargs)
    assert isinstance(err.value, ValueError)


def test_pi_is_allowed():
    assert Slew((0, 0, 1), math.pi).angle == math.pi


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"duration": 0.0}, InvalidInput, "duration"),
    ({"rate_limit": -1.0}, InvalidInput, "rate_limit"),
    ({"integrator": "euler"}, UnknownName, "integrator 'euler'"),
    ({"kw": 0.0}, InvalidInput, "kw"),
])
def test_bad_simulation_settings(sc, kwargs, error, match):
    with pytest.raises(error, match=match):
        simulate_slew(sc, PseudoInverse(), Slew((1, 0, 0), 0.1), **kwargs)


def test_non_finite_law_output(sc):
    with pytest.raises(SolverError, match="4 finite gimbal rates"):
        simulate_slew(sc, lambda d, h, t: np.full(4, np.nan), Slew((1, 0, 0), 0.1),
                      duration=0.1)
