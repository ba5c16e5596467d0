"""Loading without an end-effector frame, fixed_base, locked joints (issue 17 item 1)."""

from __future__ import annotations

import logging
import pickle

import numpy as np
import pytest

from overact_pin import Robot
from overact_pin.robot import shipped_urdf
from overact_pin.robot.chains import ChainChoice


def test_planar_arm_default_frame_is_its_ee(planar):
    robot = Robot.from_urdf(shipped_urdf("planar_3r"), output="xy")
    assert robot.ee_frame == "ee" and robot.chain.ee_frame_is_default
    assert planar.chain == ChainChoice("ee")  # given explicitly: nothing chosen
    q = np.array([0.3, -0.2, 0.5])
    np.testing.assert_array_equal(robot.kinematics(q)[1], planar.kinematics(q)[1])


def test_default_choice_is_logged(caplog):
    with caplog.at_level(logging.INFO, logger="overact_pin"):
        Robot.from_urdf(shipped_urdf("planar_3r"), output="xy")
    assert "end effector 'ee' (default: tip of the longest chain)" in caplog.text


def test_fixed_base_on_a_fixed_model_is_a_stated_no_op(planar):
    robot = Robot.from_urdf(shipped_urdf("planar_3r"), "ee", output="xy", fixed_base=True)
    assert robot.chain.root is None
    assert robot.chain.notes == ("fixed_base=True is a no-op: the model's root is already fixed",)
    assert (robot.n, robot.model.nq) == (planar.n, planar.model.nq)


def test_panda_default_is_the_hand_tcp_with_fingers_locked(panda):
    robot = Robot.from_example_robot_data("panda")
    assert robot.ee_frame == "panda_hand_tcp" and robot.n == 7
    assert robot.chain.locked == (("panda_finger_joint1", 0.0), ("panda_finger_joint2", 0.0))
    q = np.linspace(-1, 1, 7)
    np.testing.assert_array_equal(robot.output(q), panda.output(q))


def test_locked_values_and_pickling_keep_the_choice(four_joint_urdf):
    robot = Robot.from_urdf(four_joint_urdf, output="xy", locked={"j1": 0.5})
    assert robot.joint_names == ["j2", "j3", "j4"] and robot.chain.locked == (("j1", 0.5),)
    np.testing.assert_allclose(robot.output(np.zeros(3)), 1.2 * np.array([np.cos(0.5),
                                                                          np.sin(0.5)]))
    copy = pickle.loads(pickle.dumps(robot))
    assert copy.chain == robot.chain
    np.testing.assert_array_equal(copy.output(np.ones(3)), robot.output(np.ones(3)))
    heavy = robot.with_inertia_scale([2.0, 2.0, 2.0])
    assert heavy.chain == robot.chain


@pytest.mark.slow
@pytest.mark.parametrize("name", ["so100", "so101"])
def test_floating_root_arms_load_with_fixed_base(name):
    from overact_pin.exceptions import RobotModelError

    with pytest.raises(RobotModelError, match=r"joint 'root_joint' is a floating base "
                       r"\(JointModelFreeFlyer\): load the robot with fixed_base=True"):
        Robot.from_example_robot_data(name)
    robot = Robot.from_example_robot_data(name, fixed_base=True)
    assert robot.chain.root == "root_joint" and robot.model.nq == robot.n == 6
    y, J, H = robot.kinematics(np.full(robot.n, 0.2))
    assert np.all(np.isfinite(J)) and np.linalg.matrix_rank(J) == 3
    assert pickle.loads(pickle.dumps(robot)).chain == robot.chain


@pytest.mark.slow
@pytest.mark.parametrize(("name", "frame", "n", "locked"), [
    ("baxter", "left_gripper", 7, 12),  # the first of two identical arms; head, right arm,
    ("tiago_no_hand", "wrist_ft_tool_link", 8, 4),  # fingers locked / head, wheels locked
    ("kinova", "j2s6s200_end_effector", 6, 0),  # not a (fixed) finger link
])
def test_several_chains_keep_the_longest(name, frame, n, locked):
    robot = Robot.from_example_robot_data(name)
    assert (robot.ee_frame, robot.n, len(robot.chain.locked)) == (frame, n, locked)
