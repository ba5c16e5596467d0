"""Steering laws side by side on the singular slew: table, figure, bad input."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
import pytest

from overact_pin.exceptions import InvalidInput
from overact_pin.spacecraft import PseudoInverse, build_spacecraft, singular_slew
from overact_pin.spacecraft.compare import COLUMNS, compare_slews


@pytest.fixture(scope="module")
def sc():
    return build_spacecraft()


@pytest.fixture(scope="module")
def singular(sc):
    return compare_slews(sc, ["pinv", "sr_dither"], singular_slew(), duration=20.0)


def test_rows_are_the_runs(singular):
    rows = singular.rows()
    assert [r["steering"] for r in rows] == ["pinv", "sr_dither"]
    assert set(rows[0]) == {c for c, _ in COLUMNS}
    pinv, sr = singular.result("pinv"), singular.result("sr_dither")
    assert rows[1]["slew_time"] == sr.slew_time and rows[1]["completed"]
    assert not rows[0]["completed"] and math.isnan(rows[0]["slew_time"])
    assert rows[0]["rms_torque_error"] == pytest.approx(
        float(np.sqrt(np.mean(pinv.torque_error**2))))
    assert rows[0]["saturation_fraction"] > 0.95 > rows[1]["saturation_fraction"]


def test_table_and_figure(singular):
    text = singular.table()
    lines = text.splitlines()
    assert len(lines) == 4 and lines[0].startswith("| steering | completed | slew_time [s]")
    assert "| pinv | no | — |" in lines[2] and "| sr_dither | yes | 15.9 |" in lines[3]
    fig = singular.plot()
    assert len(fig.axes) == 4
    plt.close(fig)


def test_bad_input(sc, singular):
    with pytest.raises(InvalidInput, match="at least one"):
        compare_slews(sc, [], singular_slew())
    with pytest.raises(InvalidInput, match="repeat a name"):
        compare_slews(sc, ["pinv", PseudoInverse()], singular_slew())
    with pytest.raises(InvalidInput, match="no run named 'ekf'"):
        singular.result("ekf")
