"""Reach estimates and start configurations of robot/workspace.py, against closed forms."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from overact_pin import Robot
from overact_pin.robot import default_q0, envelope_distances, envelope_is_ball, workspace_radius
from overact_pin.robot.workspace import Q0_LIMIT_MARGIN

L1, L2, LO, HI = 0.5, 0.3, 1.0, 2.0

#: Two links in the plane; the elbow limited to [1, 2] rad: the chain cannot stretch straight.
ELBOW_URDF = f"""<?xml version="1.0"?>
<robot name="elbow">
  <link name="base"/>
  <joint name="j1" type="continuous">
    <parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
  </joint>
  <link name="l1"><inertial><origin xyz="0.25 0 0"/><mass value="1"/>
    <inertia ixx="1e-4" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/><origin xyz="{L1} 0 0"/><axis xyz="0 0 1"/>
    <limit lower="{LO}" upper="{HI}" velocity="10" effort="100"/>
  </joint>
  <link name="l2"><inertial><origin xyz="0.15 0 0"/><mass value="1"/>
    <inertia ixx="1e-4" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="tip" type="fixed"><parent link="l2"/><child link="ee"/>
    <origin xyz="{L2} 0 0"/></joint>
  <link name="ee"/>
</robot>
"""


@pytest.fixture(scope="module")
def elbow() -> Robot:
    return Robot.from_urdf(ELBOW_URDF, "ee", output="xy")


def test_workspace_radius_honours_the_joint_limits(elbow, planar):
    # the farthest point has the elbow at its lower limit: |L1 + L2 e^{i LO}|
    exact = math.sqrt(L1**2 + L2**2 + 2 * L1 * L2 * math.cos(LO))
    assert workspace_radius(elbow) == pytest.approx(exact, rel=1e-7)
    assert elbow.reach == pytest.approx(L1 + L2)  # the chain length: not attained
    assert workspace_radius(planar) == 1.2  # exactly the chain length
    assert not envelope_is_ball(elbow)  # its elbow cannot turn a full turn


def test_workspace_radius_of_a_robot_with_a_prismatic_joint_is_finite():
    """tiago's torso lift made the unbounded search overflow (L-BFGS RuntimeWarning)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tiago = Robot.from_example_robot_data("tiago_no_hand")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow warning any more
        r = workspace_radius(tiago)
    assert np.isfinite(r) and 0.5 < r <= tiago.reach


def test_envelope_distance_of_the_limited_elbow(elbow):
    """From the elbow at its upper limit, straight out along the first link: the output reaches
    the farthest circle |y| = workspace radius, so the envelope distance along that ray is the
    circle's distance from y0 — the estimate must find it (and never exceed it)."""
    q0 = np.array([0.0, HI])
    y0 = elbow.output(q0)
    d = -y0 / np.linalg.norm(y0)  # back through the base: the circle on the far side
    far = workspace_radius(elbow)
    s = envelope_distances(elbow, q0, d[None, :])[0]
    assert s == pytest.approx(np.linalg.norm(y0) + far, rel=1e-7)


def test_default_q0_keeps_room_from_the_limits(elbow, panda):
    for robot in (elbow, panda):
        q0 = default_q0(robot)
        lim = robot.q_limits
        bounded = np.isfinite(lim).all(axis=1)
        room = np.minimum(q0 - lim[:, 0], lim[:, 1] - q0)[bounded] / np.diff(lim[bounded]).ravel()
        assert room.min() >= Q0_LIMIT_MARGIN


def test_polish_puts_a_point_a_few_micrometres_off_onto_the_target(planar):
    """The Gauss–Newton polish of envelope_distances: on target to 1e-12 m, or refused."""
    from overact_pin.robot.workspace import _polish

    lim = planar.q_limits
    q = np.array([0.3, 0.8, -0.5])
    target = np.asarray(planar.output(q))
    assert _polish(planar, q + 2e-6, target, lim, 1e-12)
    assert not _polish(planar, q, np.array([2.0, 0.0]), lim, 1e-12)  # beyond the 1.2 m reach


@pytest.mark.slow
def test_envelope_is_positive_in_every_direction_from_a_regular_q0():
    """Baxter's arm (σ_min(J(q0)) = 0.33 m/rad: every direction has room) along 12 directions.

    Along direction 7 SLSQP stopped at its iteration limit 2e-6 m off the ray from every start,
    so the estimate was 0 (the manoeuvre ended after one step and reproduce failed in the
    identification); polished, 1.365 m.
    """
    from overact_pin.maneuvers import ManeuverSuite

    baxter = Robot.from_example_robot_data("baxter")
    suite = ManeuverSuite(n_directions=12)
    q0 = suite.initial_configuration(baxter)
    assert np.linalg.svd(baxter.jacobian(q0), compute_uv=False)[-1] > 0.3
    s = envelope_distances(baxter, q0, suite.directions(baxter.m))
    assert np.all(s > 0.3), s
    assert s[7] == pytest.approx(1.365, abs=1e-3)
