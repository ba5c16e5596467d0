"""FramePosition: today's Robot output, through the output interface."""

from __future__ import annotations

import numpy as np
import pytest

from overact_pin import Robot
from overact_pin.exceptions import InvalidInput
from overact_pin.outputs import FramePosition


def test_matches_robot_kinematics(planar_model):
    robot = Robot.planar_3r()
    out = FramePosition(planar_model, "ee", rows=(0, 1))
    data = planar_model.createData()
    for q in np.random.default_rng(0).uniform(-3, 3, (20, 3)):
        y, J, H = out.kinematics(data, q)
        y_r, J_r, H_r = robot.kinematics(q)
        np.testing.assert_allclose(y, y_r, atol=1e-15)
        np.testing.assert_allclose(J, J_r, atol=1e-15)
        np.testing.assert_allclose(H, H_r, atol=1e-15)


def test_panda_against_finite_differences(panda_model, fd_check, random_configurations):
    out = FramePosition(panda_model, "panda_hand_tcp", rows=(2, 0))
    qs = random_configurations(panda_model, np.random.default_rng(1), 5)
    wj, wh, ws = fd_check(out, panda_model, qs)
    assert wj < 1e-7 and wh < 1e-7 and ws < 1e-12
    assert out.m == 2 and out.rows == (2, 0)


@pytest.mark.parametrize("rows", [(), (0, 0), (3,), (True,), "xy", (0.5,)])
def test_bad_rows(planar_model, rows):
    with pytest.raises(InvalidInput, match="rows"):
        FramePosition(planar_model, "ee", rows=rows)
