"""The CMG pyramid: generated URDF vs Wie's closed form, envelope, singularities, escape."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from overact_pin.allocators.pinv import pinv_rates
from overact_pin.allocators.sr_dither import default_phases, sr_dither_rates
from overact_pin.directions import unit_directions
from overact_pin.exceptions import InvalidInput, RobotModelError
from overact_pin.outputs import Output
from overact_pin.systems import cmg

REPO = Path(__file__).resolve().parents[2]
BETA = cmg.DEFAULT_BETA


@pytest.fixture(scope="module")
def model() -> pin.Model:
    return cmg.build_model()


def _configs(model, rng, size):
    D = rng.uniform(-np.pi, np.pi, (size, 4))
    R = rng.uniform(-np.pi, np.pi, (size, 4))
    return D, np.stack([cmg.configuration(model, d, r) for d, r in zip(D, R, strict=True)])


def test_shipped_urdf_is_the_generated_one():
    assert (REPO / "urdf" / "cmg_pyramid.urdf").read_text() == cmg.pyramid_urdf()


def test_model_structure(model):
    assert (model.nq, model.nv) == (12, 8)
    assert [model.names[i] for i in range(1, 9)] == [
        "gimbal1", "rotor1", "gimbal2", "rotor2", "gimbal3", "rotor3", "gimbal4", "rotor4"]
    assert cmg.gimbal_v_indices(model).tolist() == [0, 2, 4, 6]
    # rotor spin inertia and the weights h0 = I_s Ω
    out = cmg.momentum_output(model)
    np.testing.assert_allclose(out.weights, cmg.ROTOR_SPIN_INERTIA * cmg.ROTOR_SPEED, rtol=1e-15)
    np.testing.assert_allclose(out.weights, 1.0, rtol=1e-15)
    np.testing.assert_allclose(cmg.momentum_output(model, rotor_speed=312.5).weights, 0.5,
                               rtol=1e-15)


def test_allocation_model_with_locked_rotors(model):
    """Rotors locked: q = δ (n = nv = 4), h, A, Hessian equal the closed form (h0 = 2.5)."""
    reduced = cmg.lock_rotors(model)
    assert (reduced.nq, reduced.nv) == (4, 4)
    out = cmg.momentum_output(reduced, h0=2.5)
    D = np.random.default_rng(7).uniform(-np.pi, np.pi, (200, 4))
    for batch in (type(out).kinematics_batch, Output.kinematics_batch):
        Y, J, H = batch(out, reduced.createData(), D)
        assert np.abs(Y - cmg.momentum(D, h0=2.5)).max() < 1e-12
        assert np.abs(J - cmg.momentum_jacobian(D, h0=2.5)).max() < 1e-12
        assert np.abs(H - cmg.momentum_hessian(D, h0=2.5)).max() < 1e-12
    with pytest.raises(RobotModelError, match="rotor1"):
        cmg.momentum_output(reduced)  # its rotor inertias are merged: give h0


def test_axes_geometry():
    g, s = cmg.gimbal_axes(BETA), cmg.spin_axes_at_zero(BETA)
    np.testing.assert_allclose(g[0], [math.sin(BETA), 0.0, math.cos(BETA)], atol=0)
    np.testing.assert_allclose(np.einsum("ij,ij->i", g, s), 0.0, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(g, axis=1), 1.0, atol=1e-15)
    # spec: torque axis ∂h_i/∂δ_i = g_i × h_i, at any δ
    d = np.array([0.3, -1.2, 2.0, 0.7])
    A = cmg.momentum_jacobian(d)
    hi = np.cos(d)[:, None] * s + np.sin(d)[:, None] * np.cross(g, s)
    np.testing.assert_allclose(A.T, np.cross(g, hi), atol=1e-15)
    np.testing.assert_allclose(hi.sum(axis=0), cmg.momentum(d), atol=1e-15)


def _check_against_closed_form(model, D, Q, beta=BETA, h0=1.0, generic=False):
    """Worst errors of the batch (``generic``: the per-row pass with Pinocchio's Hessian)."""
    out = cmg.momentum_output(model, rotor_speed=h0 / cmg.ROTOR_SPIN_INERTIA)
    batch = Output.kinematics_batch if generic else type(out).kinematics_batch
    Y, J, H = batch(out, model.createData(), Q)
    iv = cmg.gimbal_v_indices(model)
    worst = (np.abs(Y - cmg.momentum(D, beta=beta, h0=h0)).max(),
             np.abs(J[:, :, iv] - cmg.momentum_jacobian(D, beta=beta, h0=h0)).max(),
             np.abs(H[:, :, iv][:, :, :, iv] - cmg.momentum_hessian(D, beta=beta, h0=h0)).max())
    rotor = np.setdiff1d(np.arange(model.nv), iv)
    assert np.abs(J[:, :, rotor]).max() < 1e-15  # the rotor angle does not change h
    assert np.abs(H[:, :, rotor]).max() < 1e-15 and np.abs(H[:, :, :, rotor]).max() < 1e-15
    return worst


def test_urdf_momentum_matches_wie_closed_form(model):
    D, Q = _configs(model, np.random.default_rng(1), 300)
    assert max(_check_against_closed_form(model, D, Q, generic=True)) < 1e-12
    assert max(_check_against_closed_form(model, D, Q)) < 1e-12


@pytest.mark.slow
def test_urdf_momentum_matches_closed_form_at_1e4_configurations(model):
    D, Q = _configs(model, np.random.default_rng(2), 10_000)
    for generic in (False, True):  # measured: 1.3e-15, 4.4e-16, 6.7e-16 (h, A, Hessian)
        worst = _check_against_closed_form(model, D, Q, generic=generic)
        assert max(worst) < 1e-12, worst


@pytest.mark.parametrize("beta_deg", [30.0, 70.0])
def test_other_skew_angles(beta_deg):
    beta = math.radians(beta_deg)
    model = cmg.build_model(beta)
    D, Q = _configs(model, np.random.default_rng(3), 50)
    assert max(_check_against_closed_form(model, D, Q, beta=beta, h0=2.5)) < 1e-12


def test_closed_form_against_finite_differences_at_1e4_angles():
    D = np.random.default_rng(4).uniform(-np.pi, np.pi, (10_000, 4))
    A, H = cmg.momentum_jacobian(D), cmg.momentum_hessian(D)
    eps = 1e-6
    for k in range(4):
        dk = np.zeros(4)
        dk[k] = eps
        A_fd = (cmg.momentum(D + dk) - cmg.momentum(D - dk)) / (2 * eps)
        H_fd = (cmg.momentum_jacobian(D + dk) - cmg.momentum_jacobian(D - dk)) / (2 * eps)
        assert np.abs(A[:, :, k] - A_fd).max() < 1e-7
        assert np.abs(H[:, :, :, k] - H_fd).max() < 1e-7


def test_urdf_output_against_finite_differences(model):
    """Pinocchio's J and H of the momentum output against FD in every tangent direction."""
    out = cmg.momentum_output(model)
    data = model.createData()
    _, Q = _configs(model, np.random.default_rng(5), 100)
    eps = 1e-6
    worst = 0.0
    for q in Q:
        _, J, H = out.kinematics(data, q)
        for k in range(model.nv):
            dv = np.zeros(model.nv)
            dv[k] = eps
            qp, qm = pin.integrate(model, q, dv), pin.integrate(model, q, -dv)
            yp, Jp, _ = out.kinematics(data, qp)
            ym, Jm, _ = out.kinematics(data, qm)
            worst = max(worst, np.abs(J[:, k] - (yp - ym) / (2 * eps)).max(),
                        np.abs(H[:, :, k] - (Jp - Jm) / (2 * eps)).max())
    assert worst < 1e-7


def test_envelope_closed_form_and_numerical_maximum():
    cb, sb = math.cos(BETA), math.sin(BETA)
    env = cmg.envelope_axes(h0=1.5)
    for key in ("+x", "-x", "+y", "-y"):
        assert env[key] == pytest.approx(1.5 * 2 * (1 + cb), rel=1e-14)
    for key in ("+z", "-z"):
        assert env[key] == pytest.approx(1.5 * 4 * sb, rel=1e-14)
    # numerical maximum of u·h over gimbal angles: a dense random search then gradient ascent
    rng = np.random.default_rng(6)
    D = rng.uniform(-np.pi, np.pi, (20_000, 4))
    for key, u in (("+x", [1, 0, 0]), ("-y", [0, -1, 0]), ("+z", [0, 0, 1]), ("-z", [0, 0, -1])):
        u = np.array(u, dtype=float)
        d = D[np.argmax(cmg.momentum(D, h0=1.5) @ u)].copy()
        for _ in range(2000):
            d += 0.5 * cmg.momentum_jacobian(d, h0=1.5).T @ u
        best = float(cmg.momentum(d, h0=1.5) @ u)
        assert best == pytest.approx(env[key], abs=1e-10)
        point = cmg.envelope(u, h0=1.5)
        assert point.support == pytest.approx(env[key], rel=1e-14)
        np.testing.assert_allclose(point.h, env[key] * u, atol=1e-12)  # h along u there
        # the supporting point is a saturation singularity: u ⟂ every torque axis
        np.testing.assert_allclose(cmg.momentum_jacobian(point.delta).T @ u, 0.0, atol=1e-12)


def test_classic_internal_elliptic_singularity():
    d = np.deg2rad([-90.0, 0.0, 90.0, 0.0])
    sing = cmg.classify(d)
    assert sing.kind == "elliptic"
    assert sing.det < 1e-30
    np.testing.assert_allclose(np.abs(sing.direction), [1.0, 0.0, 0.0], atol=1e-12)
    assert sing.h_norm == pytest.approx(2 * math.cos(BETA), rel=1e-14)  # 1.1549 h0
    assert sing.h_norm < cmg.envelope([1.0, 0.0, 0.0]).support  # 3.1549 h0: internal
    np.testing.assert_allclose(cmg.singular_gimbal_angles([1, 0, 0], [1, -1, 1, 1]), d,
                               atol=1e-15)
    assert cmg.classify(np.array([0.3, -1.2, 2.0, 0.7])).kind == "nonsingular"


def test_internal_singular_surfaces():
    """Mixed-sign branches: det AAᵀ = 0 with u·h strictly inside the envelope; both kinds."""
    kinds: dict[str, int] = {}
    signs_all = [np.array(s) for s in np.ndindex(2, 2, 2, 2)]
    for u in unit_directions(3, 40):
        support = cmg.envelope(u).support
        for bits in signs_all:
            signs = 1 - 2 * bits
            d = cmg.singular_gimbal_angles(u, signs)
            A = cmg.momentum_jacobian(d)
            assert np.linalg.svd(A, compute_uv=False)[-1] < 1e-14  # rank 2: det AAᵀ = 0
            np.testing.assert_allclose(A.T @ u, 0.0, atol=1e-12)
            uh = float(cmg.momentum(d) @ u)
            if np.all(signs == signs[0]):  # the saturation surface, along +u or −u
                assert uh == pytest.approx(signs[0] * support, rel=1e-12)
                continue
            assert abs(uh) < support - 1e-9  # internal
            kind = cmg.classify(d, tol=1e-7).kind
            kinds[kind] = kinds.get(kind, 0) + 1
    assert kinds.get("elliptic", 0) > 0 and kinds.get("hyperbolic", 0) > 0, kinds


def _run(law, d0, cmd, *, ts=0.01, steps=100, eps0=0.01):
    d = d0.copy()
    for k in range(steps):
        A = cmg.momentum_jacobian(d)
        if law == "pinv":
            rate = pinv_rates(A, cmd, 1e-12)
        else:
            rate = sr_dither_rates(A, cmd, k * ts, lambda0=0.01, mu=10.0, eps0=eps0,
                                   omega=math.pi / 2, phases=np.array(default_phases(3)))
        d = d + ts * rate
    return d


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_pinv_stuck_sr_dither_leaves_the_elliptic_singularity(sign):
    """From δ = (−90°, 0, 90°, 0), ḣ_d = ±1 h0/s along the lost direction x, 1 s at Ts = 0.01 s."""
    d0 = np.deg2rad([-90.0, 0.0, 90.0, 0.0])
    cmd = np.array([sign, 0.0, 0.0])
    for law, eps0 in (("pinv", 0.0), ("sr", 0.0)):  # pseudo-inverse, SR without dither: stuck
        d = _run(law, d0, cmd, eps0=eps0)
        assert np.linalg.norm(d - d0) < 1e-12
    d = _run("sr_dither", d0, cmd)
    A = cmg.momentum_jacobian(d)
    moved = float(np.linalg.norm(d - d0))
    dh = cmg.momentum(d) - cmg.momentum(d0)
    # measured (seed-free, deterministic): +x: |Δδ| = 0.299 rad, det AAᵀ 6.9e-4;
    # −x: |Δδ| = 1.579 rad, Δh_x = −0.744 h0 (of −1 commanded), det AAᵀ = 1.68
    if sign > 0:
        assert moved == pytest.approx(0.2991, abs=1e-3)
        assert np.linalg.det(A @ A.T) > 5e-4
    else:
        assert moved == pytest.approx(1.579, abs=1e-3)
        assert dh[0] == pytest.approx(-0.7435, abs=1e-3)
        assert np.linalg.det(A @ A.T) > 1.0


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: cmg.pyramid_urdf(0.0), "beta"),
        (lambda: cmg.pyramid_urdf(math.pi / 2), "beta"),
        (lambda: cmg.pyramid_urdf(rotor_spin_inertia=-1.0), "rotor_spin_inertia"),
        (lambda: cmg.momentum(np.zeros(3)), r"delta has shape \(3,\)"),
        (lambda: cmg.momentum(np.zeros(4), h0=0.0), "h0"),
        (lambda: cmg.envelope([0, 0, 0]), "non-zero"),
        (lambda: cmg.singular_gimbal_angles([1, 0, 0], [1, 0, 1, 1]), "signs"),
        (lambda: cmg.singular_gimbal_angles(cmg.gimbal_axes()[0], [1, 1, 1, 1]), "parallel"),
        (lambda: cmg.configuration(cmg.build_model(), np.zeros(5)), "delta"),
    ],
)
def test_invalid_input(call, match):
    with pytest.raises(InvalidInput, match=match):
        call()


def test_not_a_cmg_model():
    from overact_pin.robot import shipped_urdf

    other = pin.buildModelFromUrdf(str(shipped_urdf("planar_3r")))
    with pytest.raises(RobotModelError, match="gimbal1"):
        cmg.gimbal_v_indices(other)


def test_shipped_through_the_package_and_docstring_examples():
    import doctest

    from overact_pin.robot import shipped_urdf

    assert shipped_urdf("cmg_pyramid").read_text() == cmg.pyramid_urdf()
    import importlib

    attempted = 0
    for name in ("", ".parameters", ".model", ".closed_form", ".envelope", ".singularities"):
        module = importlib.import_module(cmg.__name__ + name)
        result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
        assert result.failed == 0, name
        attempted += result.attempted
    assert attempted >= 10
