"""Quaternion algebra (against Pinocchio's) and the attitude PD law."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from overact_pin.exceptions import InvalidInput
from overact_pin.spacecraft.attitude import (
    AttitudePD,
    axis_angle_quaternion,
    error_angle,
    quaternion_conjugate,
    quaternion_error,
    quaternion_multiply,
)


def pin_quat(xyzw):
    x, y, z, w = xyzw
    return pin.Quaternion(w, x, y, z)


def test_product_matches_pinocchio():
    rng = np.random.default_rng(0)
    for _ in range(20):
        a, b = rng.normal(size=4), rng.normal(size=4)
        a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
        ref = (pin_quat(a) * pin_quat(b)).coeffs()  # (x, y, z, w)
        np.testing.assert_allclose(quaternion_multiply(a, b), ref, atol=1e-15)
        np.testing.assert_allclose(quaternion_multiply(a, quaternion_conjugate(a)),
                                   [0, 0, 0, 1], atol=1e-15)


def test_axis_angle_matches_pinocchio_rotation():
    q = axis_angle_quaternion([1.0, 2.0, -0.5], 0.7)
    R = pin.AngleAxis(0.7, np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5]))
    np.testing.assert_allclose(pin_quat(q).matrix(), R.matrix(), atol=1e-15)


def test_error_is_the_short_way_and_its_angle():
    q_d = axis_angle_quaternion([0, 1, 0], 0.5)
    q = axis_angle_quaternion([0, 1, 0], 0.2)
    e = quaternion_error(q, q_d)
    np.testing.assert_allclose(e, [0, np.sin(-0.15), 0], atol=1e-15)
    np.testing.assert_allclose(quaternion_error(-q, q_d), e, atol=1e-15)  # double cover
    assert error_angle(q, q_d) == pytest.approx(0.3)
    assert error_angle(-q, q_d) == pytest.approx(0.3)


def test_pd_law_and_bandwidth_gains():
    J = np.diag([10.0, 11.0, 9.0])
    pd = AttitudePD.from_bandwidth(J, omega_n=0.5, zeta=0.8)
    np.testing.assert_allclose(pd.kp, [2.5, 2.75, 2.25])
    np.testing.assert_allclose(pd.kd, [8.0, 8.8, 7.2])
    tau = pd.torque(np.array([0.1, 0.0, -0.2]), np.array([0.0, 0.1, 0.0]))
    np.testing.assert_allclose(tau, [-0.5, -0.88, 0.9])
    pid = AttitudePD(kp=1.0, kd=0.0, ki=(0.5, 0.5, 0.5))
    np.testing.assert_allclose(pid.torque(np.zeros(3), np.zeros(3), np.ones(3)), -0.5)
    assert pid.describe().startswith("PID")


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"kp": 0.0, "kd": 1.0}, "kp"),
    ({"kp": 1.0, "kd": -1.0}, "kd"),
    ({"kp": (1.0, 1.0), "kd": 1.0}, "kp"),
    ({"kp": 1.0, "kd": 1.0, "ki": np.nan}, "ki"),
])
def test_bad_gains(kwargs, match):
    with pytest.raises(InvalidInput, match=match):
        AttitudePD(**kwargs)


def test_zero_axis():
    with pytest.raises(InvalidInput, match="zero length"):
        axis_angle_quaternion([0, 0, 0], 0.3)
