"""The batched box-QP solver: against brute force, against DAQP (qpsolvers), edge cases."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from overact_pin.allocators.box_qp import kkt_residual, solve_box_qp

qpsolvers = pytest.importorskip("qpsolvers")
pytest.importorskip("daqp")


def _problems(rng, B, n, m):
    """Damped least squares of the ``"qp"`` allocator: P = JᵀJ + ρI, c = −Jᵀẏ, boxes.

    Rows 0–9 % get random asymmetric boxes (possibly excluding 0), 10–20 % an infinite first
    variable, 20–25 % a fixed last variable (lo = hi); commands up to 30× the box (saturated).
    """
    J = rng.normal(size=(B, m, n)) * rng.uniform(0.01, 2.0, size=(B, 1, 1))
    rho = 10.0 ** rng.uniform(-6, -1, size=B)
    P = np.einsum("bki,bkj->bij", J, J) + rho[:, None, None] * np.eye(n)
    y = rng.normal(size=(B, m)) * 10.0 ** rng.uniform(-2, 1.5, size=(B, 1))
    c = -np.einsum("bki,bk->bi", J, y)
    vmax = rng.uniform(0.3, 3.0, size=(B, n))
    lo, hi = -vmax, vmax.copy()
    k1, k2, k3 = B // 10, B // 5, B // 4
    lo[:k1] = rng.uniform(-1.0, 0.5, size=(k1, n))
    hi[:k1] = lo[:k1] + rng.uniform(0.0, 1.0, size=(k1, n))
    lo[k1:k2, 0], hi[k1:k2, 0] = -np.inf, np.inf
    hi[k2:k3, -1] = lo[k2:k3, -1]
    return P, c, lo, hi


def _brute_force(P, c, lo, hi):
    """The minimiser of one box QP by enumerating every active set (3^n: free, lower, upper).

    The optimum is the minimiser of the objective with its active bounds fixed; among the
    feasible candidates of all 3^n sets it is the one of lowest cost.
    """
    n = len(c)
    best, best_cost = None, np.inf
    for pattern in itertools.product((0, 1, 2), repeat=n):
        x = np.zeros(n)
        fixed = np.array(pattern) > 0
        bound = np.where(np.array(pattern) == 1, lo, hi)
        if not np.all(np.isfinite(bound[fixed])):
            continue
        x[fixed] = bound[fixed]
        free = ~fixed
        if free.any():
            x[free] = np.linalg.solve(P[np.ix_(free, free)],
                                      -(c[free] + P[np.ix_(free, fixed)] @ x[fixed]))
        if np.all(x >= lo - 1e-12) and np.all(x <= hi + 1e-12):
            cost = 0.5 * x @ P @ x + c @ x
            if cost < best_cost:
                best, best_cost = x, cost
    return best


@pytest.mark.parametrize("n, m", [(1, 1), (2, 1), (3, 2), (3, 3), (4, 2)])
def test_equals_brute_force_enumeration_of_the_active_sets(n, m):
    rng = np.random.default_rng(n * 10 + m)
    P, c, lo, hi = _problems(rng, 400, n, m)
    res = solve_box_qp(P, c, lo, hi)
    assert res.converged.all()
    ref = np.array([_brute_force(P[b], c[b], lo[b], hi[b]) for b in range(len(c))])
    scale = 1.0 + np.abs(ref).max(axis=1, keepdims=True)
    np.testing.assert_allclose(res.x / scale, ref / scale, rtol=0, atol=1e-9)
    active = res.at_lower | res.at_upper
    assert active.any(axis=1).mean() > 0.3  # many rows really have active bounds


@pytest.mark.parametrize("n, m", [(3, 2), (7, 3), (7, 6), (12, 6)])
def test_kkt_and_distance_to_daqp(n, m):
    """Optimality to round-off (KKT residual ≤ 1e-12 of the gradient's scale, bounds met
    exactly); DAQP's solution (its own primal/dual residuals checked through qpsolvers'
    Solution) within 1e-7 of ours, and the same active set where DAQP's multiplier is clear."""
    rng = np.random.default_rng(n + 100 * m)
    B = 500
    P, c, lo, hi = _problems(rng, B, n, m)
    res = solve_box_qp(P, c, lo, hi)
    assert res.converged.all()
    assert np.all((res.x >= lo) & (res.x <= hi))
    scale = np.abs(c).max(axis=1) + np.abs(P).max(axis=(1, 2)) * np.abs(res.x).sum(axis=1)
    assert np.all(kkt_residual(P, c, lo, hi, res.x) <= 1e-12 * np.maximum(scale, 1.0))
    n_active = 0
    for b in range(B):
        sol = qpsolvers.solve_problem(qpsolvers.Problem(P[b], c[b], lb=lo[b], ub=hi[b]),
                                      solver="daqp")
        assert sol.found
        assert sol.primal_residual() < 1e-8 and sol.dual_residual() < 1e-6
        err = np.abs(res.x[b] - sol.x).max() / (1.0 + np.abs(sol.x).max())
        assert err < 1e-7, (b, res.x[b], sol.x)
        clear = (np.abs(sol.z_box) > 1e-6) & (lo[b] < hi[b])  # a fixed variable: either
        np.testing.assert_array_equal(res.at_lower[b][clear], (sol.z_box < 0)[clear])
        np.testing.assert_array_equal(res.at_upper[b][clear], (sol.z_box > 0)[clear])
        n_active += int(clear.any())
    assert n_active > 0.3 * B


def test_inactive_rows_are_the_unconstrained_solve():
    rng = np.random.default_rng(1)
    P, c, _, _ = _problems(rng, 50, 3, 2)
    lo, hi = np.full((50, 3), -np.inf), np.full((50, 3), np.inf)
    res = solve_box_qp(P, c, lo, hi)
    np.testing.assert_array_equal(res.x, np.linalg.solve(P, -c[..., None])[..., 0])
    assert res.converged.all() and not res.iterations.any()


def test_a_row_gives_the_same_bits_alone_or_in_any_stack():
    """Needed by the tuning's replay (issue 15: the same criteria to 1e-12): a row's answer
    may not depend on the other rows of its stack."""
    rng = np.random.default_rng(2)
    P, c, lo, hi = _problems(rng, 300, 3, 2)
    whole = solve_box_qp(P, c, lo, hi).x
    for b in (0, 17, 150, 299):
        alone = solve_box_qp(P[b:b + 1], c[b:b + 1], lo[b:b + 1], hi[b:b + 1]).x
        np.testing.assert_array_equal(alone[0], whole[b])
    perm = rng.permutation(300)
    np.testing.assert_array_equal(solve_box_qp(P[perm], c[perm], lo[perm], hi[perm]).x,
                                  whole[perm])


def test_fixed_variables_stay_at_their_value():
    rng = np.random.default_rng(3)
    P, c, lo, hi = _problems(rng, 100, 3, 2)
    lo[:, 1] = hi[:, 1] = 0.25
    res = solve_box_qp(P, c, lo, hi)
    assert res.converged.all()
    np.testing.assert_array_equal(res.x[:, 1], 0.25)
    ref = np.array([_brute_force(P[b], c[b], lo[b], hi[b]) for b in range(100)])
    np.testing.assert_allclose(res.x, ref, atol=1e-9)


def test_iteration_limit_reports_the_unproven_rows():
    """With no active-set iteration allowed, rows with a bound are not proven optimal (but
    feasible); rows without are."""
    rng = np.random.default_rng(4)
    P, c, lo, hi = _problems(rng, 200, 3, 2)
    full = solve_box_qp(P, c, lo, hi)
    capped = solve_box_qp(P, c, lo, hi, max_iter=0)
    needs = full.iterations > 0
    assert needs.any() and (~needs).any()
    np.testing.assert_array_equal(capped.converged, ~needs)
    assert np.all((capped.x >= lo) & (capped.x <= hi))
    np.testing.assert_array_equal(capped.x[~needs], full.x[~needs])


def test_empty_stack():
    res = solve_box_qp(np.zeros((0, 2, 2)), np.zeros((0, 2)), np.zeros((0, 2)),
                       np.zeros((0, 2)))
    assert res.x.shape == (0, 2) and res.converged.shape == (0,)


def test_kkt_residual_sees_a_wrong_point():
    P, c = np.eye(2)[None], np.array([[-2.0, 0.5]])  # optimum in [-1, 1]²: (1, -0.5)
    lo, hi = np.full((1, 2), -1.0), np.full((1, 2), 1.0)
    assert kkt_residual(P, c, lo, hi, np.array([[1.0, -0.5]]))[0] == 0.0
    assert kkt_residual(P, c, lo, hi, np.array([[0.5, -0.5]]))[0] == pytest.approx(1.5)
    assert kkt_residual(P, c, lo, hi, np.array([[-1.0, -0.5]]))[0] == pytest.approx(3.0)
    assert kkt_residual(P, c, lo, hi, np.array([[1.5, -0.5]]))[0] == pytest.approx(0.5)


def test_a_non_finite_row_is_reported_and_leaves_the_others_alone():
    rng = np.random.default_rng(7)
    P, c, lo, hi = _problems(rng, 20, 3, 2)
    clean = solve_box_qp(P, c, lo, hi)
    P[3, 0, 0], c[11, 1] = np.nan, np.inf
    res = solve_box_qp(P, c, lo, hi)
    bad = np.isin(np.arange(20), [3, 11])
    assert not res.converged[bad].any() and res.converged[~bad].all()
    np.testing.assert_array_equal(res.x[~bad], clean.x[~bad])
