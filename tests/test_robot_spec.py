"""RobotSpec: which robot to run on, as plain data; default q0 and workspace radius."""

from __future__ import annotations

import numpy as np
import pytest

from overact_pin import Robot
from overact_pin.exceptions import ConfigError, UnknownName
from overact_pin.robot import shipped_urdf
from overact_pin.robot_spec import PAPER_Q0, RobotSpec, default_q0, workspace_radius


def test_default_is_the_paper_planar_arm():
    spec = RobotSpec()
    assert spec.is_builtin and spec.label == "planar_3r"
    robot = spec.build()
    assert (robot.name, robot.n, robot.m, robot.output_name) == ("planar_3r", 3, 2, "xy")
    np.testing.assert_array_equal(spec.initial_configuration(robot), PAPER_Q0)
    # the paper's q0 is the equilateral triangle: y0 = (0, 0) (paper §3.1)
    np.testing.assert_allclose(robot.output(np.array(PAPER_Q0)), [0.0, 0.0], atol=1e-15)


def test_builtin_with_a_3d_output_keeps_the_builtin_name():
    robot = RobotSpec(output="position").build()
    assert (robot.name, robot.m) == ("planar_3r", 3)


def test_urdf_and_example_robot_data_build_their_robot():
    urdf = RobotSpec(urdf=str(shipped_urdf("planar_3r")), ee_frame="ee", output="xy")
    assert not urdf.is_builtin and urdf.label.endswith("planar_3r.urdf")
    assert urdf.build().n == 3
    panda = RobotSpec(example_robot_data="panda", ee_frame="panda_hand_tcp")
    robot = panda.build()
    assert (robot.name, robot.n, robot.m) == ("panda", 7, 3)
    q0 = panda.initial_configuration(robot)
    np.testing.assert_array_equal(q0, default_q0(robot))  # deterministic
    lo, hi = robot.q_limits.T
    assert np.all((q0 >= lo) & (q0 <= hi))


def test_explicit_q0_and_list_output_are_normalised():
    spec = RobotSpec(q0=[0.1, 0.2, 0.3], output=[0, 1])  # type: ignore[arg-type]
    assert spec.q0 == (0.1, 0.2, 0.3) and spec.output == (0, 1)
    robot = RobotSpec().build()
    np.testing.assert_array_equal(spec.initial_configuration(robot), [0.1, 0.2, 0.3])


def test_from_mapping_and_from_cli():
    assert RobotSpec.from_mapping({"example_robot_data": "panda",
                                   "ee_frame": "panda_hand_tcp"}).label == "panda"
    spec = RobotSpec.from_cli(None, "panda", ee_frame="panda_hand_tcp", output="0,2")
    assert spec.output == (0, 2)
    assert RobotSpec.from_cli(None, None, output="xy").output == "xy"
    assert RobotSpec.from_cli(None, None) == RobotSpec()


@pytest.mark.parametrize(("make", "error", "match"), [
    (lambda: RobotSpec(urdf="a.urdf", example_robot_data="panda", ee_frame="x"), ConfigError,
     "either 'urdf' or 'example_robot_data', not both"),
    (lambda: RobotSpec(fixed_base=True), ConfigError,
     "'fixed_base' applies to 'urdf' or 'example_robot_data' robots"),
    (lambda: RobotSpec(builtin="scara"), ConfigError, "unknown built-in robot 'scara'"),
    (lambda: RobotSpec.from_mapping({"urdff": "a"}), ConfigError,
     r"unknown key\(s\) \['urdff'\]; valid keys: builtin, urdf"),
    (lambda: RobotSpec.from_cli(None, None, output="x,y"), ConfigError,
     "--output 'x,y': expected 'xy', 'position' or rows"),
    (lambda: RobotSpec(example_robot_data="panda", ee_frame="nope").build(), UnknownName,
     "frame 'nope' does not exist"),
])
def test_bad_specs(make, error, match):
    with pytest.raises(error, match=match):
        make()


def test_q0_of_the_wrong_size_is_rejected():
    with pytest.raises(ValueError, match="q0"):
        RobotSpec(q0=(0.1, 0.2)).initial_configuration(Robot.planar_3r())


def test_workspace_radius_against_closed_forms(panda):
    # the planar arm stretches collinear: its radius is the chain length 3 × 0.4 m
    assert workspace_radius(Robot.planar_3r()) == pytest.approx(1.2, abs=1e-12)
    # the Panda cannot stretch collinear: the radius is attained (brute force never exceeds it)
    # and below the sum of link lengths
    r = workspace_radius(panda)
    assert r < panda.reach
    Q = np.random.default_rng(0).uniform(-np.pi, np.pi, (20000, 7))
    sampled = np.linalg.norm(panda.output_batch(Q) - panda.base_output, axis=1).max()
    assert sampled <= r * (1 + 1e-9)
    assert sampled > 0.95 * r
    assert workspace_radius(panda, rng=0) == r  # deterministic
