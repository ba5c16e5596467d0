"""Robot with an output object: frame position (bit for bit), pose, CMG momentum, bad inputs."""

from __future__ import annotations

import pickle

import numpy as np
import pinocchio as pin
import pytest

from overact_pin import Robot, make_allocator
from overact_pin.allocators import available_allocators
from overact_pin.exceptions import InvalidInput, RobotModelError, UnknownName
from overact_pin.outputs import FramePose, FramePosition, WeightedFrameAxes
from overact_pin.robot import shipped_urdf
from overact_pin.systems import cmg

PANDA_Q0 = np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8])


@pytest.fixture(scope="module")
def cluster() -> Robot:
    return Robot.cmg_pyramid()


@pytest.fixture(scope="module")
def panda_pose() -> Robot:
    return Robot.from_example_robot_data("panda", "panda_hand_tcp", output="pose")


def test_row_selection_equals_frame_position_bit_for_bit(planar):
    as_object = Robot(planar.model, "ee", FramePosition(planar.model, "ee", rows=(0, 1)))
    assert as_object.m == 2 and as_object.n == 3 and as_object.output_name == "FramePosition"
    rng = np.random.default_rng(0)
    Q = rng.uniform(-np.pi, np.pi, (20, 3))
    for q in Q:
        for a, b in zip(planar.kinematics(q), as_object.kinematics(q), strict=True):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(planar.jacobian(q), as_object.jacobian(q))
        np.testing.assert_array_equal(planar.output(q), as_object.output(q))
    for a, b in zip(planar.kinematics_batch(Q), as_object.kinematics_batch(Q), strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(planar.base_output, as_object.base_output)


def test_cmg_pyramid_matches_wie_closed_form(cluster):
    assert (cluster.n, cluster.m) == (4, 3)
    assert cluster.joint_names == list(cmg.GIMBAL_JOINTS)
    assert cluster.output_name == "momentum"
    np.testing.assert_allclose(cluster.base_output, 0.0, atol=1e-15)
    rng = np.random.default_rng(1)
    D = rng.uniform(-np.pi, np.pi, (1000, 4))
    Y, J, H = cluster.kinematics_batch(D)
    np.testing.assert_allclose(Y, cmg.momentum(D), atol=1e-12)
    np.testing.assert_allclose(J, cmg.momentum_jacobian(D), atol=1e-12)
    np.testing.assert_allclose(H, cmg.momentum_hessian(D), atol=1e-12)
    for d in D[:50]:
        y, j, h = cluster.kinematics(d)
        np.testing.assert_allclose(y, cmg.momentum(d), atol=1e-12)
        np.testing.assert_allclose(j, cmg.momentum_jacobian(d), atol=1e-12)
        np.testing.assert_allclose(h, cmg.momentum_hessian(d), atol=1e-12)
        np.testing.assert_array_equal(cluster.jacobian(d), j)
    other = Robot.cmg_pyramid(beta=np.deg2rad(30.0), h0=2.0)
    d = D[0]
    np.testing.assert_allclose(other.output(d),
                               cmg.momentum(d, beta=np.deg2rad(30.0), h0=2.0), atol=1e-12)


def test_cmg_pyramid_pickles_and_has_gimbal_dynamics(cluster):
    copy = pickle.loads(pickle.dumps(cluster))
    d = np.array([0.3, -0.2, 0.5, 0.1])
    np.testing.assert_array_equal(copy.output(d), cluster.output(d))
    np.testing.assert_allclose(cluster.gravity(d), 0.0, atol=1e-15)  # a spacecraft
    M = cluster.mass_matrix(d)
    assert M.shape == (4, 4) and np.all(np.linalg.eigvalsh(M) > 0)


def test_actuated_joints_are_the_union_of_the_output_frames_supports():
    """A tree: the unlocked CMG model's output moves every gimbal and rotor."""
    model = cmg.build_model()
    robot = Robot(model, None, cmg.momentum_output(model))
    assert robot.n == 8 and robot.m == 3
    assert robot.joint_kinds.count("continuous") == 4  # the rotors' (cos, sin) pairs
    # only two rotor frames: the other gimbals and rotors move none of them
    two = WeightedFrameAxes(model, cmg.ROTOR_FRAMES[:2], [(0, 1, 0)] * 2, [1.0, 1.0])
    with pytest.raises(RobotModelError, match="do not move the output's frames"):
        Robot(model, None, two)


def test_kappa_reference_is_one_on_the_planar_arm_and_scales_elsewhere(planar, cluster):
    assert planar.kappa_reference == 1.0
    assert cluster.kappa_reference == pytest.approx(17.26, rel=1e-3)


def _tracking_error(robot, name, q0, *, seconds=1.0, speed=0.1, **overrides):
    """Largest ‖J q̇ − ẏ_d‖ / ‖ẏ_d‖ after the first 0.1 s of a constant command."""
    alloc = make_allocator(name, robot, **overrides)
    alloc.reset(q0)
    rng = np.random.default_rng(1)
    u = rng.normal(size=robot.m)
    ydot = speed * u / np.linalg.norm(u)
    q, errors = q0.copy(), []
    for _ in range(int(round(seconds / alloc.ts))):
        rate = alloc.step(q, ydot)
        assert np.all(np.isfinite(rate))
        errors.append(np.linalg.norm(robot.jacobian(q) @ rate - ydot) / speed)
        q = q + alloc.ts * rate
    return max(errors[10:]), q


@pytest.mark.parametrize("name", available_allocators())
def test_panda_pose_every_allocator_runs_finite_and_tracks(panda_pose, name):
    assert (panda_pose.n, panda_pose.m) == (7, 6)
    err, q = _tracking_error(panda_pose, name, PANDA_Q0, seconds=0.5)
    J = panda_pose.jacobian(q)
    assert np.linalg.det(J @ J.T) > 1e-3  # stayed away from singularities
    # measured: pinv, gradient_projection ~1e-15; dls, qp 0.0016; ekf 0.030; sr_dither 0.109
    # (its λ0 = 0.01 is an absolute damping, of the size of this JJᵀ's small eigenvalues)
    bound = {"ekf": 0.05, "sr_dither": 0.15, "dls": 0.01, "qp": 0.01}.get(name, 1e-9)
    assert err < bound


def test_scale_free_kappa_lets_the_untuned_ekf_track(cluster, planar):
    """The default EKF tracks on the cluster and the Panda away from singularities.

    Measured (max ‖J q̇ − ẏ_d‖/‖ẏ_d‖ over 0.1–1 s, ‖ẏ_d‖ = 0.1): CMG 0.0068, Panda position
    0.030 (0.040 before its output covariances were scaled, issue 17), and on the planar arm
    scaled down 10× (det JJᵀ 10⁴ times smaller, command 0.01 m/s) 0.047 — the paper's arm's
    own error at 0.1 m/s, the filter seeing the same problem in other units
    (tests/robot/test_characteristic.py) — against 3.0 with the paper's unscaled κ (it pushes
    off everywhere; 0.77 with d_ref but the covariances unscaled, before issue 17).
    """
    panda = Robot.from_example_robot_data("panda", "panda_hand_tcp")
    d0 = np.array([0.3, -0.2, 0.5, 0.1])
    for robot, q0, bound in ((cluster, d0, 0.01), (panda, PANDA_Q0, 0.05)):
        err, _ = _tracking_error(robot, "ekf", q0)
        assert err < bound, (robot.name, err)
    text = shipped_urdf("planar_3r").read_text().replace("0.4 0 0", "0.04 0 0")
    tiny = Robot.from_urdf(text, "ee", output="xy", load_geometry=False)
    assert tiny.reach == pytest.approx(0.12)
    assert tiny.kappa_reference == pytest.approx(1e-4, rel=1e-9)  # det JJᵀ scales as length⁴
    q0 = np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3])
    scaled, _ = _tracking_error(tiny, "ekf", q0, seconds=0.5, speed=0.01)
    unscaled, _ = _tracking_error(tiny, "ekf", q0, seconds=0.5, speed=0.01,
                                  kappa_gain=1000.0 * tiny.kappa_reference)
    # κ no longer pushes off everywhere, and with the output covariances scaled the small arm
    # tracks exactly as the paper's arm does at ten times the speed
    paper, _ = _tracking_error(planar, "ekf", q0, seconds=0.5, speed=0.1)
    assert scaled == pytest.approx(paper, rel=1e-6) and unscaled > 50 * scaled, (scaled,
                                                                                 unscaled)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_internal_singularity_pinv_stuck_ekf_and_sr_dither_leave(cluster, sign):
    """From the elliptic singularity δ = (−90°, 0, 90°, 0), ḣ_d = ±1 h0/s along x for 1 s."""
    d0 = np.deg2rad([-90.0, 0.0, 90.0, 0.0])
    J0 = cluster.jacobian(d0)
    assert abs(np.linalg.det(J0 @ J0.T)) < 1e-25
    cmd = np.array([sign, 0.0, 0.0])
    moved = {}
    for name in ("pinv", "ekf", "sr_dither"):
        alloc = make_allocator(name, cluster)
        alloc.reset(d0)
        q = d0.copy()
        for _ in range(100):
            q = q + alloc.ts * alloc.step(q, cmd)
        dh = cluster.output(q) - cluster.output(d0)
        moved[name] = (float(np.linalg.norm(q - d0)), float(dh[0]))
    assert moved["pinv"][0] < 1e-12
    # measured: EKF +x: ‖Δδ‖ 2.07 rad, Δh_x 0.833 h0; −x: 1.70 rad, −0.922 h0;
    # SR-dither +x: 0.299 rad, 0.009 h0; −x: 1.579 rad, −0.743 h0
    assert moved["ekf"][0] > 1.5 and sign * moved["ekf"][1] > 0.8
    assert moved["sr_dither"][0] > 0.25


class _WrongShape:
    """A user output whose Jacobian has the wrong shape."""

    def __init__(self, model):
        self.model, self.m, self.nv = model, 2, model.nv
        self.frame_ids = (model.getFrameId("ee"),)

    def kinematics(self, data, q):
        return np.zeros(2), np.zeros((2, self.nv + 1)), np.zeros((2, self.nv, self.nv))


def test_bad_outputs(planar):
    model = planar.model
    bad = Robot(model, "ee", _WrongShape(model))
    with pytest.raises(InvalidInput, match=r"Jacobian has shape \(2, 4\), expected \(2, 3\)"):
        bad.kinematics(np.zeros(3))
    with pytest.raises(InvalidInput, match="weights"):
        WeightedFrameAxes(model, ["ee", "ee"], [(1, 0, 0)] * 2, [1.0, 2.0, 3.0])
    with pytest.raises(UnknownName, match="nope"):
        FramePosition(model, "nope")
    with pytest.raises(UnknownName, match="nope"):
        Robot(model, "nope", "pose")
    with pytest.raises(InvalidInput, match="m = 6 .* n = 3"):
        Robot(model, "ee", FramePose(model, "ee"))
    other = pin.buildModelFromUrdf(str(shipped_urdf("cmg_pyramid")))
    with pytest.raises(InvalidInput, match="expected the robot's model"):
        Robot(model, "ee", FramePosition(other, other.frames[-1].name))
    with pytest.raises(UnknownName, match="pose"):
        Robot.planar_3r().from_urdf(shipped_urdf("planar_3r"), "ee", output="posture")


def test_manoeuvres_run_on_a_six_dimensional_pose(panda_pose):
    """The suite's directions come from unit_directions for any m (here m = 6)."""
    from overact_pin import ManeuverSuite, evaluate_open_loop
    from overact_pin.directions import unit_directions

    suite = ManeuverSuite(n_directions=6, t_max=0.2)
    np.testing.assert_array_equal(suite.directions(6), unit_directions(6, 6))
    res = evaluate_open_loop(panda_pose, "pinv", suite)
    assert res.y.shape == (6, 21, 6) and np.all(np.isfinite(res.deviation_deg))
