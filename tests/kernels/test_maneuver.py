"""The compiled manoeuvre batch against open_loop.evaluate_batch (planar arm, EKF).

Agreement of the criteria is 1e-10 where the manoeuvres are numerically well posed. Some
settings of the search space are not: a manoeuvre that passes near a singularity amplifies
round-off exponentially (×≈4 per step, seen in the trajectories), so two correct
implementations with different summation orders separate. The numpy batched and reference
paths of ``open_loop`` themselves disagree there (266 of 1440 rows by more than 1e-10 for 40
random individuals, up to tens of degrees): the random-population test compares the kernel's
disagreement with that yardstick, measured in the same test.
"""

from __future__ import annotations

import numpy as np
import pytest

from overact_pin import Robot
from overact_pin.allocators import EKFParams
from overact_pin.exceptions import InvalidInput, RobotModelError
from overact_pin.kernels import maneuver
from overact_pin.maneuvers import ManeuverSuite
from overact_pin.open_loop import evaluate_batch, evaluate_open_loop
from overact_pin.tuning import SearchSpace

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def suite() -> ManeuverSuite:
    return ManeuverSuite(n_directions=36)


def test_well_posed_individuals_to_1e_10(planar: Robot, suite: ManeuverSuite) -> None:
    space = SearchSpace.default(planar)
    params = [EKFParams(), EKFParams(kappa=False), space.to_params(space.center),
              EKFParams(kappa_exponent=3.0, kappa_gain=300.0)]
    ev = evaluate_batch(planar, params, suite, backend="numpy")
    kv = maneuver.evaluate_planar_batch(planar, params, suite, workers=2)
    assert np.abs(kv.criteria - ev.criteria).max() <= 1e-10
    assert np.abs(kv.deviation_deg - ev.deviation_deg).max() <= 1e-10
    np.testing.assert_array_equal(kv.time_to_saturation, ev.time_to_saturation)
    np.testing.assert_array_equal(kv.feasible, ev.feasible)
    np.testing.assert_array_equal(kv.reached, ev.reached)


def test_workers_do_not_change_results(planar: Robot, suite: ManeuverSuite) -> None:
    params = [EKFParams(), EKFParams(kappa_exponent=2.0)]
    a = maneuver.evaluate_planar_batch(planar, params, suite, workers=1)
    b = maneuver.evaluate_planar_batch(planar, params, suite, workers=2)
    np.testing.assert_array_equal(a.criteria, b.criteria)
    np.testing.assert_array_equal(a.deviation_deg, b.deviation_deg)


def test_random_population_against_the_numpy_spread(planar: Robot) -> None:
    suite = ManeuverSuite(n_directions=12)
    space = SearchSpace.default(planar)
    rng = np.random.default_rng(0)
    lo, hi = np.asarray(space.lower), np.asarray(space.upper)
    params = [space.to_params(g) for g in lo + (hi - lo) * rng.uniform(size=(16, space.size))]
    ev = evaluate_batch(planar, params, suite, backend="numpy")
    kv = maneuver.evaluate_planar_batch(planar, params, suite)
    ref = np.array([evaluate_open_loop(planar, p, suite, method="reference").deviation_deg
                    for p in params])
    d_kernel = np.abs(kv.deviation_deg - ev.deviation_deg)
    d_numpy = np.abs(ref - ev.deviation_deg)
    bad_kernel, bad_numpy = int((d_kernel > 1e-10).sum()), int((d_numpy > 1e-10).sum())
    assert bad_kernel <= 1.5 * bad_numpy + 2, (bad_kernel, bad_numpy)
    # and by how much: within 10 × numpy's own spread, plus 1e-9 deg for round-off on entries
    # where numpy agrees with itself (measured: at most 1.07e-10 where the spread is 1.3e-12;
    # up to 0.436 deg where the spread is 0.436 deg)
    excess = d_kernel - (10.0 * d_numpy + 1e-9)
    assert excess.max() <= 0.0, (np.unravel_index(excess.argmax(), excess.shape), excess.max())
    # the chosen individual (feasible, minimum deviation) is the same
    dev_n = np.where(ev.feasible, ev.criteria[:, 0], np.inf)
    dev_k = np.where(kv.feasible, kv.criteria[:, 0], np.inf)
    assert int(np.argmin(dev_k)) == int(np.argmin(dev_n))
    np.testing.assert_array_equal(kv.feasible, ev.feasible)


def test_rejects_bad_input(planar: Robot, panda: Robot, suite: ManeuverSuite) -> None:
    with pytest.raises(InvalidInput, match="params_list is empty"):
        maneuver.evaluate_planar_batch(planar, [], suite)
    with pytest.raises(InvalidInput, match="expected EKFParams"):
        maneuver.evaluate_planar_batch(planar, [object()], suite)  # type: ignore[list-item]
    with pytest.raises(RobotModelError, match="not a planar arm"):
        maneuver.evaluate_planar_batch(panda, [EKFParams()], ManeuverSuite.for_robot(panda))
