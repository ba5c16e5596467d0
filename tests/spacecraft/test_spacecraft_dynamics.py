"""Multibody dynamics of the spacecraft: Pinocchio's aba only, the rate loops, conservation,
and the reduction to Euler's equations of a rigid body with constant stored momentum."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp
from spacecraft_inertia import composite_inertia

from overact_pin.exceptions import InvalidInput
from overact_pin.spacecraft import (
    JointRateLoops,
    SRDitherSteering,
    simulate_slew,
    singular_slew,
)
from overact_pin.systems import cmg


def random_state(sc, rng):
    quat = rng.normal(size=4)
    q = sc.configuration(attitude=quat, delta=rng.uniform(-np.pi, np.pi, 4),
                         rotor_angles=rng.uniform(-np.pi, np.pi, 4))
    q[:3] = rng.normal(size=3)
    v = rng.normal(size=sc.model.nv)
    v[sc.rotor_v] += sc.rotor_speed
    return q, v


def test_torque_is_the_generalised_rate_law(sc):
    """τ_A = K M_AA (v_d − v)_A + nle_A, zero on the bus (crba and nonLinearEffects)."""
    rng = np.random.default_rng(0)
    gains = np.r_[np.full(4, 100.0), np.full(4, 50.0)]
    dyn = JointRateLoops(sc.model, sc.actuated_v, gains)
    data = sc.model.createData()
    A = sc.actuated_v
    for _ in range(20):
        q, v = random_state(sc, rng)
        v_d = rng.normal(size=8)
        tau = dyn.torque(q, v, v_d)
        M = pin.crba(sc.model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        nle = pin.nonLinearEffects(sc.model, data, q, v)
        expected = M[np.ix_(A, A)] @ (gains * (v_d - v[A])) + nle[A]
        np.testing.assert_allclose(tau[A], expected, rtol=1e-12, atol=1e-9)
        assert np.all(tau[:6] == 0.0)


def test_right_hand_side_is_pinocchio_aba(sc):
    """The interval ODE's v̇ equals pin.aba, and M⁻¹(τ − nle), at random states; θ̇ = v
    is the exact kinematics (finite difference of pin.integrate)."""
    rng = np.random.default_rng(1)
    dyn = JointRateLoops(sc.model, sc.actuated_v, np.full(8, 100.0))
    data = sc.model.createData()
    nv = sc.model.nv
    for _ in range(20):
        q0, v = random_state(sc, rng)
        v_d = rng.normal(size=8)
        theta = 0.1 * rng.normal(size=nv)
        f = dyn.interval_rhs(q0, v_d)
        out = f(0.0, np.r_[theta, v])
        q = pin.integrate(sc.model, q0, theta)
        tau = dyn.torque(q, v, v_d)
        np.testing.assert_array_equal(out[nv:], pin.aba(sc.model, data, q, v, tau))
        M = pin.crba(sc.model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        a = np.linalg.solve(M, tau - pin.nonLinearEffects(sc.model, data, q, v))
        np.testing.assert_allclose(out[nv:], a, rtol=1e-9, atol=1e-9 * np.abs(a).max())
        # d/dt integrate(q0, θ(t)) with θ̇ = out[:nv] is the velocity v at q (central FD)
        eps = 1e-6
        qp = pin.integrate(sc.model, q0, theta + eps * out[:nv])
        qm = pin.integrate(sc.model, q0, theta - eps * out[:nv])
        fd = pin.difference(sc.model, qm, qp) / (2 * eps)
        np.testing.assert_allclose(fd, v, rtol=0, atol=1e-7 * np.abs(v).max())


def test_step_keeps_the_quaternion_unit(sc):
    dyn = JointRateLoops(sc.model, sc.actuated_v, np.full(8, 100.0))
    q = sc.configuration(attitude=[0.1, 0.2, 0.3, 0.9])
    v = sc.velocity(omega=[0.3, -0.2, 0.5])
    for _ in range(50):
        q, v, _ = dyn.step(q, v, np.r_[0.5, -0.5, 0.2, 0.1, np.full(4, 625.0)], 0.01)
    assert abs(np.linalg.norm(q[3:7]) - 1.0) < 1e-14
    assert np.all(np.abs(np.hypot(q[sc.rotor_q], q[sc.rotor_q + 1]) - 1.0) < 1e-14)


def test_rate_loops_track_their_commands(sc):
    """With the loops' first-order lag, δ̇ → δ̇_d and φ̇ → Ω within a few 1/k_w."""
    dyn = JointRateLoops(sc.model, sc.actuated_v, np.full(8, 100.0))
    q, v = sc.configuration(), sc.velocity()
    cmd = np.r_[0.5, -0.3, 0.2, 0.4, np.full(4, 625.0)]
    for _ in range(20):
        q, v, _ = dyn.step(q, v, cmd, 0.01)
    np.testing.assert_allclose(v[sc.gimbal_v], cmd[:4], atol=2e-3)
    np.testing.assert_allclose(v[sc.rotor_v], 625.0, rtol=1e-5)


def centroidal_h(model, q, v):
    return np.asarray(pin.computeCentroidalMomentum(model, model.createData(), q, v).angular)


def free_motion_drift(sc, duration, **integrator):
    """Relative drift of H over a run with gimbals and bus moving, no external torque."""
    dyn = JointRateLoops(sc.model, sc.actuated_v, np.full(8, 100.0))
    q = sc.configuration(delta=[0.3, -0.5, 1.0, 0.2], attitude=[0.1, 0.2, 0.3, 0.9])
    v = sc.velocity(omega=[0.05, -0.03, 0.02], delta_dot=[0.2, 0.1, -0.3, 0.4])
    H0 = centroidal_h(sc.model, q, v)
    drift = 0.0
    for k in range(int(round(duration / 0.01))):
        cmd = np.r_[0.5 * np.sin(0.3 * k * 0.01 + np.arange(4)), np.full(4, 625.0)]
        q, v, _ = dyn.step(q, v, cmd, 0.01, **integrator)
        drift = max(drift, float(np.linalg.norm(centroidal_h(sc.model, q, v) - H0)))
    return drift / np.linalg.norm(H0)


def test_momentum_drift_is_the_integrators_truncation_error(sc):
    """RK4: the drift falls as h⁴ (×16 per halving); the flow itself adds nothing."""
    d2 = free_motion_drift(sc, 1.0, method="rk4", substeps=2)
    d4 = free_motion_drift(sc, 1.0, method="rk4", substeps=4)
    assert d2 < 1e-7
    assert 10.0 < d2 / d4 < 25.0


def test_momentum_conserved_over_a_60s_singular_slew(sc):
    """Issue 14: ‖H − H0‖/‖H0‖ < 1e-9 over 60 s, bus + gimbals + rotors, no external torque,
    with the DEFAULT integrator (adaptive Dormand–Prince, rtol 3e-7): the SR-dither slew
    through the elliptic singularity, H0 = 2 cos β h0 = 1.155 N m s (measured 2.7e-10; RK4 × 2
    drifts 3e-8)."""
    res = simulate_slew(sc, SRDitherSteering(h0=sc.h0), singular_slew(), duration=60.0)
    assert res.integrator == "dopri5"
    assert np.linalg.norm(res.momentum[0]) == pytest.approx(2 * np.cos(sc.beta), rel=1e-6)
    assert res.momentum_drift_relative < 1e-9
    assert res.completed
    # the evaluations per sample that the trade-off in integrators.py states (11.9)
    assert 10.0 < res.rhs_evaluations / (len(res.t) - 1) < 14.0


@pytest.mark.slow
def test_momentum_conserved_free_60s(sc):
    """‖H − H0‖/‖H0‖ < 1e-9 over 60 s of free motion with every joint loop active, default
    integrator; RK4 × 2 misses it within 5 s (the default's trade-off is real)."""
    assert free_motion_drift(sc, 60.0) < 1e-9
    assert free_motion_drift(sc, 5.0, method="rk4", substeps=2) > 1e-9


# ---------------------------------------------------------------- reduction to Euler's equations
def test_one_rotor_gimbals_locked_is_euler_with_constant_momentum(sc):
    """Gimbals locked, rotors 2-4 locked, rotor 1 held at Ω: J ω̇ + ω × (J ω + h) = 0 with
    h = I_s Ω a1 and J the composite inertia, integrated independently (DOP853)."""
    delta = np.array([0.4, -0.7, 1.3, 0.2])
    q_lock = sc.configuration(delta=delta)
    lock = [sc.model.getJointId(n) for n in (*cmg.GIMBAL_JOINTS, *cmg.ROTOR_JOINTS[1:])]
    model = pin.buildReducedModel(sc.model, lock, q_lock)
    assert [model.names[j] for j in range(1, model.njoints)] == ["root_joint", "rotor1"]
    rotor_v = model.joints[model.getJointId("rotor1")].idx_v
    dyn = JointRateLoops(model, [rotor_v], [100.0])

    # independent ingredients: composite inertia by hand, spin axis from the closed form
    J = composite_inertia(delta)
    g, s = cmg.gimbal_axes()[0], cmg.spin_axes_at_zero()[0]
    a1 = s * np.cos(delta[0]) + np.cross(g, s) * np.sin(delta[0])
    h = cmg.ROTOR_SPIN_INERTIA * cmg.ROTOR_SPEED * a1
    omega0 = np.array([0.1, -0.05, 0.08])

    def euler(t, w):
        return np.linalg.solve(J, -np.cross(w, J @ w + h))

    T, ts = 20.0, 0.01
    t_eval = np.arange(0, int(round(T / ts)) + 1) * ts
    ref = solve_ivp(euler, (0, T), omega0, method="DOP853", rtol=1e-12, atol=1e-14,
                    t_eval=t_eval).y.T

    q = pin.neutral(model)
    v = np.zeros(model.nv)
    v[3:6] = omega0
    v[rotor_v] = cmg.ROTOR_SPEED
    err = 0.0
    for k in range(1, len(t_eval)):
        q, v, _ = dyn.step(q, v, np.array([cmg.ROTOR_SPEED]), ts, substeps=4)
        err = max(err, float(np.linalg.norm(v[3:6] - ref[k])))
    scale = float(np.abs(ref).max())
    # the gyroscopic motion is not trivial: ω turns by a large angle over the run
    assert np.degrees(np.arccos(ref[-1] @ omega0 / np.linalg.norm(ref[-1])
                                / np.linalg.norm(omega0))) > 30.0
    # measured 1.27e-8 relative (the same with 8 RK4 steps: not the integrator): the rotor's
    # P loop lets φ̇ sag by ≈ (a·ω̇)/k_r, 1e-5 rad/s here (×5 at k_r = 20: 6.4e-8)
    assert err / scale < 5e-8
    assert abs(v[rotor_v] - cmg.ROTOR_SPEED) < 3e-5


def test_bad_actuated_indices(sc):
    with pytest.raises(InvalidInput, match="actuated_v"):
        JointRateLoops(sc.model, [6, 6], [1.0, 1.0])
    with pytest.raises(InvalidInput, match="actuated_v"):
        JointRateLoops(sc.model, [14], [1.0])
    with pytest.raises(InvalidInput, match="gains"):
        JointRateLoops(sc.model, [6, 7], [1.0, -1.0])
