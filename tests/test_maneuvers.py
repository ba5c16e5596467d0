import dataclasses
import math

import numpy as np
import pytest

from overact_pin.exceptions import InvalidInput
from overact_pin.maneuvers import ManeuverSuite, sample_directions
from overact_pin.robot_spec import PAPER_Q0, default_q0


def test_defaults_are_the_paper_and_spec_values(planar):
    s = ManeuverSuite()
    assert s.q0 is None  # the robot's default: the paper's q0 on the planar arm
    q0 = s.initial_configuration(planar)
    assert tuple(q0) == pytest.approx((5 * math.pi / 6, 2 * math.pi / 3, 2 * math.pi / 3), abs=0)
    assert (s.n_directions, s.speed, s.ts) == (36, 1.0, 0.01)
    assert (s.saturation_fraction, s.t_max, s.penalty_time, s.reach) == (0.995, 5.0, 10.0, None)
    assert s.n_steps_max == 500
    # the general saturation rule (README "Your own robot"): 10 % of V for 1.5 s is a stall
    assert (s.saturation_rule, s.stall_fraction, s.stall_time, s.stall_steps) == (
        "auto", 0.1, 1.5, 150)
    assert s.saturation_radius(planar) == pytest.approx(0.995 * 1.2, rel=1e-15)
    np.testing.assert_allclose(planar.output(q0), [0.0, 0.0], atol=1e-15)


def test_planar_directions_are_2_pi_i_over_n():
    d = sample_directions(2, 36)
    theta = 2 * np.pi * np.arange(36) / 36
    np.testing.assert_array_equal(d, np.stack([np.cos(theta), np.sin(theta)], axis=1))
    np.testing.assert_allclose(d[9], [0.0, 1.0], atol=1e-15)  # θ = 90°


def test_fibonacci_sphere_is_deterministic_unit_and_spread():
    d = sample_directions(3, 200)
    np.testing.assert_array_equal(d, sample_directions(3, 200))
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, rtol=0, atol=1e-14)
    # equal-area bands in z, and the centroid of a uniform spread is near the origin
    np.testing.assert_allclose(d[:, 2], 1 - (2 * np.arange(200) + 1) / 200, atol=1e-15)
    assert np.linalg.norm(d.mean(axis=0)) < 0.02
    # no two points closer than half the mean spacing sqrt(4π/N)
    dist = np.linalg.norm(d[:, None] - d[None], axis=2) + 10 * np.eye(200)
    assert dist.min() > 0.5 * math.sqrt(4 * math.pi / 200)


def test_line_directions_alternate():
    np.testing.assert_array_equal(sample_directions(1, 3), [[1.0], [-1.0], [1.0]])


def test_for_robot_defaults(planar, panda):
    assert ManeuverSuite.for_robot(planar).q0 == tuple(PAPER_Q0)
    s = ManeuverSuite.for_robot(panda, n_directions=6, t_max=2.0)
    np.testing.assert_array_equal(s.q0, default_q0(panda))
    assert (s.n_directions, s.t_max) == (6, 2.0)
    assert s.directions(panda.m).shape == (6, 3)


def test_default_suite_is_independent_of_the_robot(planar, panda, four_joint_urdf):
    """Issue 17 item 2: ``ManeuverSuite()`` runs on every robot, q0 from the robot."""
    from overact_pin import Robot
    from overact_pin.robot_spec import robot_default_q0

    suite = ManeuverSuite()
    assert suite.q0 is None
    np.testing.assert_array_equal(suite.initial_configuration(planar), PAPER_Q0)
    four = Robot.from_urdf(four_joint_urdf, "tip", output="xy")
    for robot in (panda, four):
        q0 = suite.initial_configuration(robot)
        np.testing.assert_array_equal(q0, default_q0(robot))
        np.testing.assert_array_equal(q0, robot_default_q0(robot))
        lim = robot.q_limits
        assert np.all((lim[:, 0] <= q0) & (q0 <= lim[:, 1]))
        np.testing.assert_array_equal(ManeuverSuite.for_robot(robot).q0, q0)
    q0 = suite.initial_configuration(panda)
    q0[:] = 0.0  # a fresh array: the robot's cached default is not changed
    assert np.any(suite.initial_configuration(panda) != 0.0)
    given = ManeuverSuite(q0=tuple(0.1 * np.arange(7)))  # the suite's q0 wins ...
    np.testing.assert_array_equal(given.initial_configuration(panda), 0.1 * np.arange(7))
    call = ManeuverSuite.for_robot(panda, q0=0.2 * np.arange(7))  # ... and the call's
    np.testing.assert_array_equal(call.initial_configuration(panda), 0.2 * np.arange(7))


def test_reach_override(planar):
    assert ManeuverSuite(reach=1.0).saturation_radius(planar) == pytest.approx(0.995)


def test_general_saturation_fields_enter_to_dict_only_off_their_defaults():
    assert "stall_time" not in ManeuverSuite().to_dict()  # planar settings hashes unchanged
    d = ManeuverSuite(stall_time=0.5, saturation_rule="envelope").to_dict()
    assert d["stall_time"] == 0.5 and d["saturation_rule"] == "envelope"
    assert "stall_fraction" not in d
    assert ManeuverSuite(stall_time=0.5).stall_steps == 50
    assert ManeuverSuite(stall_time=1e-4).stall_steps == 1


def test_suite_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        ManeuverSuite().speed = 2.0  # type: ignore[misc]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_directions": 0}, r"n_directions = 0, expected an integer >= 1"),
        ({"n_directions": 2.5}, r"n_directions = 2.5"),
        ({"speed": -1.0}, r"speed = -1.0, expected a finite value > 0"),
        ({"ts": 0.0}, r"ts = 0.0"),
        ({"saturation_fraction": 1.5}, r"saturation_fraction = 1.5, expected a value in \(0, 1\]"),
        ({"t_max": 0.001}, r"t_max = 0.001 s is shorter than one sample"),
        ({"penalty_time": 4.0}, r"penalty_time = 4.0 s, expected >= t_max = 5.0 s"),
        ({"reach": -1.0}, r"reach = -1.0"),
        ({"q0": (0.0, float("nan"), 0.0)}, r"q0 contains non-finite values"),
        ({"q0": ()}, r"q0 is empty"),
        ({"q0": ((0.0, 1.0),)}, r"q0 has shape \(1, 2\), expected \(any,\)"),
        ({"saturation_rule": "sphere"},
         r"saturation_rule = 'sphere', expected one of 'auto', 'radius', 'envelope'"),
        ({"saturation_rule": "envelope", "reach": 1.0},
         r"reach = 1.0 is the radius rule's sphere, but saturation_rule = 'envelope'"),
        ({"stall_fraction": 0.0}, r"stall_fraction = 0.0, expected a finite value > 0"),
        ({"stall_fraction": 1.0}, r"stall_fraction = 1.0, expected a value in \(0, 1\)"),
        ({"stall_fraction": float("nan")}, r"stall_fraction = nan"),
        ({"stall_time": -1.0}, r"stall_time = -1.0, expected a finite value > 0"),
    ],
)
def test_invalid_suites(kwargs, match):
    with pytest.raises(InvalidInput, match=match):
        ManeuverSuite(**kwargs)


def test_q0_length_is_checked_against_the_robot(planar, panda):
    with pytest.raises(InvalidInput, match=r"suite q0 has 3 entries, robot 'panda' has n = 7 "
                       r"joints: give q0 of that length, or q0=None for the robot's default"):
        ManeuverSuite(q0=PAPER_Q0).check_robot(panda)
    with pytest.raises(InvalidInput, match=r"suite q0 has 2 entries, robot 'planar_3r' has n = 3"):
        ManeuverSuite.for_robot(planar, q0=[0.0, 1.0])


def test_invalid_direction_dimension():
    with pytest.raises(InvalidInput, match=r"m"):
        sample_directions(0, 10)
    d = sample_directions(4, 10)  # any m >= 1 (unit_directions): e.g. a 6-D pose output
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, rtol=1e-14)
