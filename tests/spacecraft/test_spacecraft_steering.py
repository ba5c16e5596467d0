"""Steering laws: pseudo-inverse, SR inverse with dither, allocator adapter; the scalar
cluster closed forms against systems.cmg's."""

from __future__ import annotations

import numpy as np
import pytest

from overact_pin.allocators.sr_dither import SRDitherParams, sr_dither_rates
from overact_pin.exceptions import InvalidInput
from overact_pin.spacecraft.cluster import det3, momentum_and_jacobian
from overact_pin.spacecraft.steering import (
    AllocatorSteering,
    PseudoInverse,
    SRDitherSteering,
    as_steering_law,
)
from overact_pin.systems import cmg

ELLIPTIC = np.deg2rad([-90.0, 0.0, 90.0, 0.0])


def test_scalar_closed_forms_match_systems_cmg():
    rng = np.random.default_rng(0)
    for beta in (cmg.DEFAULT_BETA, 0.4):
        for d in rng.uniform(-2 * np.pi, 2 * np.pi, (200, 4)):
            h, A = momentum_and_jacobian(d, beta=beta, h0=1.7)
            np.testing.assert_allclose(h, cmg.momentum(d, beta=beta, h0=1.7), atol=1e-15)
            np.testing.assert_allclose(A, cmg.momentum_jacobian(d, beta=beta, h0=1.7),
                                       atol=1e-15)
            M = A @ A.T
            assert det3(M) == pytest.approx(np.linalg.det(M), rel=1e-9, abs=1e-12)


def test_pinv_inverts_away_from_singularities():
    rng = np.random.default_rng(1)
    law = PseudoInverse(h0=2.0)
    for d in rng.uniform(-np.pi, np.pi, (50, 4)):
        hd = rng.normal(size=3)
        A = cmg.momentum_jacobian(d, h0=2.0)
        rates = law(d, hd, 0.0)
        np.testing.assert_allclose(A @ rates, hd, atol=1e-9 * max(1, np.abs(rates).max()))
        np.testing.assert_allclose(rates, np.linalg.pinv(A) @ hd, rtol=1e-8, atol=1e-10)


def test_pinv_blows_up_at_the_elliptic_singularity():
    """Along x (the singular direction) the pseudo-inverse asks for ~1e16 rad/s."""
    rates = PseudoInverse()(ELLIPTIC, np.array([0.5, 0.0, 0.0]), 0.0)
    assert np.abs(rates).max() > 1e10
    assert np.abs(rates[[1, 3]]).max() < 1e-12     # (δ1, δ3) only: stays on the symmetric path


def test_sr_dither_is_sr_dither_rates_on_normalised_momentum():
    rng = np.random.default_rng(2)
    h0 = 1.3
    params = SRDitherParams(lambda0=0.02, mu=5.0)
    law = SRDitherSteering(h0=h0, params=params)
    # random configurations, and near the elliptic singularity (λ at its largest)
    deltas = np.r_[rng.uniform(-np.pi, np.pi, (20, 4)),
                   ELLIPTIC + 1e-4 * rng.normal(size=(10, 4)), ELLIPTIC[None]]
    for d in deltas:
        hd, t = rng.normal(size=3), float(rng.uniform(0, 10))
        ref = sr_dither_rates(cmg.momentum_jacobian(d), hd / h0, t, lambda0=0.02, mu=5.0,
                              eps0=0.01, omega=np.pi / 2, phases=np.array([0, np.pi / 2, np.pi]))
        # one law (sr_dither_rates), two momentum Jacobians (the cluster's, systems.cmg's):
        # round-off of a system whose condition number reaches ~1e2 / λ
        np.testing.assert_allclose(law(d, hd, t), ref, rtol=1e-11,
                                   atol=1e-12 * np.abs(ref).max())


def test_sr_dither_leaves_the_elliptic_singularity():
    """At the elliptic singularity with ḣ_d along x the SR-dither moves δ2, δ4 (the pinv
    never does); at t = 1 s the dither is on."""
    rates = SRDitherSteering()(ELLIPTIC, np.array([0.5, 0.0, 0.0]), 1.0)
    assert np.all(np.isfinite(rates)) and np.abs(rates[[1, 3]]).max() > 1e-3


class PinvAllocator:
    """A duck-typed allocator: step(q, ydot_d) on the gimbal angles, with reset."""

    name = "stub"

    def __init__(self):
        self.resets = []

    def reset(self, q0):
        self.resets.append(np.array(q0))

    def step(self, q, ydot_d):
        return np.linalg.pinv(cmg.momentum_jacobian(q)) @ ydot_d


def test_allocator_adapter():
    alloc = PinvAllocator()
    law = as_steering_law(alloc)
    assert isinstance(law, AllocatorSteering) and law.name == "stub"
    law.reset(np.zeros(4))
    assert len(alloc.resets) == 1
    d = np.array([0.1, 0.2, 0.3, 0.4])
    np.testing.assert_allclose(law(d, np.array([0.1, 0.0, 0.2]), 0.0),
                               PseudoInverse()(d, np.array([0.1, 0.0, 0.2]), 0.0), atol=1e-12)
    plain = PseudoInverse()
    assert as_steering_law(plain) is plain


def test_bad_laws():
    with pytest.raises(InvalidInput, match="neither callable"):
        as_steering_law(42)
    with pytest.raises(InvalidInput, match="no step"):
        AllocatorSteering(object())
    with pytest.raises(InvalidInput, match="eps0"):
        SRDitherSteering(params=SRDitherParams(eps0=0.6))
    with pytest.raises(InvalidInput, match="phases"):
        SRDitherSteering(params=SRDitherParams(phases=(0.0, 1.0)))
