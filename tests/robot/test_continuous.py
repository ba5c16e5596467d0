"""Continuous joints (nq ≠ nv): one angle per joint in ``q`` is exact (issue 17 item 1).

A continuous joint is a point of SO(2), stored by Pinocchio as ``(cos θ, sin θ)``; the Robot's
``q`` holds the angle θ and builds the pair internally. Integrating the angle (``q + Ts q̇``, as
every simulation does) is Pinocchio's ``integrate`` on SO(2) exactly: rotating (cos θ, sin θ) by
Ts q̇ gives (cos(θ + Ts q̇), sin(θ + Ts q̇)). These tests check that against Pinocchio, so the
simulations need no change for kinova or bravo7.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from overact_pin import Robot

CONTINUOUS_ARM = """<?xml version="1.0"?>
<robot name="continuous_arm"><link name="base"/>""" + "".join(
    f"""<joint name="j{i}" type="{'continuous' if i % 2 else 'revolute'}">
  <parent link="{'base' if i == 1 else f'l{i - 1}'}"/><child link="l{i}"/>
  <origin xyz="0 0.05 0.3" rpy="0.3 0 0"/><axis xyz="{'0 0 1' if i % 2 else '0 1 0'}"/>
  <limit lower="-2" upper="2" velocity="2" effort="10"/></joint>
<link name="l{i}"><inertial><origin xyz="0 0 0.15"/><mass value="1"/>
  <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.002"/></inertial></link>"""
    for i in range(1, 6)) + """
<joint name="tip_joint" type="fixed"><parent link="l5"/><child link="tip"/>
  <origin xyz="0 0 0.2"/></joint><link name="tip"/></robot>"""


@pytest.fixture(scope="module")
def arm() -> Robot:
    return Robot.from_urdf(CONTINUOUS_ARM, "tip", load_geometry=False)


def test_the_arm_has_continuous_joints(arm):
    assert arm.joint_kinds == ["continuous", "revolute"] * 2 + ["continuous"]
    assert (arm.n, arm.model.nq, arm.model.nv) == (5, 8, 5)


def test_angle_integration_is_pinocchios_integrate(arm):
    rng = np.random.default_rng(0)
    for _ in range(200):
        q = rng.uniform(-np.pi, np.pi, arm.n)
        v = rng.normal(size=arm.n) * 3.0
        dt = 0.01
        exact = pin.integrate(arm.model, arm.pin_configuration(q), v * dt)
        np.testing.assert_allclose(arm.pin_configuration(q + dt * v), exact, atol=1e-15, rtol=0)
    # Pinocchio's difference of the two configurations is the angle step, on the same chart
    q, v = rng.uniform(-3, 3, arm.n), rng.normal(size=arm.n)
    dq = pin.difference(arm.model, arm.pin_configuration(q), arm.pin_configuration(q + 0.01 * v))
    np.testing.assert_allclose(dq, 0.01 * v, atol=1e-15)


def test_output_derivatives_with_plain_angles(arm):
    """J and H of the plain-angle chart against central differences of y(q) (Pinocchio q)."""
    rng = np.random.default_rng(1)
    q = rng.uniform(-2, 2, arm.n)
    y, J, H = arm.kinematics(q)
    h = 1e-6
    for k in range(arm.n):
        e = np.zeros(arm.n)
        e[k] = h
        np.testing.assert_allclose((arm.output(q + e) - arm.output(q - e)) / (2 * h), J[:, k],
                                   atol=1e-8)
        np.testing.assert_allclose((arm.jacobian(q + e) - arm.jacobian(q - e)) / (2 * h),
                                   H[:, :, k], atol=1e-7)
