"""DelayMargin as a requirement: against a closed form, python-control's margins, a delayed loop."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from scipy.optimize import brentq

from overact_pin.exceptions import InvalidInput
from overact_pin.structured import PI, DelayMargin, Gain, Sensitivity, tune_structured
from overact_pin.structured.engine import Engine
from overact_pin.structured.interconnect import Interconnection
from overact_pin.structured.problem import StructuredProblem


def _closed_form(k):
    """L = k / (s (s + 1)): |L| = 1 at w^2 (w^2 + 1) = k^2; PM = pi/2 - atan(w); DM = PM / w."""
    w = math.sqrt((-1.0 + math.sqrt(1.0 + 4.0 * k * k)) / 2.0)
    return (math.pi / 2 - math.atan(w)) / w


def _loop(block):
    G = control.tf([1.0], [1.0, 1.0, 0.0], inputs="u", outputs="y")
    return [G, control.summing_junction(["r", "-y"], "e"), block]


@pytest.mark.parametrize("k", [0.5, 2.0, 8.0])
def test_sampled_and_certified_values_match_the_closed_form(k):
    systems = _loop(Gain("K", "e", "u", initial=[[k]]))
    net = Interconnection(systems[:2], [systems[2]], inputs=["r"], points=["y"])
    spec = DelayMargin("y", min_delay=0.1).compile(net)
    ev = Engine(net, [spec]).evaluate(np.array([k]))
    assert ev.values[0, 0] == pytest.approx(0.1 / _closed_form(k), rel=1e-10)
    cert = StructuredProblem(systems, [DelayMargin("y", min_delay=0.1)], inputs=["r"],
                             points=["y"]).certify(np.array([k]))
    assert cert.values[0, 0] == pytest.approx(0.1 / _closed_form(k), rel=1e-12)
    assert cert.cross[0, 0] == pytest.approx(cert.values[0, 0], rel=1e-10)  # the sampled one


def test_hard_delay_margin_is_met_and_the_delayed_loop_is_stable():
    """PI on 10 / (s (s + 10)), best S under a delay margin of 0.25 s; then the exact delay:
    python-control's phase margin gives the same DM, and the characteristic equation
    1 + L(jw) e^{-jw theta} has its first imaginary-axis root at theta = DM."""
    s = control.tf("s")
    G = control.tf([10.0], [1.0, 10.0, 0.0], inputs="u", outputs="y")
    res = tune_structured(
        [G, control.summing_junction(["r", "-y"], "e"), PI("K", "e", "u", kp=5.0, ki=6.0)],
        [Sensitivity("y", max_gain=s**2 / (s**2 + 4.2 * s + 9)),
         DelayMargin("y", min_delay=0.25, hard=True)],
        inputs=["r"], points=["y"], n_starts=2)
    assert res.feasible
    dm = 0.25 / res.values[1, 0]
    assert dm >= 0.25 * (1 - 1e-9)
    assert dm == pytest.approx(0.25, rel=1e-3)  # it binds: the best S alone has DM = 0.18 s
    kp, ki = res.x
    L = control.tf([10.0 * kp, 10.0 * ki], [1.0, 10.0, 0.0, 0.0])
    _, pm, _, _, wgc, _ = control.stability_margins(L)  # gm, pm, sm, wpc, wgc, wms
    assert dm == pytest.approx(math.radians(pm) / wgc, rel=1e-6)

    def mag(w):
        s_ = 1j * w
        return abs(10.0 * (kp + ki / s_) / (s_ * (s_ + 10.0))) - 1.0

    wc = brentq(mag, 1e-3, 1e3, xtol=1e-14)
    s_ = 1j * wc
    theta = (np.angle(10.0 * (kp + ki / s_) / (s_ * (s_ + 10.0))) + math.pi) % (2 * math.pi) / wc
    assert dm == pytest.approx(theta, rel=1e-10)


def test_invalid_delay_margin():
    net = Interconnection(_loop(PI("K", "e", "u"))[:2], [PI("K", "e", "u")], inputs=["r"],
                          points=["y"])
    with pytest.raises(InvalidInput, match="min_delay"):
        DelayMargin("y", min_delay=0.0).compile(net)
    with pytest.raises(InvalidInput, match="expected one SISO analysis point"):
        DelayMargin(("y", "y"), min_delay=0.1).compile(net)
