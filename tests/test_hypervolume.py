"""The own 2-D hypervolume against pymoo's indicator and a brute-force grid count."""

import numpy as np
import pytest
from pymoo.indicators.hv import HV

from overact_pin.exceptions import InvalidInput
from overact_pin.tuning import common_reference, hypervolume


@pytest.mark.parametrize("seed", range(5))
def test_hypervolume_matches_pymoo(seed):
    rng = np.random.default_rng(seed)
    points = rng.random((30, 2)) * [10.0, 3.0]
    ref = np.array([9.0, 2.5])  # some points are beyond the reference: they add nothing
    assert hypervolume(points, ref) == pytest.approx(HV(ref_point=ref)(points), rel=1e-12)


def test_hypervolume_matches_a_grid_count():
    points = np.array([[1.0, 3.0], [2.0, 1.0], [2.5, 2.5], [3.0, 0.5]])
    ref = (4.0, 4.0)
    # cell centres of a fine grid: dominated if some point is <= in both criteria
    h = 1e-3
    x, y = np.meshgrid(np.arange(h / 2, 4.0, h), np.arange(h / 2, 4.0, h))
    cells = np.stack([x.ravel(), y.ravel()], axis=1)
    dominated = np.any(np.all(points[None, :, :] <= cells[:, None, :], axis=2), axis=1)
    assert hypervolume(points, ref) == pytest.approx(dominated.sum() * h * h, abs=1e-2)
    assert hypervolume(points, ref) == pytest.approx(3 * 1 + 2 * 2 + 1 * 0.5)


def test_empty_and_outside_fronts_have_no_volume():
    assert hypervolume(np.empty((0, 2)), (1.0, 1.0)) == 0.0
    assert hypervolume([[2.0, 0.5]], (1.0, 1.0)) == 0.0


def test_common_reference_is_beyond_every_front():
    fronts = [np.array([[1.0, 3.0], [2.0, 1.0]]), np.array([[0.5, 4.0]])]
    ref = common_reference(fronts)
    np.testing.assert_allclose(ref, [2.15, 4.3])
    for f in fronts:
        assert np.all(f < ref)


@pytest.mark.parametrize("call, match", [
    (lambda: hypervolume([[1.0, np.nan]], (2.0, 2.0)), "points"),
    (lambda: hypervolume([[1.0, 1.0]], (2.0,)), "reference"),
    (lambda: common_reference([]), "no front point"),
    (lambda: common_reference([[[1.0, 1.0]]], margin=-1.0), "margin"),
])
def test_invalid_hypervolume_inputs(call, match):
    with pytest.raises(InvalidInput, match=match):
        call()
