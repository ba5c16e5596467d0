"""Steering laws side by side on the singular slew: table, figure, bad input."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
import pytest

from overact_pin.exceptions import InvalidInput
from overact_pin.spacecraft import PseudoInverse, singular_slew
from overact_pin.spacecraft.compare import COLUMNS, compare_slews

#: Completion statement of the singular slew (default PD, 22 s, pointing tolerance 0.1°):
#: measured SR dither 15.91 s, EKF 18.46 s (default parameters, numpy EKF step; the compiled
#: single step gave 14.38 s before main restricted it to planar arms); pinv never completes.
SINGULAR_SLEW_TIME = 20.0
SINGULAR_FINAL_ERROR_DEG = 0.1


@pytest.fixture(scope="module")
def singular(sc):
    return compare_slews(sc, ["pinv", "sr_dither", "ekf"], singular_slew(), duration=22.0)


def test_singular_slew_pinv_stalls_ekf_and_sr_dither_complete(singular):
    """Issue 14: the pseudo-inverse loop stalls at the gimbal-rate limit; the EKF (registry
    allocator on Robot.cmg_pyramid, through AllocatorSteering) and the SR-dither loops
    complete within the stated time and pointing error."""
    pinv = singular.result("pinv")
    assert pinv.raw_rate_max.max() > 1e10 and pinv.saturation_fraction > 0.95
    assert not pinv.completed and pinv.final_error_deg > 28.0
    for name in ("sr_dither", "ekf"):
        res = singular.result(name)
        assert res.completed and res.slew_time < SINGULAR_SLEW_TIME, name
        assert res.final_error_deg < SINGULAR_FINAL_ERROR_DEG, name
        assert res.max_gimbal_rate <= 1.01 * res.rate_limit, name
        assert res.det_aat[-1] > 0.05, name           # it left the singularity
    assert singular.result("ekf").slew_time == pytest.approx(18.46, abs=0.05)


def test_registry_sr_dither_is_the_scalar_law(sc):
    """The package's SRDither allocator on Robot.cmg_pyramid and the steering law give the
    same slew through the singularity (the first 3 s): one law (sr_dither_rates), fed the
    momentum Jacobian of Pinocchio's model vs the cluster's closed form."""
    both = compare_slews(sc, ["sr_dither", "allocator:sr_dither"], singular_slew(),
                         duration=3.0)
    a, b = both.result("sr_dither"), both.result("allocator:sr_dither")
    assert a.det_aat[0] < 1e-20 < 0.01 < a.det_aat[-1]
    np.testing.assert_allclose(a.attitude, b.attitude, atol=1e-9)
    np.testing.assert_allclose(a.delta, b.delta, atol=1e-8)


def test_rows_are_the_runs(singular):
    rows = singular.rows()
    assert [r["steering"] for r in rows] == ["pinv", "sr_dither", "ekf"]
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
    assert len(lines) == 5 and lines[0].startswith("| steering | completed | slew_time [s]")
    assert "| pinv | no | — |" in lines[2] and "| sr_dither | yes | 15.9 |" in lines[3]
    fig = singular.plot()
    assert len(fig.axes) == 4 and len(fig.axes[0].get_lines()) == 3 + 1   # + tolerance
    plt.close(fig)


def test_bad_input(sc, singular):
    with pytest.raises(InvalidInput, match="at least one"):
        compare_slews(sc, [], singular_slew())
    with pytest.raises(InvalidInput, match="repeat a name"):
        compare_slews(sc, ["pinv", PseudoInverse()], singular_slew())
    with pytest.raises(InvalidInput, match="no run named 'dls'"):
        singular.result("dls")
