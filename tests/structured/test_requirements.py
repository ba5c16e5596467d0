"""Requirements: values against closed forms, python-control's disk margins, invalid input."""

from __future__ import annotations

import control
import numpy as np
import pytest

from overact_pin.exceptions import InvalidInput, OveractError, UnknownName
from overact_pin.structured import (
    PI,
    ComplementarySensitivity,
    Margins,
    Poles,
    Sensitivity,
    Tracking,
    WeightedGain,
    disk_alpha,
)
from overact_pin.structured.problem import StructuredProblem

G = control.tf([10.0], [1.0, 10.0, 0.0], inputs="u", outputs="y")
ERR = control.summing_junction(["r", "-y"], "e")
KP, KI = 3.0, 2.0
W = np.logspace(-3, 4, 40001)


def problem(reqs):
    return StructuredProblem([G, ERR, PI("K", "e", "u", kp=KP, ki=KI)], reqs, inputs=["r"],
                             points=["u", "y"])


def loop():
    return control.tf([KP, KI], [1.0, 0.0]) * control.tf([10.0], [1.0, 10.0, 0.0])


@pytest.mark.parametrize("skew", [0.0, 1.0, -1.0, 0.5])
def test_margins_agree_with_control_disk_margins(skew):
    prob = problem([Margins("u", disk_margin=0.5, skew=skew)])
    value = prob.certify(prob.initial).values[0, 0]
    dm, _, _ = control.disk_margins(loop(), W, skew=skew)
    assert 0.5 / value == pytest.approx(dm, rel=1e-5)  # value = alpha0 / DM


def test_disk_alpha_closed_forms():
    a = disk_alpha(6.0, None)
    g = 10 ** (6 / 20)
    assert (2 + a) / (2 - a) == pytest.approx(g)
    assert 2 * np.degrees(np.arctan(disk_alpha(None, 45.0) / 2)) == pytest.approx(45.0)


def test_sensitivity_tracking_gain_poles_values():
    s = control.tf("s")
    L = loop()
    S, T = 1 / (1 + L), L / (1 + L)
    tmpl = 2 * s / (s + 1)
    reqs = [Sensitivity("y", max_gain=tmpl, name="S"), ComplementarySensitivity("y", bound=2.0),
            Tracking("r", "y", response_time=0.5, dc_error=0.01, peak_error=1.5),
            WeightedGain("r", "u", weight_out=0.5, bound=3.0), Poles(min_decay=0.5,
                                                                     min_damping=0.6)]
    cert = problem(reqs).certify(np.array([KP, KI]))
    mag = lambda h: np.abs(h(1j * W))  # noqa: E731
    wb = 4.0
    E = control.tf([1.5, wb * 0.01], [1.0, wb])
    expected = [(mag(S) / mag(tmpl)).max(), mag(T).max() / 2.0, (mag(S) / mag(E)).max(),
                0.5 * mag(control.tf([KP, KI], [1.0, 0.0]) * S).max() / 3.0]
    for i, e in enumerate(expected):
        assert cert.values[i, 0] == pytest.approx(e, rel=1e-6), reqs[i].label
    p = control.feedback(L).poles()
    zeta = -p.real / np.abs(p)
    assert cert.values[4, 0] == pytest.approx(max((0.5 / -p.real).max(), (0.6 / zeta).max()))


BAD = [
    (lambda: problem([Sensitivity("q")]), UnknownName, r"S at q.*unknown signal 'q'"),
    (lambda: problem([WeightedGain("r", "zz")]), UnknownName, r"unknown signal 'zz'"),
    (lambda: problem([WeightedGain("nope", "y")]), UnknownName, r"unknown signal 'nope'"),
    (lambda: problem([WeightedGain("r", "y", bound=-1.0)]), InvalidInput, r"bound = -1.0"),
    (lambda: problem([Margins("u")]), InvalidInput, r"no margin given"),
    (lambda: problem([Margins("u", gain_margin=6.0, skew=0.5)]), InvalidInput, r"skew"),
    (lambda: problem([Poles(min_decay=2.0, max_frequency=1.0)]), InvalidInput,
     r"contradictory"),
    (lambda: problem([Poles()]), InvalidInput, r"no limit"),
    (lambda: problem([Tracking("r", "y", dc_error=0.5, peak_error=0.1)]), InvalidInput,
     r"dc_error = 0.5 >= peak_error"),
    (lambda: problem([Sensitivity("y", max_gain=control.tf([1.0], [1.0, 1.0]))]), InvalidInput,
     r"biproper"),
    (lambda: problem([WeightedGain("r", "y", weight_out=control.tf([[[1.0], [1.0]]],
                                                                    [[[1.0, 1.0], [1.0, 2.0]]]))]),
     InvalidInput, r"dimension mismatch"),
    (lambda: problem([]), InvalidInput, r"no requirement"),
    (lambda: problem(["S"]), InvalidInput, r"requirements\[0\] = 'S' is not a Requirement"),
    (lambda: problem([Sensitivity("y"), Sensitivity("y")]), InvalidInput, r"repeat"),
]


@pytest.mark.parametrize(("make", "error", "match"), BAD)
def test_invalid_requirements(make, error, match):
    with pytest.raises(error, match=match) as err:
        make()
    assert isinstance(err.value, OveractError)
