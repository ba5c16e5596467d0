"""Singularity-robust inverse with dither (Wie, Bailey & Heiberg 2001), built directly."""

from __future__ import annotations

import math

import numpy as np
import pytest

from overact_pin.allocators.pinv import PseudoInverse
from overact_pin.allocators.sr_dither import (
    SRDither,
    SRDitherParams,
    default_phases,
    dither_matrix,
    offdiagonal_pairs,
    sr_dither_rates,
)
from overact_pin.exceptions import InvalidInput, UnknownName


def test_dither_matrix_structure():
    # m = 3: Wie's E = [[1, ε3, ε2], [ε3, 1, ε1], [ε2, ε1, 1]], ε_i = ε0 sin(ωt + φ_i)
    t, eps0, omega = 0.7, 0.05, math.pi / 2
    ph = np.array(default_phases(3))
    np.testing.assert_allclose(ph, [0.0, math.pi / 2, math.pi])
    e1, e2, e3 = eps0 * np.sin(omega * t + ph)
    np.testing.assert_allclose(dither_matrix(t, 3, eps0=eps0, omega=omega, phases=ph),
                               [[1, e3, e2], [e3, 1, e1], [e2, e1, 1]], atol=1e-16)
    # m = 2: one off-diagonal; m = 1: E = 1
    E2 = dither_matrix(t, 2, eps0=eps0, omega=omega, phases=np.array([0.3]))
    np.testing.assert_allclose(E2, [[1, eps0 * np.sin(omega * t + 0.3)]] * 1 +
                               [[eps0 * np.sin(omega * t + 0.3), 1]], atol=1e-16)
    assert dither_matrix(t, 1, eps0=eps0, omega=omega, phases=np.zeros(0)).tolist() == [[1.0]]
    assert offdiagonal_pairs(2) == [(0, 1)]
    assert len(offdiagonal_pairs(4)) == 6 and len(set(offdiagonal_pairs(4))) == 6
    for m in (2, 3, 4, 5):  # distinct phases mod 2π
        ph = np.mod(default_phases(m), 2 * np.pi)
        assert len(ph) == m * (m - 1) // 2 and len(set(np.round(ph, 12))) == len(ph)


def test_closed_form_single_step(planar, q0):
    p = SRDitherParams(lambda0=0.02, mu=3.0, eps0=0.1, omega=2.0, phases=(0.4,))
    alloc = SRDither(planar, params=p)
    u = np.array([0.3, -0.2])
    for k in range(3):  # t = k ts
        qdot = alloc.step(q0, u)
        J = planar.jacobian(q0)
        M = J @ J.T
        lam = 0.02 * math.exp(-3.0 * np.linalg.det(M))
        eps = 0.1 * math.sin(2.0 * k * 0.01 + 0.4)
        E = np.array([[1.0, eps], [eps, 1.0]])
        np.testing.assert_allclose(qdot, J.T @ np.linalg.solve(M + lam * E, u), atol=1e-14)
    alloc.reset(q0)  # the clock restarts
    J = planar.jacobian(q0)
    lam = 0.02 * math.exp(-3.0 * np.linalg.det(J @ J.T))
    E0 = np.array([[1.0, 0.1 * math.sin(0.4)], [0.1 * math.sin(0.4), 1.0]])
    np.testing.assert_allclose(alloc.step(q0, u), J.T @ np.linalg.solve(J @ J.T + lam * E0, u),
                               atol=1e-14)


def test_tracks_away_from_singularities(planar, q0, panda):
    """λ = λ0 exp(−μ det) → 0 for large μ: J q̇ = ẏ_d."""
    for robot, q in ((planar, q0), (panda, np.full(7, 0.3))):
        u = np.linspace(0.2, -0.1, robot.m)
        alloc = SRDither(robot, mu=1e6)
        np.testing.assert_allclose(robot.jacobian(q) @ alloc.step(q, u), u, atol=1e-12)
        # the defaults: a small, bounded error ≤ λ0 / σ_min² of ‖u‖ (λE ≈ λ0 I)
        err = robot.jacobian(q) @ SRDither(robot).step(q, u) - u
        s_min = np.linalg.svd(robot.jacobian(q), compute_uv=False)[-1]
        assert np.linalg.norm(err) <= 1.1 * 0.01 / s_min**2 * np.linalg.norm(u)


def test_leaves_the_stretched_singularity_where_pinv_is_stuck(planar):
    """Planar arm stretched (q = 0), inward command −0.1 m/s along the lost direction x.

    The paper's defaults are scaled for momentum in h0 = 1 N·m·s; on this boundary singularity
    of an arm (det JJᵀ in m⁴) the dither first drifts along y, and the arm folds after ~3 s.
    """
    q0, u, ts = np.zeros(3), np.array([-0.1, 0.0]), 0.01
    moved = {}
    for name, alloc in (("pinv", PseudoInverse(planar)), ("sr", SRDither(planar, eps0=0.0)),
                        ("sr_dither", SRDither(planar))):
        q = q0.copy()
        alloc.reset(q)
        for k in range(500):
            q = q + ts * alloc.step(q, u)
            if k == 99:
                moved[name, 1] = planar.output(q) - planar.output(q0)
        moved[name, 5] = planar.output(q) - planar.output(q0)
    for name in ("pinv", "sr"):
        assert np.abs(moved[name, 5]).max() < 1e-15
    # measured: after 1 s (−3.0e-7, 6.5e-4) m, after 5 s (−0.167, 0.0038) m
    np.testing.assert_allclose(moved["sr_dither", 1], [-2.978e-7, 6.508e-4], rtol=1e-3)
    np.testing.assert_allclose(moved["sr_dither", 5], [-0.1674, 0.00384], rtol=2e-3)


@pytest.mark.parametrize("robot_name", ["planar", "panda"])
def test_batch_and_loop_reference_agree(robot_name, request):
    robot = request.getfixturevalue(robot_name)
    rng = np.random.default_rng(0)
    B = 4
    params = [SRDitherParams(lambda0=0.01 * (1 + b), mu=5.0 * b, eps0=0.02 * b,
                             omega=1.0 + b) for b in range(B)]
    alloc = SRDither(robot)
    batch, loop = alloc.batched(B, params), alloc.loop_batch(B, params)
    Q = rng.uniform(-1, 1, (B, robot.n))
    batch.reset(Q)
    loop.reset(Q)
    for step in range(5):
        U = rng.normal(size=(Q.shape[0], robot.m))
        out_b = batch.step(Q, U, robot.kinematics_batch(Q))
        out_l = loop.step(Q, U, robot.kinematics_batch(Q))
        np.testing.assert_allclose(out_b, out_l, rtol=1e-11, atol=1e-12)
        Q = Q + 0.01 * out_b
        if step == 2:  # a row is dropped: the others keep their parameters and clock
            mask = np.array([True, False, True, True])
            batch.keep(mask)
            loop.keep(mask)
            Q = Q[mask]
    assert batch.size == 3


def test_phases_resolved_per_robot(planar, panda):
    assert SRDither(planar).params.phases == (0.0,)
    assert SRDither(panda).params.phases == (0.0, math.pi / 2, math.pi)
    with pytest.raises(InvalidInput, match=r"phases has 1 entries, expected m\(m - 1\)/2 = 3"):
        SRDither(panda, phases=(0.1,))
    with pytest.raises(InvalidInput, match="eps0 = 0.6, expected < 1/\\(m - 1\\) = 0.5"):
        SRDither(panda, eps0=0.6)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("lambda0", 0.0, "lambda0"),
        ("lambda0", np.nan, "lambda0"),
        ("mu", -1.0, "mu"),
        ("eps0", -0.1, "eps0"),
        ("omega", -1.0, "omega"),
        ("phases", (0.0, 2 * math.pi), "distinct"),
        ("phases", (0.0, np.inf), "non-finite"),
    ],
)
def test_invalid_params(field, value, match):
    with pytest.raises(InvalidInput, match=match):
        SRDitherParams(**{field: value})


def test_unknown_override(planar):
    with pytest.raises(UnknownName, match="lambda_0.*lambda0"):
        SRDither(planar, lambda_0=0.1)


def test_rates_function_broadcasts():
    J = np.random.default_rng(1).normal(size=(5, 3, 4))
    u = np.ones((5, 3))
    ph = np.array(default_phases(3))
    one = np.stack([sr_dither_rates(J[b], u[b], 0.3, lambda0=0.01, mu=10.0, eps0=0.01,
                                    omega=1.0, phases=ph) for b in range(5)])
    many = sr_dither_rates(J, u, 0.3, lambda0=np.full(5, 0.01), mu=np.full(5, 10.0),
                           eps0=np.full(5, 0.01), omega=np.ones(5), phases=np.tile(ph, (5, 1)))
    np.testing.assert_allclose(one, many, rtol=1e-12)


def test_docstring_examples():
    import doctest

    from overact_pin.allocators import sr_dither

    result = doctest.testmod(sr_dither, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0 and result.attempted >= 8
