"""The chain choice of the loaders (issue 17 item 1): default tip, locked root and branches."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from overact_pin.exceptions import InvalidInput, RobotModelError, UnknownName
from overact_pin.robot.chains import (
    ChainChoice,
    chain_of,
    default_end_effector,
    lock_floating_root,
    reduce_to_chain,
)


def _joint(name, parent, child, kind="revolute", xyz="0 0 0.1", axis="0 0 1"):
    limit = '<limit lower="-2" upper="2" velocity="1" effort="1"/>' if kind != "fixed" else ""
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}"/><axis xyz="{axis}"/>{limit}</joint>')


def _link(name):
    return (f'<link name="{name}"><inertial><mass value="1"/>'
            '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>')


def _urdf(joints):
    links = {"base"} | {j[2] for j in joints}
    return ('<?xml version="1.0"?><robot name="tree">' + "".join(_link(n) for n in sorted(links))
            + "".join(_joint(*j) for j in joints) + "</robot>")


#: A mobile manipulator: a torso lift, a 4-joint arm ending in a hand with two fingers and a
#: tool frame, a 2-joint head, and a continuous wheel.
MANIPULATOR = _urdf([
    ("torso", "base", "torso_link", "prismatic"),
    *[(f"a{i}", "torso_link" if i == 1 else f"l{i - 1}", f"l{i}") for i in range(1, 5)],
    ("hand_joint", "l4", "hand", "fixed"),
    ("tcp_joint", "hand", "tcp", "fixed"),
    ("finger_l", "hand", "fl", "prismatic", "0 0.02 0", "0 1 0"),
    ("finger_r", "hand", "fr", "prismatic", "0 -0.02 0", "0 -1 0"),
    ("h1", "torso_link", "head1"), ("h2", "head1", "head2"),
    ("wheel", "base", "wheel_link", "continuous"),
])

#: Two identical 3-joint arms on one base, plus a 1-joint head (Baxter's shape).
TWO_ARMS = _urdf([
    ("head", "base", "head_link"),
    *[(f"left{i}", "base" if i == 1 else f"left_l{i - 1}", f"left_l{i}") for i in range(1, 4)],
    *[(f"right{i}", "base" if i == 1 else f"right_l{i - 1}", f"right_l{i}") for i in range(1, 4)],
])


def _model(text, root=None):
    return pin.buildModelFromXML(text) if root is None else pin.buildModelFromXML(text, root)


def test_default_tip_skips_the_fingers_and_takes_the_tool_frame():
    model = _model(MANIPULATOR)
    assert default_end_effector(model) == "tcp"  # not a finger, not the head, not the wheel
    assert [model.names[j] for j in chain_of(model, "tcp")] == ["torso", "a1", "a2", "a3", "a4"]


def test_default_tip_of_identical_arms_is_the_first_arm():
    assert default_end_effector(_model(TWO_ARMS)) == "left_l3"


def test_reduce_to_chain_locks_the_other_branches_at_neutral_or_a_given_value():
    model = _model(MANIPULATOR)
    reduced, geoms, locked = reduce_to_chain(model, "tcp", [], locked={"h1": 0.5, "wheel": 1.0})
    assert geoms == []
    assert [reduced.names[j] for j in range(1, reduced.njoints)] == ["torso", "a1", "a2", "a3",
                                                                      "a4"]
    assert locked == (("finger_l", 0.0), ("finger_r", 0.0), ("h1", 0.5), ("h2", 0.0),
                      ("wheel", 1.0))  # model order
    # the locked head angle moved the head's body: compare with a reduction at neutral
    neutral, _, _ = reduce_to_chain(model, "tcp", [])
    fid = reduced.getFrameId("head2")
    d1, d0 = reduced.createData(), neutral.createData()
    pin.framesForwardKinematics(reduced, d1, pin.neutral(reduced))
    pin.framesForwardKinematics(neutral, d0, pin.neutral(neutral))
    assert not np.allclose(d1.oMf[fid].rotation, d0.oMf[fid].rotation)
    # a chain joint may be locked too (it leaves the chain)
    fixed_torso, _, _ = reduce_to_chain(model, "tcp", [], locked={"torso": 0.1})
    assert fixed_torso.nv == 4


def test_lock_floating_root():
    floating = _model(TWO_ARMS, pin.JointModelFreeFlyer())
    model, geoms, root = lock_floating_root(floating, [])
    assert root == "root_joint" and model.nq == floating.nq - 7 and model.nv == floating.nv - 6
    assert default_end_effector(model) == "left_l3"
    fixed = _model(TWO_ARMS)
    same, _, none = lock_floating_root(fixed, [])
    assert same is fixed and none is None  # a no-op on a fixed-base model


@pytest.mark.parametrize(("call", "err", "match"), [
    (lambda m: chain_of(m, "base"), RobotModelError,
     r"end-effector frame 'base' is on no chain: it is attached to the fixed base .* the default "
     r"end effector is 'tcp'"),
    (lambda m: chain_of(m, "nope"), UnknownName, r"end-effector frame 'nope' does not exist"),
    (lambda m: reduce_to_chain(m, "tcp", [], locked={"elbow": 0.0}), UnknownName,
     r"locked joint 'elbow' does not exist; joints: torso, a1"),
    (lambda m: reduce_to_chain(m, "tcp", [], locked={"h1": 3.0}), InvalidInput,
     r"locked joint 'h1' = 3.0, expected a value within its limits \[-2, 2\]"),
    (lambda m: reduce_to_chain(m, "tcp", [], locked={"h1": np.nan}), InvalidInput,
     r"locked joint 'h1' = nan, expected a finite value"),
    (lambda m: reduce_to_chain(m, "head1", [], locked={"torso": 0.0, "h1": 0.0}),
     RobotModelError, r"the chain of end-effector frame 'head1' has no actuated joint: its "
     r"joints \['torso', 'h1'\] are all locked"),
])
def test_bad_chains(call, err, match):
    with pytest.raises(err, match=match):
        call(_model(MANIPULATOR))


def test_a_model_without_joints_has_no_default_tip():
    with pytest.raises(RobotModelError, match=r"model 'tree' has no joint"):
        default_end_effector(_model(_urdf([("weld", "base", "plate", "fixed")])))


def test_choice_describes_itself():
    choice = ChainChoice("tcp", True, (("h1", 0.5),), root="root_joint",
                         notes=("fixed_base=True",))
    assert choice.describe() == ("end effector 'tcp' (default: tip of the longest chain); "
                                 "floating root 'root_joint' locked (fixed base); locked: "
                                 "h1 = 0.5; fixed_base=True")
