"""The typed Health record every allocator reports, and its stability verdict."""

from __future__ import annotations

import math

import numpy as np
import pytest

from overact_pin.allocators import EKFParams, Health, available_allocators, make_allocator

ALLOCATORS = available_allocators()


def test_verdict_table():
    lo = np.array([1e-3, 1e-20, np.nan, 1e-3, 1e-3, -1.0])
    hi = np.array([1.0, 1.0, 1.0, 2e3, 1.0, 1.0])
    fin = np.array([True, True, True, True, False, True])
    h = Health(p_eig_min=lo, p_eig_max=hi, finite=fin)
    bound = np.array([1e3, 1e3, 1e3, 1e3, 1e3, np.nan])
    # fine, ill-conditioned, NaN, grown past the bound, non-finite state, not positive definite
    assert h.verdict(bound, 1e12).tolist() == [True, False, False, False, False, False]
    # a NaN bound is no bound; a certified row passes the eigenvalue part, not finiteness
    cert = Health(p_eig_min=np.full(2, np.nan), p_eig_max=np.full(2, np.nan),
                  finite=np.array([True, False]), certified=np.array([True, True]))
    assert cert.verdict(np.full(2, np.nan), 1e12).tolist() == [True, False]
    assert Health(p_eig_min=np.ones(1), p_eig_max=np.full(1, 5e3)).verdict(
        np.full(1, np.nan), 1e12).tolist() == [True]


def test_empty_and_partial_records():
    assert Health.empty().verdict(np.ones(3), 1e12) is None
    assert Health.from_record({}) is Health.empty()
    only_finite = Health.from_record({"finite": [True, False], "kappa": [0.0, 0.0]})
    assert not only_finite.has_eigenvalues
    assert only_finite.verdict(np.ones(2), 1e12).tolist() == [True, False]


@pytest.mark.parametrize("name", ALLOCATORS)
def test_every_allocator_reports_health(planar, q0, name):
    alloc = make_allocator(name, planar)
    alloc.reset(q0)
    alloc.step(q0, np.array([0.1, 0.0]))
    batch = alloc.batched(3)
    Q = np.tile(q0, (3, 1))
    batch.reset(Q)
    batch.step(Q, np.tile([0.1, 0.0], (3, 1)), planar.kinematics_batch(Q))
    single, rows = alloc.health(), batch.health()
    assert isinstance(single, Health) and isinstance(rows, Health)
    if name == "ekf":
        assert single.has_eigenvalues and rows.has_eigenvalues
        assert single.p_eig_min.shape == (1,) and rows.p_eig_min.shape == (3,)
        np.testing.assert_allclose(rows.p_eig_min, single.p_eig_min[0], rtol=1e-12)
        assert rows.verdict(np.full(3, 1e3), 1e12).all()
    else:
        assert single == Health.empty() and rows == Health.empty()


def test_screened_health_gives_the_same_verdict(planar, q0):
    params = [EKFParams(), EKFParams.tied(1e2, 1e-12, 1e-6, 1e-14, 1e-8, 2.5e-3, n=3, m=2)] * 2
    batch = make_allocator("ekf", planar).batched(4, params=params,
                                                   eigenvalues_every_step=False)
    Q = np.tile(q0, (4, 1))
    batch.reset(Q)
    for _ in range(20):
        batch.step(Q, np.tile([0.3, 0.1], (4, 1)), planar.kinematics_batch(Q))
    bound = 1e3 * np.array([p.covariance_scale() for p in batch.params])
    screened = batch.health(bound=bound, cond_limit=1e12)
    full = batch.health()
    assert screened.certified is not None and screened.certified.any()
    np.testing.assert_array_equal(screened.verdict(bound, 1e12), full.verdict(bound, 1e12))


def test_covariance_scale():
    assert math.isnan(make_allocator("pinv", _planar()).params.covariance_scale())
    p = EKFParams.tied(1e-4, 1e-6, 1e-6, 1e-8, 1e-8, 2.5e-3, n=3, m=2)
    assert p.covariance_scale() == 1e-4
    assert p.replace(p0=(0.5,) * 8).covariance_scale() == 0.5


def _planar():
    from overact_pin import Robot

    return Robot.planar_3r()
