"""Identification of steering + gimbal loops with the package's method (m = 3)."""

from __future__ import annotations

import numpy as np
import pytest

from overact_pin.exceptions import InvalidInput
from overact_pin.spacecraft import PseudoInverse, SRDitherSteering
from overact_pin.spacecraft.cluster import momentum_and_jacobian
from overact_pin.spacecraft.identify import identify_steering, steering_step_responses


@pytest.mark.parametrize("kw", [100.0, 40.0])
def test_identified_lag_is_the_gimbal_loops(sc, kw):
    """t2 is the rate-loop gain k_w (the physics, independent of the fit), t1/t2 = 1 (the
    steering law inverts A), coupling small away from singularities."""
    ident = identify_steering(sc, SRDitherSteering(h0=sc.h0), n_directions=4, kw=kw,
                              duration=5.0 / kw + 0.1)
    assert ident.m == 3 and ident.n_directions == 8
    assert ident.t2_bounds[0] > 0.97 * kw and ident.t2_bounds[1] < 1.03 * kw
    assert ident.static_gain == pytest.approx(1.0, abs=0.01)
    assert ident.c_max_all < 0.02          # measured 0.007 at k_w = 100


def test_step_responses_are_the_cluster_momentum(sc):
    law = PseudoInverse(h0=sc.h0)
    res = steering_step_responses(sc, law, n_directions=2, duration=0.2,
                                  delta0s=[(0.4, -0.2, 0.3, 0.1)])
    assert res.y.shape == (2, 21, 3) and res.allocator == "pinv"
    np.testing.assert_array_equal(res.y[:, 0], 0.0)
    # after the 10 ms lag, h moves at V along d: (y_K − y_k0)/(t_K − t_k0) ≈ V d
    rate = (res.y[:, -1] - res.y[:, 5]) / (res.t[-1] - res.t[5])
    np.testing.assert_allclose(rate, res.suite.speed * res.directions, atol=2e-3)
    assert np.all(res.deviation_deg < 1.0)
    h0 = momentum_and_jacobian(np.array([0.4, -0.2, 0.3, 0.1]), beta=sc.beta, h0=sc.h0)[0]
    assert np.linalg.norm(h0) == pytest.approx(0.5, abs=0.01)


def test_bad_input(sc):
    with pytest.raises(InvalidInput, match="amplitude"):
        steering_step_responses(sc, PseudoInverse(), amplitude=0.0)
    with pytest.raises(InvalidInput, match="delta0"):
        steering_step_responses(sc, PseudoInverse(), delta0s=[(0.0, 0.0)])
