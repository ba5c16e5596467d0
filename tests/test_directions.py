"""Deterministic evenly spread unit directions for any output dimension."""

from __future__ import annotations

import numpy as np
import pytest

from overact_pin.directions import unit_directions
from overact_pin.exceptions import InvalidInput
from overact_pin.maneuvers import ManeuverSuite, sample_directions


@pytest.mark.parametrize("m", [1, 2, 3, 4, 6])
@pytest.mark.parametrize("n", [1, 7, 36])
def test_unit_norm_and_determinism(m, n):
    d = unit_directions(m, n)
    assert d.shape == (n, m) and d.dtype == np.float64
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-15)
    assert np.array_equal(d, unit_directions(m, n))


@pytest.mark.parametrize("m", [1, 2, 3])
@pytest.mark.parametrize("n", [1, 4, 36, 50])
def test_same_as_todays_suite(m, n):
    assert np.array_equal(unit_directions(m, n), sample_directions(m, n))


def test_planar_suite_directions_bit_for_bit():
    assert np.array_equal(unit_directions(2, 36), ManeuverSuite().directions(2))
    theta = 2.0 * np.pi * np.arange(36) / 36
    assert np.array_equal(unit_directions(2, 36)[:, 0], np.cos(theta))


def _spread(d, rng):
    G = d @ d.T
    np.fill_diagonal(G, -2.0)
    min_dist = float(np.sqrt(2.0 - 2.0 * G.max(axis=1)).min())
    probes = rng.normal(size=(20_000, d.shape[1]))
    probes /= np.linalg.norm(probes, axis=1, keepdims=True)
    covering = float(np.degrees(np.arccos(np.clip((probes @ d.T).max(axis=1), -1, 1)).max()))
    return min_dist, covering, float(np.linalg.norm(d.mean(axis=0)))


@pytest.mark.parametrize(
    ("m", "n", "min_dist", "covering", "mean"),
    # measured: (3, 36) 0.515, 25.5°, 0.004; (3, 200) 0.219, 10.6°; (4, 200) 0.403, 21°;
    # (6, 200) 0.663, 37°; random points would have min distances ~10× smaller
    [(3, 36, 0.45, 30.0, 0.01), (3, 200, 0.2, 12.0, 0.005), (4, 36, 0.6, 45.0, 0.01),
     (4, 200, 0.35, 25.0, 0.005), (6, 200, 0.6, 42.0, 0.005)],
)
def test_spread(m, n, min_dist, covering, mean):
    got = _spread(unit_directions(m, n), np.random.default_rng(0))
    assert got[0] > min_dist and got[1] < covering and got[2] < mean, got


def test_better_than_random():
    rng = np.random.default_rng(1)
    r = rng.normal(size=(200, 3))
    r /= np.linalg.norm(r, axis=1, keepdims=True)
    assert _spread(unit_directions(3, 200), rng)[0] > 3 * _spread(r, rng)[0]


@pytest.mark.parametrize(("m", "n"), [(0, 4), (2, 0), (2.5, 4), (True, 4)])
def test_bad_input(m, n):
    with pytest.raises(InvalidInput):
        unit_directions(m, n)


def test_docstring_examples():
    import doctest

    from overact_pin import directions

    result = doctest.testmod(directions, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0 and result.attempted >= 3
