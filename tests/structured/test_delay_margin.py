"""Delay margin: closed form, python-control's stability_margins, and the exact delay on -1."""

import math

import control
import numpy as np
import pytest

from overact_pin.exceptions import InvalidInput, UnknownName
from overact_pin.structured import PI, ModelSet, Sensitivity, delay_margin, tune_structured
from overact_pin.structured.delay_margin import loop_delay_margin
from overact_pin.structured.result import StructuredResult

W = np.geomspace(1e-3, 1e3, 400)


@pytest.mark.parametrize("k", [0.5, 2.0, 30.0])
def test_integrator_loop_closed_form(k):
    # L = k/s: S = s/(s + k), crossover k, phase margin 90 deg, delay margin pi/(2k)
    dm, wc, pm = loop_delay_margin(np.array([[-k]]), np.array([[1.0]]), np.array([[-k]]),
                                   np.array([[1.0]]), W)
    assert wc == pytest.approx(k, rel=1e-12)
    assert pm == pytest.approx(90.0, rel=1e-12)
    assert dm == pytest.approx(math.pi / (2 * k), rel=1e-12)


def test_no_crossover_is_infinite():
    # L = 0.5 / (s + 1) never reaches |L| = 1: S = (s + 1)/(s + 1.5)
    dm, wc, pm = loop_delay_margin(np.array([[-1.5]]), np.array([[1.0]]), np.array([[-0.5]]),
                                   np.array([[1.0]]), W)
    assert dm == math.inf and math.isnan(wc) and math.isnan(pm)


@pytest.fixture(scope="module")
def tuned():
    plants = ModelSet([control.tf([t1], [1.0, t2, 0.0], inputs="u", outputs="y")
                       for t1, t2 in ((8.0, 8.0), (12.0, 8.0), (10.0, 12.0))])
    s = control.tf("s")
    return tune_structured([plants, control.summing_junction(["r", "-y"], "e"),
                            PI("K", "e", "u")],
                           [Sensitivity("y", max_gain=s**2 / (s**2 + 4.2 * s + 9))],
                           inputs=["r"], points=["y"], n_starts=1)


def test_against_stability_margins_and_the_exact_delay(tuned):
    dm = delay_margin(tuned, "y")
    K = control.tf(tuned.blocks["K"])
    for j, (t1, t2) in enumerate(((8.0, 8.0), (12.0, 8.0), (10.0, 12.0))):
        L = control.tf([t1], [1.0, t2, 0.0]) * K
        _, pm, _, _, wgc, _ = control.stability_margins(L)
        assert dm.crossover[j] == pytest.approx(wgc, rel=1e-8)
        assert dm.phase_margin[j] == pytest.approx(pm, rel=1e-8)
        assert dm.delay[j] == pytest.approx(math.radians(pm) / wgc, rel=1e-8)
        # frequency-exact: with the delay DM the crossover lands exactly on -1
        wc = dm.crossover[j]
        Lc = complex(L(1j * wc)) * np.exp(-1j * wc * dm.delay[j])
        assert abs(1.0 + Lc) < 1e-9
        # and a slightly smaller delay keeps 1 + L e^{-jw theta} away from 0 on a dense grid
        w = np.geomspace(1e-2, 1e2, 20001)
        Lw = np.array([complex(v) for v in L(1j * w)])
        assert np.min(np.abs(1.0 + Lw * np.exp(-1j * w * 0.99 * dm.delay[j]))) > 1e-3
    assert dm.worst_model == int(np.argmin(dm.delay))


def test_bad_input(tuned, tmp_path):
    with pytest.raises(UnknownName, match="nope"):
        delay_margin(tuned, "nope")
    with pytest.raises(InvalidInput, match="omega"):
        delay_margin(tuned, "y", omega=[1.0])
    loaded = StructuredResult.load(tuned.save(tmp_path / "r"))
    with pytest.raises(InvalidInput, match="no problem attached"):
        delay_margin(loaded, "y")
