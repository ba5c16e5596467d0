"""The output's own scale (issue 17): the EKF's output covariances scale-free, 1 where calibrated.

Independent checks: the scale is exactly 1 on the planar arm and the CMG pyramid (every number
of their runs unchanged); geometric similarity on the planar arm with every link 0.1 as long
(the scale is the length ratio, and the scaled filter at a tenth of the speed turns the joints
exactly as the paper's arm does); a cluster of rotor momentum h0 gets h0; a pose output scales
its position rows only; both backends see the same scaled defaults.
"""

from __future__ import annotations

import numpy as np
import pytest

from overact_pin import EKFParams, Robot, make_allocator
from overact_pin.maneuvers import ManeuverSuite
from overact_pin.open_loop import evaluate_open_loop
from overact_pin.outputs import FrameOrientation
from overact_pin.robot import characteristic, shipped_urdf
from overact_pin.tuning import SearchSpace

#: Link-length factor of the small planar arm.
K = 0.1


@pytest.fixture(scope="module")
def tiny() -> Robot:
    """The planar arm with every link K times as long (reach 0.12 m)."""
    text = shipped_urdf("planar_3r").read_text().replace("0.4 0 0", f"{0.4 * K:g} 0 0")
    robot = Robot.from_urdf(text, "ee", output="xy", load_geometry=False)
    assert robot.reach == pytest.approx(1.2 * K)
    return robot


def test_one_exactly_where_the_numbers_were_calibrated(planar):
    assert planar.output_scale == (1.0, 1.0)
    assert EKFParams().resolve(planar) == EKFParams.default(3, 2)
    cmg = Robot.cmg_pyramid()
    assert characteristic.row_kinds(cmg) == ("momentum",) * 3
    assert cmg.output_scale == (1.0, 1.0, 1.0)
    assert EKFParams().resolve(cmg) == EKFParams.default(4, 3)


def test_the_planar_search_space_is_unchanged(planar):
    full = SearchSpace.default(planar)
    center = np.repeat(np.log10([1e-4, 1e-6, 1e-6, 1e-8, 1e-8, 2.5e-3]), [3, 3, 2, 2, 3, 3])
    assert full.lower == tuple(center - 2.0) and full.upper == tuple(center + 2.0)
    tied = SearchSpace.default(planar, form="tied")
    assert tied.lower == tuple(np.log10([1e-4, 1e-6, 1e-6, 1e-8, 1e-8, 2.5e-3]) - 2.0)


def test_a_smaller_arm_scales_with_its_length(tiny):
    s = tiny.output_scale
    np.testing.assert_allclose(s, K, rtol=1e-12)  # det J Jᵀ scales as length⁴
    p = EKFParams().resolve(tiny)
    ref = EKFParams.default(3, 2)
    assert p.qd[:6] == ref.qd[:6] and p.rd[2:] == ref.rd[2:]  # the blocks in radians
    np.testing.assert_allclose(p.qd[6:], np.array(ref.qd[6:]) * K**2, rtol=1e-12)
    np.testing.assert_allclose(p.rd[:2], np.array(ref.rd[:2]) * K**2, rtol=1e-12)
    space = SearchSpace.default(tiny)
    np.testing.assert_allclose(space.center, np.log10(np.r_[p.qd, p.rd]), rtol=0, atol=1e-14)
    tied = SearchSpace.default(tiny, form="tied")
    np.testing.assert_allclose(10.0 ** tied.center[[2, 3]], [1e-6 * K**2, 1e-8 * K**2],
                               rtol=1e-12)


def _rates(robot, speed, q0, **overrides):
    alloc = make_allocator("ekf", robot, backend="numpy", **overrides)
    alloc.reset(q0)
    q, out = q0.copy(), []
    for _ in range(100):
        qdot = alloc.step(q, speed * np.array([0.6, -0.8]))
        out.append(qdot)
        q = q + alloc.ts * qdot
    return np.array(out)


def test_geometric_similarity_same_joint_motion(planar, tiny, q0):
    """The small arm at K m/s with its scaled defaults turns its joints as the paper's at 1 m/s.

    The filter sees J, H, the command and the output covariances all K times (resp. K² times)
    the paper arm's, and κ's det(J Jᵀ)/d_ref unchanged: the same problem in other units. With
    the paper's absolute numbers instead (the defaults before issue 17) it does not.
    """
    paper = _rates(planar, 1.0, q0)
    scaled = _rates(tiny, K, q0)
    np.testing.assert_allclose(scaled, paper, rtol=0, atol=1e-9 * np.abs(paper).max())
    absolute = _rates(tiny, K, q0, qd=EKFParams.default(3, 2).qd,
                      rd=EKFParams.default(3, 2).rd)
    assert np.abs(absolute - paper).max() > 0.1 * np.abs(paper).max()


def test_a_cluster_scales_with_its_rotor_momentum():
    big = Robot.cmg_pyramid(h0=2.0)
    np.testing.assert_allclose(big.output_scale, 2.0, rtol=1e-12)  # J ∝ h0
    np.testing.assert_allclose(EKFParams().resolve(big).qd[-3:], 4e-6, rtol=1e-12)


def test_a_pose_output_scales_its_position_rows_only(panda):
    pose = Robot.from_example_robot_data("panda", "panda_hand_tcp", output="pose")
    assert characteristic.row_kinds(pose) == ("length",) * 3 + ("other",) * 3
    s = pose.output_scale
    np.testing.assert_allclose(s[:3], panda.output_scale, rtol=1e-12)
    assert 0.5 < s[0] < 1.0 and s[3:] == (1.0, 1.0, 1.0)
    tied = SearchSpace.default(pose, form="tied")  # a mixed block: its mean log10
    v3 = np.log10(EKFParams().resolve(pose).qd[-6:])
    np.testing.assert_allclose(tied.center[2], np.mean(v3), rtol=1e-15)


def test_an_orientation_output_keeps_its_units(planar):
    robot = Robot(planar.model, "ee", FrameOrientation(planar.model, "ee"))
    assert characteristic.row_kinds(robot) == ("other",) * 3
    assert robot.output_scale == (1.0, 1.0, 1.0)


def test_both_backends_see_the_scaled_defaults(tiny, q0):
    a = make_allocator("ekf", tiny, backend="numpy")
    b = make_allocator("ekf", tiny, backend="numba")
    assert a.params == b.params == EKFParams().resolve(tiny)
    state = b.compiled_planar_state()
    assert state is not None  # the compiled planar kernel
    np.testing.assert_array_equal(state[2], a.params.qd)
    np.testing.assert_array_equal(state[3], a.params.rd)
    suite = ManeuverSuite(n_directions=4, speed=K)
    ra = evaluate_open_loop(tiny, "ekf", suite, backend="numpy")
    rb = evaluate_open_loop(tiny, "ekf", suite, backend="numba")
    np.testing.assert_array_equal(ra.n_steps, rb.n_steps)
    np.testing.assert_allclose(rb.q, ra.q, rtol=0, atol=1e-9)
