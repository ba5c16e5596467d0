"""Joint limits hold in the kinematic and closed-loop simulations and in the QP allocator."""

from __future__ import annotations

import doctest

import numpy as np
import pytest

from overact_pin import Robot
from overact_pin.closed_loop import simulate_closed_loop
from overact_pin.exceptions import InvalidInput
from overact_pin.kinematic import simulate_kinematic
from overact_pin.references import Ramp
from overact_pin.robot import limits
from overact_pin.robot.limits import rate_bounds, step_within_limits

STROKE, VMAX = 0.3, 2.0

#: Revolute, prismatic (±0.3 m, 2 m/s), revolute: the issue's arm with a limited slide.
SLIDE_URDF = f"""<?xml version="1.0"?>
<robot name="slide">
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" velocity="10" effort="100"/>
  </joint>
  <link name="l1"><inertial><origin xyz="0.2 0 0"/><mass value="1"/>
    <inertia ixx="2e-4" iyy="0.0133" izz="0.0133" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="slide" type="prismatic">
    <parent link="l1"/><child link="l2"/><origin xyz="0.4 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-{STROKE}" upper="{STROKE}" velocity="{VMAX}" effort="100"/>
  </joint>
  <link name="l2"><inertial><origin xyz="0.2 0 0"/><mass value="1"/>
    <inertia ixx="2e-4" iyy="0.0133" izz="0.0133" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j3" type="revolute">
    <parent link="l2"/><child link="l3"/><origin xyz="0.4 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" velocity="10" effort="100"/>
  </joint>
  <link name="l3"><inertial><origin xyz="0.2 0 0"/><mass value="1"/>
    <inertia ixx="2e-4" iyy="0.0133" izz="0.0133" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="tip" type="fixed"><parent link="l3"/><child link="ee"/>
    <origin xyz="0.4 0 0"/></joint>
  <link name="ee"/>
</robot>
"""
Q0 = np.array([0.3, 0.0, 1.2])
DIRECTIONS = np.linspace(0.0, 2 * np.pi, 12, endpoint=False)


@pytest.fixture(scope="module")
def slide() -> Robot:
    return Robot.from_urdf(SLIDE_URDF, "ee", output="xy")


def _inside(robot: Robot, Q: np.ndarray) -> bool:
    lim = robot.q_limits
    return bool(np.all(Q >= lim[:, 0]) and np.all(Q <= lim[:, 1]))


def test_the_slide_robot_reads_its_limits(slide):
    np.testing.assert_array_equal(slide.q_limits[1], [-STROKE, STROKE])
    assert slide.velocity_limits[1] == VMAX
    assert slide.joint_kinds == ["revolute", "prismatic", "revolute"]


@pytest.mark.parametrize("allocator", ["pinv", "ekf"])
def test_kinematic_simulation_stops_at_the_limits_in_every_direction(slide, allocator):
    """Issue 10 item 4: the ±0.3 m slide was driven to −1.90…0.95 m."""
    ts = 0.01
    for angle in DIRECTIONS:
        u = 0.8 * np.array([np.cos(angle), np.sin(angle)])
        res = simulate_kinematic(slide, allocator, Q0, ydot_d_fn=u, duration=3.0)
        assert _inside(slide, res.q), (angle, res.q[:, 1].min(), res.q[:, 1].max())
        limited = simulate_kinematic(slide, allocator, Q0, ydot_d_fn=u, duration=3.0,
                                     rate_limits=True)
        assert _inside(slide, limited.q)
        rates = np.diff(limited.q, axis=0) / ts
        assert np.all(np.abs(rates) <= slide.velocity_limits + 1e-9)


def test_kinematic_simulation_reaches_the_limit_and_stays(slide):
    """The slide is pushed outward: it ends exactly at +0.3 m (not beyond, not short)."""
    res = simulate_kinematic(slide, "pinv", np.array([0.0, 0.0, 0.0]),
                             ydot_d_fn=np.array([1.0, 0.0]), duration=2.0)
    assert res.q[-1, 1] == STROKE
    assert res.qdot_d[-1, 1] > 0  # the allocator still asks for more: the limit holds it


@pytest.mark.parametrize("dynamics", ["rigid", "lag", "kinematic"])
def test_closed_loop_stops_at_the_limits(slide, dynamics):
    for angle in DIRECTIONS[::3]:
        ramp = Ramp.from_angle(float(angle), slope=0.8)
        res = simulate_closed_loop(slide, "pinv", None, ramp, 2.0, q0=Q0, dynamics=dynamics)
        assert _inside(slide, res.q), (dynamics, angle, res.q[:, 1].min(), res.q[:, 1].max())
        res = simulate_closed_loop(slide, "pinv", None, ramp, 2.0, q0=Q0, dynamics=dynamics,
                                   rate_limits=True)
        assert _inside(slide, res.q)
        if dynamics != "rigid":  # the ideal loops follow the saturated command exactly
            assert np.all(np.abs(res.qdot) <= slide.velocity_limits + 1e-9)


def test_a_start_outside_the_limits_is_refused(slide):
    q0 = np.array([0.0, 0.5, 0.0])
    with pytest.raises(InvalidInput, match=r"q0\[1\] = 0.5 is outside the joint limits"):
        simulate_kinematic(slide, "pinv", q0, ydot_d_fn=np.array([0.1, 0.0]), duration=0.1)
    with pytest.raises(InvalidInput, match=r"q0\[1\] = 0.5 is outside the joint limits"):
        simulate_closed_loop(slide, "pinv", None, Ramp.from_angle(0.0), 0.1, q0=q0)


def test_qp_allocator_uses_the_position_limits_as_rate_bounds(slide):
    pytest.importorskip("qpsolvers")
    pytest.importorskip("daqp")
    from overact_pin.allocators import make_allocator

    qp = make_allocator("qp", slide)
    q = np.array([0.0, STROKE - 0.001, 0.0])  # 1 mm below the upper limit
    qdot = qp.step(q, np.array([5.0, 0.0]))  # pushes outward along the slide
    assert qdot[1] <= 0.001 / qp.ts + 1e-12  # at most 1 mm in one Ts
    assert np.all(np.abs(qdot) <= slide.velocity_limits + 1e-12)
    res = simulate_kinematic(slide, qp, Q0, ydot_d_fn=np.array([0.8, 0.3]), duration=3.0,
                             rate_limits=True)
    assert _inside(slide, res.q)
    for k in range(len(res.qdot_d)):
        lo, hi = rate_bounds(slide.q_limits, slide.velocity_limits, res.q[k], qp.ts)
        assert np.all(res.qdot_d[k] >= lo - 1e-9) and np.all(res.qdot_d[k] <= hi + 1e-9)


def test_rate_bounds_against_brute_force():
    """Every rate in [lo, hi] keeps q within the limits over one Ts; just outside does not."""
    rng = np.random.default_rng(3)
    ts = 0.01
    for _ in range(200):
        lim = np.sort(rng.uniform(-1, 1, size=(4, 2)), axis=1)
        vmax = rng.uniform(0.1, 50, size=4)
        q = rng.uniform(lim[:, 0], lim[:, 1])
        lo, hi = rate_bounds(lim, vmax, q, ts)
        assert np.all(lo <= hi) and np.all(hi <= vmax) and np.all(lo >= -vmax)
        for rate in (lo, hi, 0.5 * (lo + hi)):
            q1 = q + ts * rate
            assert np.all(q1 >= lim[:, 0] - 1e-12) and np.all(q1 <= lim[:, 1] + 1e-12)
        # the bound is tight: a little more goes past a position limit or over vmax
        over = q + ts * (hi + 1e-6)
        assert np.all((over > lim[:, 1]) | (hi + 1e-6 > vmax))


def test_inside_the_limits_nothing_changes_bit_for_bit():
    lim = np.array([[-6.3, 6.3]] * 3)
    q, v = np.array([0.1, 0.2, 0.3]), np.array([1.0, -2.0, 3.0])
    q1, applied = step_within_limits(lim, np.full(3, 10.0), q, v, 0.01)
    np.testing.assert_array_equal(q1, q + 0.01 * v)
    np.testing.assert_array_equal(applied, v)


def test_examples_in_the_docstrings_run():
    result = doctest.testmod(limits)
    assert result.attempted >= 6 and result.failed == 0


def test_rate_limits_are_off_by_default(slide):
    """The paper's loop has no rate limit: by default only the position limits hold."""
    u = np.array([0.0, 3.0])
    free = simulate_kinematic(slide, "pinv", Q0, ydot_d_fn=u, duration=0.3)
    limited = simulate_kinematic(slide, "pinv", Q0, ydot_d_fn=u, duration=0.3, rate_limits=True)
    assert np.abs(np.diff(free.q[:, 1]) / 0.01).max() > VMAX  # the slide beyond 2 m/s
    assert np.all(np.abs(np.diff(limited.q, axis=0) / 0.01) <= slide.velocity_limits + 1e-9)
