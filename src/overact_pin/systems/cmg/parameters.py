"""The cluster's physical values, joint and frame names, and its axes (see the package doc).

Example
-------
>>> (gimbal_axes(np.pi / 4)[1].round(4) + 0.0).tolist()
[0.0, 0.7071, 0.7071]
"""

from __future__ import annotations

import math

import numpy as np

from ..._validation import FloatArray, positive
from ...exceptions import InvalidInput

#: Wie's skew angle [rad] for a nearly spherical momentum envelope (54.73° ≈ arctan √2).
DEFAULT_BETA = float(np.deg2rad(54.73))
#: Rotor spin inertia I_s [kg·m²] (1 kg steel disc of radius 0.0566 m: m r²/2).
ROTOR_SPIN_INERTIA = 1.6e-3
#: Rotor transverse inertia I_t [kg·m²] (same disc, 0.03 m thick: m (3r² + t²)/12).
ROTOR_TRANSVERSE_INERTIA = 8.76e-4
#: Rotor mass [kg].
ROTOR_MASS = 1.0
#: Rotor speed Ω [rad/s] (5968 rpm) of the default h0 = I_s Ω = 1 N·m·s.
ROTOR_SPEED = 625.0
#: Gimbal mass [kg] and inertia about each of its axes [kg·m²].
GIMBAL_MASS = 0.6
GIMBAL_INERTIA = 1.2e-3
#: Gimbal rate limit [rad/s], gimbal torque limit [N·m], gimbal angle limit [rad].
GIMBAL_RATE_LIMIT = 2.0
GIMBAL_TORQUE_LIMIT = 0.5
GIMBAL_ANGLE_LIMIT = 4 * math.pi
#: Bus: 0.5 m cube of 50 kg, inertia m a²/6 [kg·m²] about each axis.
BUS_MASS = 50.0
BUS_SIZE = 0.5
BUS_INERTIA = BUS_MASS * BUS_SIZE**2 / 6
#: Distance [m] of each CMG from the bus centre.
MOUNT_RADIUS = 0.15

#: Joint and frame names of the generated URDF, CMG 1…4.
GIMBAL_JOINTS = ("gimbal1", "gimbal2", "gimbal3", "gimbal4")
ROTOR_JOINTS = ("rotor1", "rotor2", "rotor3", "rotor4")
ROTOR_FRAMES = ("rotor1_link", "rotor2_link", "rotor3_link", "rotor4_link")
#: The spin axis of each rotor in its own link frame.
SPIN_AXIS_LOCAL = (0.0, 1.0, 0.0)


def skew_angle(beta: float) -> float:
    """Return the skew angle β [rad] checked to lie in (0, π/2) (InvalidInput otherwise)."""
    b = positive(beta, "beta")
    if not b < math.pi / 2:
        raise InvalidInput(f"beta = {beta!r} rad, expected a skew angle in (0, pi/2)",
                           name="beta", value=beta)
    return b


def quarter_turn_z(k: int) -> FloatArray:
    """Rotation by k·90° about z, exact (entries 0, ±1)."""
    c, s = ((1, 0), (0, 1), (-1, 0), (0, -1))[k % 4]
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], dtype=float)


def gimbal_axes(beta: float = DEFAULT_BETA) -> FloatArray:
    """Return the gimbal axes g_i (4, 3) in the bus frame: R_z((i−1)·90°) (sin β, 0, cos β).

    Example
    -------
    >>> (gimbal_axes(np.pi / 4)[1].round(4) + 0.0).tolist()
    [0.0, 0.7071, 0.7071]
    """
    b = skew_angle(beta)
    g1 = np.array([math.sin(b), 0.0, math.cos(b)])
    return np.stack([quarter_turn_z(k) @ g1 for k in range(4)])


def spin_axes_at_zero(beta: float = DEFAULT_BETA) -> FloatArray:
    """Return the spin axes s_i = h_i(0)/h0 (4, 3) at δ = 0: R_z((i−1)·90°) (0, 1, 0)."""
    skew_angle(beta)
    return np.stack([quarter_turn_z(k) @ np.array([0.0, 1.0, 0.0]) for k in range(4)])


__all__ = ["BUS_INERTIA", "BUS_MASS", "BUS_SIZE", "DEFAULT_BETA", "GIMBAL_ANGLE_LIMIT",
           "GIMBAL_INERTIA", "GIMBAL_JOINTS", "GIMBAL_MASS", "GIMBAL_RATE_LIMIT",
           "GIMBAL_TORQUE_LIMIT", "MOUNT_RADIUS", "ROTOR_FRAMES", "ROTOR_JOINTS", "ROTOR_MASS",
           "ROTOR_SPEED", "ROTOR_SPIN_INERTIA", "ROTOR_TRANSVERSE_INERTIA", "SPIN_AXIS_LOCAL",
           "gimbal_axes", "quarter_turn_z", "skew_angle", "spin_axes_at_zero"]
