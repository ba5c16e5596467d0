"""Physically impossible robots are rejected at load time; M(q) is checked where it is needed."""

from __future__ import annotations

import doctest
import re
from pathlib import Path

import numpy as np
import pytest

from overact_pin import Robot
from overact_pin.exceptions import RobotModelError
from overact_pin.robot import inertia
from overact_pin.robot.inertia import check_body

PLANAR = (Path(__file__).resolve().parents[2] / "urdf" / "planar_3r.urdf").read_text()
ROD = np.diag([2e-4, 0.0133333, 0.0133333])


def link_inertial(text: str, link: str, mass: str | None = None,
                  inertia_xml: str | None = None) -> str:
    """The planar arm's URDF with the ``<inertial>`` of ``link`` changed."""
    start = text.index(f'<link name="{link}">')
    end = text.index("</inertial>", start)
    block = text[start:end]
    if mass is not None:
        block = re.sub(r'<mass value="[^"]*"/>', f'<mass value="{mass}"/>', block)
    if inertia_xml is not None:
        block = re.sub(r"<inertia [^>]*/>", inertia_xml, block)
    return text[:start] + block + text[end:]


def drop_inertial(text: str, link: str) -> str:
    start = text.index(f'<link name="{link}">')
    a = text.index("<inertial>", start)
    b = text.index("</inertial>", start) + len("</inertial>")
    return text[:a] + text[b:]


def inertia_xml(ixx: float, iyy: float, izz: float, ixy: float = 0.0) -> str:
    return (f'<inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="{ixy}" ixz="0" iyz="0"/>')


#: (id, URDF text, message fragment): each must be refused by Robot.from_urdf.
BAD = [
    ("negative-mass", link_inertial(PLANAR, "link2", mass="-1.0"),
     "link 'link2' has mass -1 kg, expected > 0"),
    ("zero-mass-with-inertia", link_inertial(PLANAR, "link3", mass="0"),
     "link 'link3' has mass 0 kg but a non-zero inertia"),
    ("nan-mass", link_inertial(PLANAR, "link1", mass="nan"),
     "link 'link1': <mass> value = 'nan' holds NaN"),
    ("inf-mass", link_inertial(PLANAR, "link1", mass="inf"), "non-finite mass"),
    ("negative-inertia", link_inertial(PLANAR, "link1", inertia_xml=inertia_xml(-1e-3, 1, 1)),
     "link 'link1' has an inertia that is not positive definite"),
    ("indefinite-products", link_inertial(PLANAR, "link2",
                                          inertia_xml=inertia_xml(0.01, 0.01, 0.02, ixy=0.05)),
     "not positive definite"),
    ("triangle-inequality", link_inertial(PLANAR, "link1", inertia_xml=inertia_xml(0.1, 0.1, 1)),
     "break the triangle inequality"),
    ("nan-inertia", link_inertial(PLANAR, "link3", inertia_xml=inertia_xml(float("nan"), 1, 1)),
     "<inertia> ixx = 'nan' holds NaN"),
    ("text-mass", link_inertial(PLANAR, "link3", mass="heavy"),
     "URDF value value = 'heavy' is not a number"),
    ("nan-origin", PLANAR.replace('<origin xyz="0.4 0 0" rpy="0 0 0"/>',
                                  '<origin xyz="nan 0 0" rpy="0 0 0"/>', 1),
     "joint 'joint2': <origin> xyz = 'nan 0 0' holds NaN"),
    ("nan-limit", PLANAR.replace('lower="-6.283185307"', 'lower="nan"', 1),
     "joint 'joint1': <limit> lower = 'nan' holds NaN"),
]


@pytest.mark.parametrize(("text", "match"), [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_impossible_robot_is_refused_at_load_time(text, match):
    with pytest.raises(RobotModelError) as err:
        Robot.from_urdf(text, "ee", output="xy")
    assert match in str(err.value)


def test_the_reproduction_negative_mass_gave_a_huge_negative_eigenvalue():
    """Issue 10 item 3: the check happens before any M(q) exists."""
    with pytest.raises(RobotModelError, match="link 'link2' has mass -1 kg"):
        Robot.from_urdf(link_inertial(PLANAR, "link2", mass="-1.0"), "ee", output="xy")


def test_body_checks_on_a_hand_built_model():
    """A model built or edited in Python (not from a URDF) is checked by Robot itself."""
    import pinocchio as pin

    robot = Robot.planar_3r()
    model = robot.model.copy()
    model.inertias[2] = pin.Inertia(-2.0, np.zeros(3), np.eye(3) * 1e-3)
    with pytest.raises(RobotModelError, match="the body of joint 'joint2' has mass -2 kg"):
        Robot(model, "ee", output="xy")


def test_massless_frames_and_thin_rods_are_legitimate():
    check_body("link 'tool'", 0.0, np.zeros((3, 3)))  # a frame without <inertial>
    check_body("link 'rod'", 1.0, np.diag([0.0, 1.0, 1.0]))  # thin rod: boundary of triangle
    check_body("link 'point'", 1.0, np.zeros((3, 3)))  # point mass
    check_body("link 'rod'", 1.0, ROD)


def test_a_joint_that_moves_no_mass_fails_where_dynamics_are_needed():
    """Issue 10 item 3: a massless last link made forward_dynamics return NaN."""
    robot = Robot.from_urdf(drop_inertial(PLANAR, "link3"), "ee", output="xy")  # loads
    z = np.zeros(3)
    assert np.isfinite(robot.jacobian(z)).all()  # kinematics need no masses
    with pytest.raises(RobotModelError, match=r"M\(q\).*not positive definite.*eigenvalue 0"):
        robot.forward_dynamics(z, z, np.ones(3))
    with pytest.raises(RobotModelError, match="not positive definite"):
        robot.check_mass_matrix(z)


def test_check_mass_matrix_returns_the_mass_matrix():
    robot = Robot.planar_3r()
    q = np.array([0.3, -0.2, 0.5])
    np.testing.assert_array_equal(robot.check_mass_matrix(q), robot.mass_matrix(q))


def test_closed_loop_checks_the_mass_matrix_once_at_the_start():
    from overact_pin.closed_loop import simulate_closed_loop
    from overact_pin.references import Ramp

    robot = Robot.from_urdf(drop_inertial(PLANAR, "link3"), "ee", output="xy")
    with pytest.raises(RobotModelError, match="not positive definite"):
        simulate_closed_loop(robot, "pinv", None, Ramp.from_angle(0.0), 0.05)
    # the kinematic model needs no masses: it runs
    res = simulate_closed_loop(robot, "pinv", None, Ramp.from_angle(0.0), 0.05,
                               dynamics="kinematic")
    assert np.isfinite(res.q).all()


def test_examples_in_the_docstrings_run():
    result = doctest.testmod(inertia, optionflags=doctest.ELLIPSIS)
    assert result.attempted >= 4 and result.failed == 0
