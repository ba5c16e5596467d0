"""The engine's sampled closed loops against closed forms, at every frequency of the grid."""

from __future__ import annotations

import control
import numpy as np
import pytest

from overact_pin.structured.blocks import PI
from overact_pin.structured.engine import Engine
from overact_pin.structured.interconnect import Interconnection
from overact_pin.structured.requirements import ComplementarySensitivity, Sensitivity

T1 = T2 = 10.0
XI, WD = 0.7, 3.0
# At kp = 5.1, ki = 9 / 1.42 the even parts of the numerator and denominator of S / S_des are
# proportional (ratio 1.42) and the odd parts equal: |S / S_des| <= 1.42 with equality at
# omega = 0 and omega^2 = 51, so the H-infinity norm is exactly 1.42.
KP, KI = 5.1, 9.0 / 1.42


def _net():
    G = control.tf([T1], [1.0, T2, 0.0], inputs="u", outputs="y")
    return Interconnection([G, control.summing_junction(["r", "-y"], "e")],
                           [PI("K", "e", "u")], inputs=["r"], points=["y"])


def _loop(w):
    s = 1j * w
    return T1 / (s * (s + T2)) * (KP + KI / s)


def test_sensitivity_and_complementary_sensitivity_to_rounding_at_every_frequency():
    """Both forms of the closed loop are needed: at 1e-6 rad/s |L| ~ 1e12 (S = 1 - L/(1+L)
    would lose 12 digits), at 1e4 rad/s |L| ~ 1e-7 (T = 1 - S would lose 7)."""
    net = _net()
    w = np.logspace(-6, 4, 301)
    s = 1j * w
    specs = [Sensitivity("y").compile(net), ComplementarySensitivity("y").compile(net)]
    eng = Engine(net, specs, w)
    x = np.array([KP, KI])
    L = _loop(w)
    S = np.abs(eng.transfer(x, 0)[0, :, 0, 0])
    T = np.abs(eng.transfer(x, 1)[0, :, 0, 0])
    np.testing.assert_allclose(S, np.abs(1.0 / (1.0 + L)), rtol=1e-12)
    np.testing.assert_allclose(T, np.abs(L / (1.0 + L)), rtol=1e-12)
    assert S[0] < 1e-11 and T[-1] < 1e-6  # the ranges where a single form fails
    assert np.all(np.isfinite(s))


def test_weighted_sensitivity_peak_at_dc_is_exact():
    """||S / S_des|| = 1.42 exactly (module constants); the sampled value is a lower bound.

    The plateau is sampled down to 3e-6 rad/s, where it is within 2e-9 of its DC value; the
    LFT form alone gave 1.4200058 there (a sampled value above the norm).
    """
    s = control.tf("s")
    net = _net()
    spec = Sensitivity("y", max_gain=s**2 / (s**2 + 2 * XI * WD * s + WD**2)).compile(net)
    ev = Engine(net, [spec]).evaluate(np.array([KP, KI]))
    assert ev.stable
    assert ev.values[0, 0] == pytest.approx(1.42, rel=1e-8)
    assert ev.values[0, 0] <= 1.42 * (1 + 1e-14)
