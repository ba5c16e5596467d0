"""Tests of overact_pin.robot.loading: joint kinds read from Pinocchio's joint models."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from overact_pin import Robot
from overact_pin.robot.loading import _joint_kind

INERTIAL = ('<inertial><mass value="1"/><origin xyz="0.2 0 0"/><inertia ixx="0.01" iyy="0.02" '
            'izz="0.03" ixy="0" ixz="0" iyz="0"/></inertial>')

#: A continuous joint about an axis that is not x, y or z (Pinocchio builds a
#: JointModelRevoluteUnboundedUnaligned, whose binding has no ``axis``), then an unaligned
#: prismatic and an unaligned revolute joint.
UNALIGNED = f"""<robot name="unaligned">
  <link name="base"/>
  <link name="l1">{INERTIAL}</link><link name="l2">{INERTIAL}</link>
  <link name="l3">{INERTIAL}</link><link name="ee"/>
  <joint name="j1" type="continuous"><parent link="base"/><child link="l1"/>
    <axis xyz="0.6 0 0.8"/></joint>
  <joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 0.6 0.8"/>
    <limit lower="-0.2" upper="0.3" effort="1" velocity="1"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.3 0.1 0" rpy="0.2 0 0.1"/><axis xyz="1 2 2"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="jee" type="fixed"><parent link="l3"/><child link="ee"/>
    <origin xyz="0.4 0 0.05"/></joint>
</robot>"""


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.from_urdf(UNALIGNED, "ee", output="position", load_geometry=False)


def test_unaligned_joint_kinds_and_axes_come_from_the_motion_subspace(robot):
    model = pin.buildModelFromXML(UNALIGNED)
    kinds = [model.joints[j].shortname() for j in range(1, model.njoints)]
    assert kinds == ["JointModelRevoluteUnboundedUnaligned", "JointModelPrismaticUnaligned",
                     "JointModelRevoluteUnaligned"]
    axes = [_joint_kind(model.joints[j]) for j in range(1, model.njoints)]
    assert [a[0] for a in axes] == ["continuous", "prismatic", "revolute"]
    np.testing.assert_allclose(axes[0][1], [0.6, 0.0, 0.8], atol=1e-15)
    np.testing.assert_allclose(axes[1][1], [0.0, 0.6, 0.8], atol=1e-15)
    np.testing.assert_allclose(axes[2][1], np.array([1.0, 2.0, 2.0]) / 3.0, atol=1e-15)
    assert robot.joint_kinds == ["continuous", "prismatic", "revolute"]
    assert robot.n == 3 and robot.model.nq == 4  # the continuous joint's (cos, sin) pair


def test_continuous_unaligned_joint_turns_about_its_axis(robot):
    """y(q) against the joint axis: turning j1 by θ rotates the output about (0.6, 0, 0.8)."""
    q = np.array([0.0, 0.1, -0.4])
    y0 = robot.output(q)
    for theta in (0.3, -2.0, 3.0):
        R = pin.exp3(theta * np.array([0.6, 0.0, 0.8]))
        np.testing.assert_allclose(robot.output(q + [theta, 0.0, 0.0]), R @ y0, atol=1e-14)


def test_unaligned_kinematics_match_finite_differences_and_the_batch(robot):
    rng = np.random.default_rng(3)
    Q = rng.uniform([-np.pi, -0.2, -3.0], [np.pi, 0.3, 3.0], size=(20, 3))
    Y, Jb, Hb = robot.kinematics_batch(Q)
    eps = 1e-6
    for b, q in enumerate(Q):
        y, J, H = robot.kinematics(q)
        np.testing.assert_allclose(Y[b], y, atol=1e-12)
        np.testing.assert_allclose(Jb[b], J, atol=1e-12)
        np.testing.assert_allclose(Hb[b], H, atol=1e-12)
        fd = np.column_stack([(robot.output(q + eps * e) - robot.output(q - eps * e)) / (2 * eps)
                              for e in np.eye(3)])
        np.testing.assert_allclose(J, fd, atol=1e-8)


def test_a_missing_mesh_is_named_in_the_warning(tmp_path):
    """Issue 10 item 7: the warning said "Argument geometry_model should be a GeometryModel"."""
    import warnings

    from overact_pin import Robot
    from overact_pin.robot import shipped_urdf

    text = Path(shipped_urdf("planar_3r")).read_text()
    old = '<geometry><cylinder radius="0.05" length="0.06"/></geometry>'
    assert old in text
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(text.replace(old, '<geometry><mesh filename="package://arm/base.stl"/>'
                                      "</geometry>", 1))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = Robot.from_urdf(urdf, "ee", output="xy")
    messages = [str(w.message) for w in caught]
    assert robot.visual_model is None
    assert any("mesh file 'package://arm/base.stl' not found" in m and str(tmp_path) in m
               for m in messages), messages
    assert not any("GeometryModel" in m for m in messages)
    # once the mesh exists where package:// points, the geometry loads (no warning)
    (tmp_path / "arm").mkdir()
    (tmp_path / "arm" / "base.stl").write_text(
        "solid b\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
        "vertex 0 1 0\nendloop\nendfacet\nendsolid b\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = Robot.from_urdf(urdf, "ee", output="xy", package_dirs=[tmp_path])
    assert robot.visual_model is not None, [str(w.message) for w in caught]
