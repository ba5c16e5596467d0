"""The vectorised rotation pass against Pinocchio's forward kinematics and frame Jacobians."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from overact_pin.exceptions import RobotModelError
from overact_pin.outputs.base import frame_jacobian
from overact_pin.outputs.batch_rotations import BatchRotations, joint_kind, supported
from overact_pin.systems import cmg

MIXED_URDF = """<?xml version="1.0"?>
<robot name="mixed">
  <link name="base"/>
  <joint name="a" type="revolute"><parent link="base"/><child link="la"/>
    <origin xyz="0.1 -0.2 0.3" rpy="0.3 -0.5 0.7"/><axis xyz="0 0.6 0.8"/>
    <limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
  <link name="la"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0"
    izz="1"/></inertial></link>
  <joint name="b" type="prismatic"><parent link="la"/><child link="lb"/>
    <origin xyz="0.2 0 0" rpy="-0.4 0.1 0.2"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
  <link name="lb"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0"
    izz="1"/></inertial></link>
  <joint name="c" type="continuous"><parent link="lb"/><child link="lc"/>
    <origin xyz="0 0.3 0" rpy="0.9 0.2 -0.3"/><axis xyz="0.36 0.48 0.8"/></joint>
  <link name="lc"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0"
    izz="1"/></inertial></link>
  <joint name="d" type="continuous"><parent link="la"/><child link="ld"/>
    <origin xyz="0 0 0.2" rpy="0.1 0.2 0.3"/><axis xyz="1 0 0"/></joint>
  <link name="ld"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0"
    izz="1"/></inertial></link>
  <joint name="e" type="prismatic"><parent link="ld"/><child link="le"/>
    <origin xyz="0.1 0.1 0" rpy="0 0.5 0"/><axis xyz="0.6 0 0.8"/>
    <limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
  <link name="le"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0"
    izz="1"/></inertial></link>
  <joint name="tip" type="fixed"><parent link="lc"/><child link="tip_link"/>
    <origin xyz="0.1 0.2 0.3" rpy="0.4 0.5 0.6"/></joint>
  <link name="tip_link"/>
</robot>
"""


def _mixed_model() -> pin.Model:
    """Unaligned revolute, prismatic, unaligned continuous and aligned joints in a tree."""
    return pin.buildModelFromXML(MIXED_URDF)


def _random_q(model, rng, size):
    qs = []
    for _ in range(size):
        q = np.empty(model.nq)
        for j in range(1, model.njoints):
            jm = model.joints[j]
            if jm.nq == 2:
                a = rng.uniform(-np.pi, np.pi)
                q[jm.idx_q:jm.idx_q + 2] = np.cos(a), np.sin(a)
            else:
                q[jm.idx_q] = rng.uniform(-2, 2)
        qs.append(q)
    return np.stack(qs)


@pytest.mark.parametrize("which", ["cmg", "panda", "mixed"])
def test_against_pinocchio(which, panda_model):
    model = {"cmg": cmg.build_model, "panda": lambda: panda_model, "mixed": _mixed_model}[which]()
    frames = [f for f in range(1, model.nframes)]
    Q = _random_q(model, np.random.default_rng(1), 20)
    R, Jw = BatchRotations(model).frames(Q, frames)
    data = model.createData()
    for b, q in enumerate(Q):
        pin.computeJointJacobians(model, data, q)
        for i, fid in enumerate(frames):
            M = pin.updateFramePlacement(model, data, fid)
            np.testing.assert_allclose(R[b, i], M.rotation, atol=1e-13)
            np.testing.assert_allclose(Jw[b, i], frame_jacobian(model, data, fid)[3:],
                                       atol=1e-13)


def test_joint_kinds_and_rejection(panda_model):
    model = _mixed_model()
    kinds = [joint_kind(model, j)[0] for j in range(1, model.njoints)]
    assert kinds == ["revolute", "prismatic", "continuous", "continuous", "prismatic"]
    assert supported(model) and supported(panda_model)
    ball = pin.Model()
    ball.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    assert joint_kind(ball, 1) is None and not supported(ball)
    with pytest.raises(RobotModelError, match="'ball'.*3 degrees of freedom"):
        BatchRotations(ball)
