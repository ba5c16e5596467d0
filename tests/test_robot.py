"""Tests of overact_pin.robot: the Robot interface over Pinocchio.

Independent references: the planar arm's closed forms of spec §0 (y, J, T) and the mass matrix
of three uniform rods (derived here), central finite differences (J → H, M → Ṁ), and the
Pinocchio single-configuration path for the batched pass (a mixed revolute / continuous /
prismatic arm with unaligned axes written below).
"""

from __future__ import annotations

import doctest
import importlib
import pickle
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import overact_pin.robot.dynamics as dynamics_module
from overact_pin import Robot
from overact_pin.exceptions import (
    InvalidInput,
    OveractError,
    RobotFileNotFound,
    RobotModelError,
    UnknownName,
)
from overact_pin.robot import shipped_urdf

L = 0.4  # link length [m] (spec §0)
MASS = 1.0  # link mass [kg] (spec §0 [resolved])

# A 4-joint arm mixing every supported joint type: revolute about -z, continuous about x (after
# a 90° rpy), prismatic along an unaligned axis, revolute about an unaligned axis; every joint
# origin has an offset and a non-trivial rpy, and the tool frame is offset from the last joint.
MIXED_URDF = (Path(__file__).parent / "data" / "mixed_4.urdf").read_text(encoding="utf-8")


def _one_joint_urdf(joint_type: str) -> str:
    return f"""<robot name="one"><link name="a"/>
  <link name="b"><inertial><mass value="1"/>
    <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <joint name="j" type="{joint_type}"><parent link="a"/><child link="b"/>
    <axis xyz="0 0 1"/></joint></robot>"""


@pytest.fixture(scope="module")
def mixed() -> Robot:
    return Robot.from_urdf(MIXED_URDF, "tip")


@pytest.fixture(params=["planar", "panda", "mixed"])
def any_robot(request: pytest.FixtureRequest) -> Robot:
    return request.getfixturevalue(request.param)


def random_q(robot: Robot, rng: np.random.Generator, size: int | None = None) -> np.ndarray:
    """Configurations inside the joint limits (±π for unbounded joints)."""
    lim = np.clip(robot.q_limits, -np.pi, np.pi)
    shape = (robot.n,) if size is None else (size, robot.n)
    return rng.uniform(lim[:, 0], lim[:, 1], size=shape)


# ----------------------------------------------------------------------------- closed forms
def planar_closed_forms(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Spec §0: h = Σ l u_i, J[:, j] = Σ_{i≥j} l u_i^⊥, T[:, j, k] = −Σ_{i≥max(j,k)} l u_i."""
    phi = np.cumsum(q)
    u = np.stack([np.cos(phi), np.sin(phi)], axis=1)  # (3, 2): u_i
    u_perp = np.stack([-np.sin(phi), np.cos(phi)], axis=1)
    y = L * u.sum(axis=0)
    J = np.empty((2, 3))
    T = np.empty((2, 3, 3))
    for j in range(3):
        J[:, j] = L * u_perp[j:].sum(axis=0)
        for k in range(3):
            T[:, j, k] = -L * u[max(j, k):].sum(axis=0)
    return y, J, T


def rods_mass_matrix(q: np.ndarray, scale: np.ndarray | None = None) -> np.ndarray:
    """Mass matrix of a planar chain of three uniform rods (m = 1 kg, l = 0.4 m).

    Rod i (0-based) has its centre c_i = Σ_{k<i} l u_k + (l/2) u_i and turns at ω_i = Σ_{j≤i}
    q̇_j. With v_ci = Σ_j (∂c_i/∂q_j) q̇_j, ∂c_i/∂q_j = Σ_{j≤k<i} l u_k^⊥ + (l/2) u_i^⊥ (j ≤ i),
    the kinetic energy ½ Σ_i (m_i |v_ci|² + I_i ω_i²) gives
    M = Σ_i m_i Jc_iᵀ Jc_i + I_i e_i e_iᵀ, with I_i = m_i l²/12 about the centre and
    e_i[j] = 1 for j ≤ i. ``scale`` multiplies each rod's mass and inertia.
    """
    s = np.ones(3) if scale is None else np.asarray(scale)
    phi = np.cumsum(q)
    u_perp = np.stack([-np.sin(phi), np.cos(phi)], axis=1)
    M = np.zeros((3, 3))
    for i in range(3):
        Jc = np.zeros((2, 3))
        for j in range(i + 1):
            Jc[:, j] = L * u_perp[j:i].sum(axis=0) + 0.5 * L * u_perp[i]
        e = (np.arange(3) <= i).astype(float)
        m_i = s[i] * MASS
        M += m_i * Jc.T @ Jc + (m_i * L**2 / 12) * np.outer(e, e)
    return M


def test_planar_closed_forms_at_q0(planar, q0):
    y, J, H = planar.kinematics(q0)
    y_cf, J_cf, T_cf = planar_closed_forms(q0)
    np.testing.assert_allclose(y, [0.0, 0.0], atol=1e-9)  # an equilateral triangle
    np.testing.assert_allclose(y, y_cf, atol=1e-9)
    np.testing.assert_allclose(J, J_cf, atol=1e-9)
    np.testing.assert_allclose(H, T_cf, atol=1e-9)
    # the values printed in spec §0 (4 decimals), column 1 zero
    np.testing.assert_allclose(J, [[0.0, 0.2, -0.2], [0.0, 0.3464, 0.3464]], atol=5e-5)
    np.testing.assert_allclose(J[:, 0], 0.0, atol=1e-12)
    assert np.linalg.det(J @ J.T) == pytest.approx(0.0192, abs=1e-9)


def test_planar_closed_forms_random(planar):
    rng = np.random.default_rng(0)
    Q = rng.uniform(-np.pi, np.pi, size=(200, 3))
    for q in Q:
        y, J, H = planar.kinematics(q)
        y_cf, J_cf, T_cf = planar_closed_forms(q)
        np.testing.assert_allclose(y, y_cf, rtol=0, atol=1e-9)
        np.testing.assert_allclose(J, J_cf, rtol=0, atol=1e-9)
        np.testing.assert_allclose(H, T_cf, rtol=0, atol=1e-9)  # every entry
    Y, JB, HB = planar.kinematics_batch(Q)
    ref = [planar_closed_forms(q) for q in Q]
    np.testing.assert_allclose(Y, [r[0] for r in ref], rtol=0, atol=1e-9)
    np.testing.assert_allclose(JB, [r[1] for r in ref], rtol=0, atol=1e-9)
    np.testing.assert_allclose(HB, [r[2] for r in ref], rtol=0, atol=1e-9)


@pytest.mark.parametrize(
    "q, radius",
    [((0.0, 0.0, 0.0), 1.2), ((0.3, np.pi, 0.0), 0.4), ((0.3, 0.0, np.pi), 0.4),
     ((-1.0, np.pi, np.pi), 0.4)],
    ids=["stretched", "fold-2", "fold-3", "fold-23"],
)
def test_planar_singular_set(planar, q, radius):
    """Spec §0: det(J Jᵀ) = 0 iff q2, q3 ∈ {0, π}; |y| = 1.2 m stretched, 0.4 m folded."""
    y, J, _ = planar.kinematics(np.array(q))
    assert np.linalg.norm(y) == pytest.approx(radius, abs=1e-12)
    assert np.linalg.det(J @ J.T) == pytest.approx(0.0, abs=1e-12)
    assert planar.manipulability(np.array(q)) == pytest.approx(0.0, abs=1e-6)


def test_planar_properties(planar):
    assert (planar.n, planar.m, planar.reach) == (3, 2, 1.2)
    assert planar.joint_names == ["joint1", "joint2", "joint3"]
    assert planar.joint_kinds == ["revolute"] * 3
    np.testing.assert_allclose(planar.base_output, [0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(planar.q_limits, [[-2 * np.pi, 2 * np.pi]] * 3, atol=1e-8)
    np.testing.assert_allclose(planar.velocity_limits, [10.0] * 3)
    np.testing.assert_array_equal(planar.neutral, np.zeros(3))
    assert "planar_3r" in repr(planar) and "joint2" in planar.summary()


def test_panda_properties(panda):
    assert (panda.n, panda.m) == (7, 3)  # the fingers are locked
    assert panda.joint_names == [f"panda_joint{i}" for i in range(1, 8)]
    assert np.all(panda.q_limits[:, 0] < panda.q_limits[:, 1])
    assert np.all(np.isfinite(panda.velocity_limits))
    assert 0.8 < panda.reach < 1.3


# ----------------------------------------------------------------------------- finite differences
def fd_hessian(robot: Robot, q: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """Central differences of J: [i, j, k] = ∂J[i, j]/∂q_k."""
    cols = []
    for k in range(robot.n):
        e = np.zeros(robot.n)
        e[k] = eps
        cols.append((robot.jacobian(q + e) - robot.jacobian(q - e)) / (2 * eps))
    return np.stack(cols, axis=-1)


def fd_jacobian(robot: Robot, q: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    cols = []
    for k in range(robot.n):
        e = np.zeros(robot.n)
        e[k] = eps
        cols.append((robot.output(q + e) - robot.output(q - e)) / (2 * eps))
    return np.stack(cols, axis=-1)


def test_hessian_matches_finite_differences(any_robot):
    rng = np.random.default_rng(1)
    for q in random_q(any_robot, rng, 5):
        _, J, H = any_robot.kinematics(q)
        assert H.shape == (any_robot.m, any_robot.n, any_robot.n)
        np.testing.assert_allclose(H, fd_hessian(any_robot, q), rtol=0, atol=1e-6)
        np.testing.assert_allclose(J, fd_jacobian(any_robot, q), rtol=0, atol=1e-6)
        np.testing.assert_allclose(H, H.transpose(0, 2, 1), rtol=0, atol=1e-12)


def test_single_paths_agree_bit_for_bit(any_robot):
    q = random_q(any_robot, np.random.default_rng(2))
    y, J, H = any_robot.kinematics(q)
    np.testing.assert_array_equal(any_robot.jacobian(q), J)
    np.testing.assert_array_equal(any_robot.hessian(q), H)
    np.testing.assert_allclose(any_robot.output(q), y, rtol=0, atol=1e-15)


def test_results_are_fresh_arrays(any_robot):
    """No result is a view of the robot's Pinocchio data or of the input."""
    rng = np.random.default_rng(3)
    q1, q2 = random_q(any_robot, rng), random_q(any_robot, rng)
    q1_copy = q1.copy()
    calls = {
        "kinematics": lambda q: any_robot.kinematics(q),
        "jacobian": lambda q: (any_robot.jacobian(q),),
        "output": lambda q: (any_robot.output(q),),
        "mass_matrix": lambda q: (any_robot.mass_matrix(q),),
        "nonlinear_effects": lambda q: (any_robot.nonlinear_effects(q, q),),
        "coriolis_matrix": lambda q: (any_robot.coriolis_matrix(q, q),),
        "gravity": lambda q: (any_robot.gravity(q),),
        "forward_dynamics": lambda q: (any_robot.forward_dynamics(q, q, q),),
        "inverse_dynamics": lambda q: (any_robot.inverse_dynamics(q, q, q),),
    }
    for name, call in calls.items():
        first = call(q1)
        kept = [a.copy() for a in first]
        second = call(q2)
        for a, b, c in zip(first, kept, second, strict=True):
            np.testing.assert_array_equal(a, b, err_msg=name)
            assert not np.shares_memory(a, c), name
            assert not np.shares_memory(a, q1), name
    np.testing.assert_array_equal(q1, q1_copy)


def test_any_array_like_input_gives_the_same_result(planar):
    q = np.array([0.5, -0.25, 1.0])  # exact in float32
    ref = planar.kinematics(q)
    strided = np.array([[0.5, 9.0], [-0.25, 9.0], [1.0, 9.0]])[:, 0]
    for variant in ([0.5, -0.25, 1.0], (0.5, -0.25, 1.0), q.astype(np.float32), strided,
                    q.astype(">f8")):
        for a, b in zip(planar.kinematics(variant), ref, strict=True):
            np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(planar.kinematics(np.array([0, 0, 1]))[1],
                                  planar.kinematics(np.array([0.0, 0.0, 1.0]))[1])


# ----------------------------------------------------------------------------- batched pass
@pytest.fixture(scope="module")
def mixed_rows() -> Robot:
    """Rows that are not a prefix, in a non-sorted order."""
    return Robot.from_urdf(MIXED_URDF, "tip", output=[2, 0])


@pytest.fixture(scope="module")
def panda_xz() -> Robot:
    return Robot.from_example_robot_data("panda", "panda_hand_tcp", output=[0, 2])


@pytest.fixture(params=["planar", "panda", "mixed", "mixed_rows", "panda_xz"])
def batch_robot(request: pytest.FixtureRequest) -> Robot:
    return request.getfixturevalue(request.param)


def test_batch_matches_single_configurations(batch_robot):
    rng = np.random.default_rng(4)
    Q = np.vstack([np.zeros(batch_robot.n), random_q(batch_robot, rng, 60)])
    Y, J, H = batch_robot.kinematics_batch(Q)
    m, n = batch_robot.m, batch_robot.n
    assert (Y.shape, J.shape, H.shape) == ((61, m), (61, m, n), (61, m, n, n))
    assert Y.flags.c_contiguous and J.flags.c_contiguous and H.flags.c_contiguous
    for b, q in enumerate(Q):
        y, j, h = batch_robot.kinematics(q)
        np.testing.assert_allclose(Y[b], y, rtol=0, atol=1e-12)
        np.testing.assert_allclose(J[b], j, rtol=0, atol=1e-12)
        np.testing.assert_allclose(H[b], h, rtol=0, atol=1e-12)
    Yj, Jj = batch_robot.jacobian_batch(Q)
    np.testing.assert_array_equal(Yj, Y)
    np.testing.assert_array_equal(Jj, J)
    np.testing.assert_array_equal(batch_robot.output_batch(Q), Y)


def test_batch_rows_do_not_depend_on_the_batch(batch_robot):
    """Row results are bit-identical whatever the batch size and chunking."""
    Q = random_q(batch_robot, np.random.default_rng(5), 1440)
    full = batch_robot.kinematics_batch(Q)
    splits = [1, 2, 9, 100, 517, 1439]
    chunks = [batch_robot.kinematics_batch(part) for part in np.split(Q, splits)]
    for k, whole in enumerate(full):
        np.testing.assert_array_equal(np.concatenate([c[k] for c in chunks]), whole)
    for b in (0, 1, 718, 1439):
        for one, whole in zip(batch_robot.kinematics_batch(Q[b:b + 1]), full, strict=True):
            np.testing.assert_array_equal(one[0], whole[b])
    # a non-contiguous or list input gives the same rows
    strided = np.repeat(Q[:8], 2, axis=1)[:, ::2]
    for a, b in zip(batch_robot.kinematics_batch(strided), full, strict=True):
        np.testing.assert_array_equal(a, b[:8])
    for a, b in zip(batch_robot.kinematics_batch(Q[:3].tolist()), full, strict=True):
        np.testing.assert_array_equal(a, b[:3])


def test_batch_of_zero_rows(planar):
    Y, J, H = planar.kinematics_batch(np.zeros((0, 3)))
    assert (Y.shape, J.shape, H.shape) == ((0, 2), (0, 2, 3), (0, 2, 3, 3))


def test_mixed_robot_structure(mixed):
    """The test arm really mixes the joint types (and unaligned axes) it is meant to."""
    assert mixed.joint_kinds == ["revolute", "continuous", "prismatic", "revolute"]
    shortnames = [mixed.model.joints[j].shortname() for j in range(1, mixed.model.njoints)]
    assert shortnames == ["JointModelRevoluteUnaligned", "JointModelRUBX",
                          "JointModelPrismaticUnaligned", "JointModelRevoluteUnaligned"]
    assert (mixed.n, mixed.model.nq, mixed.model.nv) == (4, 5, 4)
    lim = mixed.q_limits
    assert np.isinf(lim[1]).all() and lim[1, 0] < 0 < lim[1, 1]
    np.testing.assert_allclose(lim[2], [-0.1, 0.2])
    np.testing.assert_allclose(mixed.velocity_limits, [2.0, np.inf, 0.5, 3.0])
    qp = mixed.pin_configuration([0.1, 0.7, 0.05, -0.3])
    np.testing.assert_allclose(qp, [0.1, np.cos(0.7), np.sin(0.7), 0.05, -0.3])
    offsets = [0.3, 0.01, 0.0], [0.0, 0.25, 0.05], [0.1, 0.15, -0.05], [0.2, 0.03, 0.01]
    assert mixed.reach == pytest.approx(sum(np.linalg.norm(o) for o in offsets) + 0.2)


def test_continuous_joint_is_a_plain_angle(mixed):
    q = np.array([0.2, 0.4, 0.1, -0.5])
    turned = q + np.array([0.0, 2 * np.pi, 0.0, 0.0])
    for a, b in zip(mixed.kinematics(q), mixed.kinematics(turned), strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


# ----------------------------------------------------------------------------- dynamics
def test_mass_matrix_symmetric_positive_definite(any_robot):
    for q in random_q(any_robot, np.random.default_rng(6), 5):
        M = any_robot.mass_matrix(q)
        assert M.shape == (any_robot.n, any_robot.n)
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0


def test_mass_matrix_symmetrised_when_pinocchio_fills_one_triangle(monkeypatch):
    """Pinocchio bindings that return only crba's upper triangle are detected and completed."""
    q = np.array([0.3, -1.1, 2.0])
    reference = Robot.planar_3r().mass_matrix(q)
    full = pin.crba

    def upper(*args):
        return np.triu(full(*args))

    monkeypatch.setattr(dynamics_module, "_crba", upper)
    monkeypatch.setattr(pin, "crba", upper)
    upper_only = Robot.planar_3r()
    assert not upper_only._crba_full
    np.testing.assert_array_equal(upper_only.mass_matrix(q), reference)


def test_coriolis_and_gravity_make_the_nonlinear_effects(any_robot):
    rng = np.random.default_rng(7)
    for q in random_q(any_robot, rng, 3):
        v = rng.normal(size=any_robot.n)
        C = any_robot.coriolis_matrix(q, v)
        np.testing.assert_allclose(C @ v + any_robot.gravity(q),
                                   any_robot.nonlinear_effects(q, v), rtol=0, atol=1e-10)
        np.testing.assert_allclose(any_robot.inverse_dynamics(q, np.zeros(any_robot.n),
                                                              np.zeros(any_robot.n)),
                                   any_robot.gravity(q), rtol=0, atol=1e-10)


def test_mdot_minus_2c_is_skew_symmetric(any_robot):
    rng = np.random.default_rng(8)
    eps = 1e-6
    for q in random_q(any_robot, rng, 3):
        v = rng.normal(size=any_robot.n)
        Mdot = (any_robot.mass_matrix(q + eps * v) - any_robot.mass_matrix(q - eps * v)) / (2 * eps)
        N = Mdot - 2 * any_robot.coriolis_matrix(q, v)
        np.testing.assert_allclose(N + N.T, 0.0, rtol=0, atol=1e-6)
        assert np.abs(N).max() > 1e-3  # the check is not vacuous


def test_forward_dynamics_inverts_inverse_dynamics(any_robot):
    rng = np.random.default_rng(9)
    for q in random_q(any_robot, rng, 3):
        v, a = rng.normal(size=any_robot.n), rng.normal(size=any_robot.n)
        tau = any_robot.inverse_dynamics(q, v, a)
        np.testing.assert_allclose(tau, any_robot.mass_matrix(q) @ a
                                   + any_robot.nonlinear_effects(q, v), rtol=0, atol=1e-10)
        np.testing.assert_allclose(any_robot.forward_dynamics(q, v, tau), a, rtol=1e-9,
                                   atol=1e-9)
        tau2 = rng.normal(size=any_robot.n)
        np.testing.assert_allclose(
            any_robot.inverse_dynamics(q, v, any_robot.forward_dynamics(q, v, tau2)), tau2,
            rtol=1e-9, atol=1e-9)


def test_planar_mass_matrix_is_three_uniform_rods(planar):
    for q in np.random.default_rng(10).uniform(-np.pi, np.pi, size=(50, 3)):
        np.testing.assert_allclose(planar.mass_matrix(q), rods_mass_matrix(q), rtol=0,
                                   atol=1e-9)
    # hand values: stretched, joint 1 carries a 3 kg, 1.2 m rod: m L²/3 = 1.44 kg m²; the last
    # rod about its joint: m l²/3 for every q
    M0 = planar.mass_matrix(np.zeros(3))
    assert M0[0, 0] == pytest.approx(1.44, abs=1e-9)
    assert planar.mass_matrix(np.array([0.3, 1.0, -2.0]))[2, 2] == pytest.approx(
        MASS * L**2 / 3, abs=1e-9)
    # the horizontal plane: gravity does no work
    np.testing.assert_allclose(planar.gravity(np.array([0.3, 1.0, -2.0])), 0.0, atol=1e-12)


def test_with_inertia_scale_planar_closed_form(planar):
    scale = np.array([0.5, 1.3, 2.0])
    heavy = planar.with_inertia_scale(scale)
    np.testing.assert_allclose(heavy.inertia_scale, scale)
    np.testing.assert_allclose(planar.inertia_scale, np.ones(3))
    for q in np.random.default_rng(11).uniform(-np.pi, np.pi, size=(10, 3)):
        np.testing.assert_allclose(heavy.mass_matrix(q), rods_mass_matrix(q, scale), rtol=0,
                                   atol=1e-9)
        # kinematics unchanged, the original robot untouched
        for a, b in zip(heavy.kinematics(q), planar.kinematics(q), strict=True):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_allclose(planar.mass_matrix(q), rods_mass_matrix(q), atol=1e-9)


def test_with_inertia_scale_uniform_scales_dynamics(panda):
    heavy = panda.with_inertia_scale(np.full(7, 2.0))
    rng = np.random.default_rng(12)
    q, v = random_q(panda, rng), rng.normal(size=7)
    np.testing.assert_allclose(heavy.mass_matrix(q), 2 * panda.mass_matrix(q), rtol=1e-12)
    np.testing.assert_allclose(heavy.nonlinear_effects(q, v), 2 * panda.nonlinear_effects(q, v),
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(heavy.gravity(q), 2 * panda.gravity(q), rtol=1e-12, atol=1e-12)
    assert np.abs(panda.gravity(q)).max() > 1.0  # the Panda is not in a horizontal plane
    # scales compose
    twice = panda.with_inertia_scale(np.full(7, 0.5)).with_inertia_scale(np.full(7, 4.0))
    np.testing.assert_allclose(twice.inertia_scale, np.full(7, 2.0))
    np.testing.assert_allclose(twice.mass_matrix(q), heavy.mass_matrix(q), rtol=1e-12)


# ----------------------------------------------------------------------------- pickling
def _assert_same_robot(a: Robot, b: Robot, q: np.ndarray) -> None:
    assert type(b) is Robot
    assert (b.name, b.n, b.m, b.rows, b.output_name, b.ee_frame) == (
        a.name, a.n, a.m, a.rows, a.output_name, a.ee_frame)
    assert b.joint_names == a.joint_names
    np.testing.assert_array_equal(b.inertia_scale, a.inertia_scale)
    for x, y in zip(b.kinematics(q), a.kinematics(q), strict=True):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(b.mass_matrix(q), a.mass_matrix(q))
    np.testing.assert_array_equal(b.nonlinear_effects(q, q), a.nonlinear_effects(q, q))


def test_pickle_round_trip(any_robot):
    q = random_q(any_robot, np.random.default_rng(13))
    _assert_same_robot(any_robot, pickle.loads(pickle.dumps(any_robot)), q)
    scaled = any_robot.with_inertia_scale(np.linspace(0.5, 1.5, any_robot.n))
    back = pickle.loads(pickle.dumps(scaled))
    _assert_same_robot(scaled, back, q)
    assert not np.allclose(back.mass_matrix(q), any_robot.mass_matrix(q))


def test_pickle_of_a_renamed_planar_copy(planar):
    q = np.array([0.1, 0.2, 0.3])
    twice = planar.with_inertia_scale([2.0, 1.0, 1.0]).with_inertia_scale([1.0, 3.0, 1.0])
    back = pickle.loads(pickle.dumps(twice))
    np.testing.assert_allclose(back.mass_matrix(q), rods_mass_matrix(q, [2.0, 3.0, 1.0]),
                               atol=1e-9)
    assert back.name == "planar_3r"


def test_bare_model_robot_does_not_pickle():
    model = pin.buildModelFromUrdf(str(shipped_urdf("planar_3r")))
    bare = Robot(model, "ee", "xy")
    assert bare.n == 3
    with pytest.raises(TypeError, match="bare Pinocchio model"):
        pickle.dumps(bare)


# ----------------------------------------------------------------------------- invalid input
Q3 = np.zeros(3)

BAD_CALLS = [
    ("kinematics-short", lambda r: r.kinematics(np.zeros(2)),
     r"q has shape \(2,\), expected \(3,\)"),
    ("kinematics-2d", lambda r: r.kinematics(np.zeros((3, 1))), r"q has shape \(3, 1\)"),
    ("kinematics-scalar", lambda r: r.kinematics(0.0), r"q has shape \(\), expected \(3,\)"),
    ("kinematics-list", lambda r: r.kinematics([0.0] * 4), r"q has shape \(4,\)"),
    ("kinematics-text", lambda r: r.kinematics("abc"), r"q = 'abc' is not numeric"),
    ("kinematics-nan", lambda r: r.kinematics([0.0, np.nan, 0.0]), r"q contains non-finite"),
    ("kinematics-inf", lambda r: r.kinematics([np.inf, 0.0, 0.0]), r"q contains non-finite"),
    ("kinematics-neg-inf", lambda r: r.kinematics(np.array([np.inf, -np.inf, 0.0])),
     r"q contains non-finite .* at index \((np\.int64\()?0\)?,\)"),  # see _validation
    ("jacobian-short", lambda r: r.jacobian(np.zeros(2)), r"q has shape \(2,\)"),
    ("jacobian-nan", lambda r: r.jacobian(np.array([np.nan, 0.0, 0.0])), "non-finite"),
    ("hessian-nan", lambda r: r.hessian(np.array([0.0, 0.0, np.nan])), "non-finite"),
    ("output-long", lambda r: r.output(np.zeros(4)), r"q has shape \(4,\)"),
    ("output-inf", lambda r: r.output(np.array([0.0, np.inf, 0.0])), "non-finite"),
    ("pin_configuration", lambda r: r.pin_configuration(np.zeros(2)), r"q has shape \(2,\)"),
    ("mass_matrix-short", lambda r: r.mass_matrix(np.zeros(2)), r"q has shape \(2,\)"),
    ("mass_matrix-nan", lambda r: r.mass_matrix(np.full(3, np.nan)), "q contains non-finite"),
    ("gravity-short", lambda r: r.gravity(np.zeros(2)), r"q has shape \(2,\)"),
    ("nle-v-shape", lambda r: r.nonlinear_effects(Q3, np.zeros(2)), r"v has shape \(2,\)"),
    ("nle-v-nan", lambda r: r.nonlinear_effects(Q3, [np.nan, 0, 0]), "v contains non-finite"),
    ("nle-q-inf", lambda r: r.nonlinear_effects([np.inf, 0, 0], Q3), "q contains non-finite"),
    ("coriolis-v-shape", lambda r: r.coriolis_matrix(Q3, np.zeros((3, 3))),
     r"v has shape \(3, 3\)"),
    ("coriolis-v-inf", lambda r: r.coriolis_matrix(Q3, [0, 0, np.inf]), "v contains non-finite"),
    ("fd-tau-shape", lambda r: r.forward_dynamics(Q3, Q3, np.zeros(4)), r"tau has shape \(4,\)"),
    ("fd-tau-nan", lambda r: r.forward_dynamics(Q3, Q3, [0, np.nan, 0]),
     "tau contains non-finite"),
    ("fd-tau-inf", lambda r: r.forward_dynamics(Q3, Q3, [0, -np.inf, 0]),
     "tau contains non-finite"),
    ("fd-v-nan", lambda r: r.forward_dynamics(Q3, [np.nan, 0, 0], Q3), "v contains non-finite"),
    ("id-a-shape", lambda r: r.inverse_dynamics(Q3, Q3, np.zeros(2)), r"a has shape \(2,\)"),
    ("id-a-nan", lambda r: r.inverse_dynamics(Q3, Q3, [np.nan, 0, 0]), "a contains non-finite"),
    ("batch-columns", lambda r: r.kinematics_batch(np.zeros((5, 2))),
     r"Q has shape \(5, 2\), expected \(any, 3\)"),
    ("batch-1d", lambda r: r.kinematics_batch(np.zeros(3)), r"Q has shape \(3,\)"),
    ("batch-nan", lambda r: r.kinematics_batch(np.array([[0, 0, 0], [0, np.nan, 0]])),
     r"Q contains non-finite .* at index \((np\.int64\()?1\)?, (np\.int64\()?1\)?\)"),
    ("batch-inf", lambda r: r.jacobian_batch(np.full((2, 3), np.inf)), "Q contains non-finite"),
    ("output-batch-shape", lambda r: r.output_batch(np.zeros((2, 4))), r"Q has shape \(2, 4\)"),
    ("scale-shape", lambda r: r.with_inertia_scale([1.0, 1.0]), r"scale has shape \(2,\)"),
    ("scale-zero", lambda r: r.with_inertia_scale([1.0, 0.0, 1.0]), "expected every entry > 0"),
    ("scale-nan", lambda r: r.with_inertia_scale([1.0, np.nan, 1.0]), "non-finite"),
]


@pytest.mark.parametrize("call, match", [c[1:] for c in BAD_CALLS], ids=[c[0] for c in BAD_CALLS])
def test_invalid_call_arguments(planar, call, match):
    with pytest.raises(InvalidInput, match=match) as info:
        call(planar)
    assert isinstance(info.value, ValueError) and isinstance(info.value, OveractError)


def test_huge_finite_input_is_accepted(planar):
    """An input whose sum overflows is still finite: it passes (the fast check falls back)."""
    q = np.array([1e308, 1e308, 0.0])
    assert planar.mass_matrix(q).shape == (3, 3)


def _malformed_file(tmp_path):
    path = tmp_path / "broken.urdf"
    path.write_text("<robot name='x'><link name='a'></robot>")
    return path


BAD_ROBOTS = [
    ("missing-file", lambda tmp: Robot.from_urdf(tmp / "nope.urdf", "ee"), RobotFileNotFound,
     r"URDF file '.*nope\.urdf' not found"),
    ("malformed-xml", lambda tmp: Robot.from_urdf("<robot name='x'><link name='a'></robot>", "a"),
     RobotModelError, "cannot parse the URDF string as URDF"),
    ("malformed-file", lambda tmp: Robot.from_urdf(_malformed_file(tmp), "a"), RobotModelError,
     r"cannot parse '.*broken\.urdf' as URDF"),
    ("unknown-frame", lambda tmp: Robot.from_urdf(shipped_urdf("planar_3r"), "tool"), UnknownName,
     r"end-effector frame 'tool' does not exist; frames: .*link3.*, ee"),
    ("unknown-output", lambda tmp: Robot.from_urdf(shipped_urdf("planar_3r"), "ee", output="xyz"),
     UnknownName, r"unknown output 'xyz'; expected one of \['orientation', 'pose', 'position', "
     r"'xy'\]"),
    ("output-row-3", lambda tmp: Robot.from_urdf(shipped_urdf("planar_3r"), "ee", output=[0, 3]),
     InvalidInput, r"output rows \[0, 3\] invalid"),
    ("output-repeated", lambda tmp: Robot.from_urdf(shipped_urdf("planar_3r"), "ee",
                                                    output=[1, 1]),
     InvalidInput, r"output rows \[1, 1\] invalid"),
    ("output-empty", lambda tmp: Robot.from_urdf(shipped_urdf("planar_3r"), "ee", output=[]),
     InvalidInput, r"output rows \[\] invalid"),
    ("output-number", lambda tmp: Robot.from_urdf(shipped_urdf("planar_3r"), "ee", output=2),
     InvalidInput, r"output = 2, expected 'xy', 'position' or a list of rows"),
    ("planar-joint", lambda tmp: Robot.from_urdf(_one_joint_urdf("planar"), "b"),
     RobotModelError, r"joint 'j' is a floating base \(JointModelPlanar\): load the robot with "
     r"fixed_base=True"),
    ("floating-joint", lambda tmp: Robot.from_urdf(_one_joint_urdf("floating"), "b"),
     RobotModelError, r"joint 'j' is a floating base \(JointModelFreeFlyer\)"),
    ("no-joint", lambda tmp: Robot.from_urdf("<robot name='x'><link name='a'/></robot>", "a"),
     RobotModelError, r"end-effector frame 'a' is on no chain: .* the model has no joint"),
    ("no-joint-default", lambda tmp: Robot.from_urdf("<robot name='x'><link name='a'/></robot>"),
     RobotModelError, r"model 'x' has no joint: no chain to control"),
    ("frame-on-no-chain", lambda tmp: Robot.from_urdf(shipped_urdf("planar_3r"), "base_link"),
     RobotModelError, r"end-effector frame 'base_link' is on no chain: it is attached to the "
     r"fixed base \(no joint moves it\); the default end effector is 'ee'"),
    ("locked-unknown", lambda tmp: Robot.from_urdf(shipped_urdf("planar_3r"), locked={"j9": 0}),
     UnknownName, r"locked joint 'j9' does not exist; joints: joint1, joint2, joint3"),
    ("chain-all-locked", lambda tmp: Robot.from_urdf(
        shipped_urdf("planar_3r"), locked={"joint1": 0, "joint2": 0, "joint3": 0}),
     RobotModelError, r"the chain of end-effector frame 'ee' has no actuated joint: its joints "
     r"\['joint1', 'joint2', 'joint3'\] are all locked"),
    ("erd-unknown-robot", lambda tmp: Robot.from_example_robot_data("nope", "x"), UnknownName,
     r"example-robot-data has no robot 'nope'; available: .*panda"),
    ("erd-unknown-frame", lambda tmp: Robot.from_example_robot_data("panda", "hand_tcp"),
     UnknownName, r"end-effector frame 'hand_tcp' does not exist; frames: .*panda_hand_tcp"),
    ("erd-unknown-output", lambda tmp: Robot.from_example_robot_data("panda", "panda_hand_tcp",
                                                                     output="z"),
     UnknownName, r"unknown output 'z'"),
    ("unknown-shipped", lambda tmp: shipped_urdf("nope"), UnknownName,
     r"no shipped URDF named 'nope'; shipped robots: .*planar_3r"),
]


@pytest.mark.parametrize("build, error, match", [c[1:] for c in BAD_ROBOTS],
                         ids=[c[0] for c in BAD_ROBOTS])
def test_invalid_robot_descriptions(tmp_path, build, error, match):
    with pytest.raises(error, match=match):
        build(tmp_path)


def test_errors_carry_their_data(tmp_path):
    with pytest.raises(UnknownName) as info:
        Robot.from_urdf(shipped_urdf("planar_3r"), "tool")
    assert info.value.name == "tool" and "ee" in info.value.valid
    assert isinstance(info.value, KeyError)
    with pytest.raises(FileNotFoundError) as missing:
        Robot.from_urdf(tmp_path / "nope.urdf", "ee")
    assert missing.value.path == tmp_path / "nope.urdf"


# ----------------------------------------------------------------------------- docs
@pytest.mark.parametrize("module", ["", ".model", ".kinematics", ".dynamics", ".coordinates",
                                    ".batch", ".loading", ".chains", ".output", ".resources",
                                    ".workspace"])
def test_module_examples_run(module):
    mod = importlib.import_module("overact_pin.robot" + module)
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0
    if module in ("", ".model", ".kinematics"):
        assert result.attempted > 5


def test_robot_is_immutable_after_construction(planar):
    """Every attribute is set by the constructor; variants are new robots."""
    with pytest.raises(AttributeError, match="Robot is immutable: cannot set 'name'"):
        planar.name = "other"
    with pytest.raises(AttributeError, match="immutable"):
        del planar.model
    heavy = planar.with_inertia_scale([2.0, 1.0, 1.0])
    assert (heavy.name, heavy.output_name, heavy.m) == (planar.name, planar.output_name, 2)
    with pytest.raises(AttributeError, match="immutable"):
        heavy.output_name = "position"


def test_constructors_set_the_name_without_mutation():
    assert Robot.from_urdf(shipped_urdf("planar_3r"), "ee", output="xy", name="arm").name == "arm"
    panda = Robot.from_example_robot_data("panda", "panda_hand_tcp", label="franka")
    assert panda.name == "franka"
    twin = pickle.loads(pickle.dumps(panda.with_inertia_scale(np.full(7, 1.5))))
    assert twin.name == "franka"
    np.testing.assert_array_equal(twin.inertia_scale, np.full(7, 1.5))
