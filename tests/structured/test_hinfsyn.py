"""Full-order tuning against python-control's hinfsyn optimum (slow)."""

from __future__ import annotations

import control
import numpy as np
import pytest
from _bisection import random_stable

from overact_pin.structured import StateSpaceBlock, WeightedGain, tune_structured


def generalized_plant(seed):
    """Random stable P: w (2) and u (1) -> z (2) and y (1), D12 = [0; 1], D21 = [0, 1]."""
    rng = np.random.default_rng(seed)
    n = 3
    A, B, C, _ = random_stable(rng, n, 3, 3)
    D = np.zeros((3, 3))
    D[1, 2] = 1.0  # z2 sees u
    D[2, 1] = 1.0  # y sees w2
    D[0, 0] = 0.0
    return control.ss(A, B, C, D, inputs=["w1", "w2", "u"], outputs=["z1", "z2", "y"])


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(5))
def test_full_order_reaches_hinfsyn(seed):
    P = generalized_plant(seed)
    _, _, gam, _ = control.hinfsyn(P, 1, 1)
    res = tune_structured([P, StateSpaceBlock("K", "y", "u", n_states=3, rng=seed)],
                          [WeightedGain(("w1", "w2"), ("z1", "z2"))], inputs=["w1", "w2"],
                          n_starts=4, rng=seed)
    assert res.feasible
    assert res.soft_value >= gam * (1 - 1e-6)  # a structured design cannot beat the optimum
    assert res.soft_value <= 1.1 * gam
