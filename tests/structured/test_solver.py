"""The solver's small QP and proximal bundle step against scipy and closed forms."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from overact_pin.structured.solver import proximal_step, standard_qp


@pytest.mark.parametrize("seed", range(6))
def test_standard_qp_matches_slsqp(seed):
    gen = np.random.default_rng(seed)
    n = 6 + seed
    G = gen.normal(size=(n, 2))  # rank-2 Q, as the dual of a 2-parameter bundle step
    Q, f = G @ G.T, 0.1 * gen.normal(size=n)
    z0 = np.zeros(n)
    z0[0] = 1.0
    z = standard_qp(Q, f, np.ones((1, n)), np.array([1.0]), z0)
    ref = minimize(lambda v: 0.5 * v @ Q @ v - f @ v, np.full(n, 1.0 / n), method="SLSQP",
                   bounds=[(0, None)] * n,
                   constraints=[{"type": "eq", "fun": lambda v: v.sum() - 1.0}],
                   options={"ftol": 1e-14})
    assert z.min() >= 0.0 and z.sum() == pytest.approx(1.0, abs=1e-12)
    assert 0.5 * z @ Q @ z - f @ z <= ref.fun + 1e-12


def test_proximal_step_follows_the_valley_of_a_kink():
    """max(f1, f2) with f1 = f2 at x and gradients (1, 1), (-1, 1): the descent direction is
    the min-norm element (0, 1) of their hull; the step is -tau (0, 1) (unit scale)."""
    x = np.zeros(2)
    soft = [(0.0, np.array([1.0, 1.0])), (0.0, np.array([-1.0, 1.0]))]
    d, pred = proximal_step(soft, [], 0.0, 1.0, 0.1, x, np.ones(2), np.full(2, -5.0),
                            np.full(2, 5.0))
    np.testing.assert_allclose(d, [0.0, -0.1], atol=1e-12)
    assert pred == pytest.approx(0.1, rel=1e-12)  # model: max(d1 + d2, -d1 + d2) = -0.1


def test_proximal_step_respects_an_active_hard_cut():
    """A hard cut at its target blocks the soft descent direction when mu is large."""
    x = np.zeros(2)
    soft = [(0.0, np.array([0.0, 1.0]))]
    hard = [(1.0, np.array([0.0, -1.0]))]  # h = 1 = target: moving down in x2 violates it
    d, _ = proximal_step(soft, hard, 100.0, 1.0, 0.1, x, np.ones(2), np.full(2, -5.0),
                         np.full(2, 5.0))
    np.testing.assert_allclose(d, [0.0, 0.0], atol=1e-9)  # the dual ridge: ~1e-11
