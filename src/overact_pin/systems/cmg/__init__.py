"""The four-CMG pyramid cluster: its URDF (generated for any skew angle) and its closed forms.

Geometry (Wie, *Space Vehicle Dynamics and Control*, 2nd ed., AIAA 2008, §7.3; spec/cmg.md)
-------------------------------------------------------------------------------------------
Four single-gimbal control moment gyros sit on the faces of a pyramid of skew angle β. CMG i
(i = 1…4) has

- gimbal axis g_i = R_z((i − 1)·90°) (sin β, 0, cos β) (the face normals),
- spin axis at δ_i = 0 s_i = R_z((i − 1)·90°) (0, 1, 0) (⟂ g_i),
- spin axis at δ_i: s_i cos δ_i + (g_i × s_i) sin δ_i (a right-handed turn about g_i),

so the momentum of the rotors in the bus frame is Wie's

    h(δ) = h0 [ −cβ s1 − c2 + cβ s3 + c4,
                 c1 − cβ s2 − c3 + cβ s4,
                 sβ (s1 + s2 + s3 + s4) ]

with s_i = sin δ_i, c_i = cos δ_i, and the torque axis of CMG i is ∂h_i/∂δ_i = g_i × h_i.

The URDF (:func:`pyramid_urdf`)
-------------------------------
A ``bus`` (root link), four ``gimbal{i}`` revolute joints and four ``rotor{i}`` continuous joints.
Each gimbal joint's frame has its columns (x, y, z) = (s_i × g_i, s_i, g_i), i.e. the origin
``rpy = (0, β, (i − 1)·π/2)`` (R = R_z R_y(β)) with ``axis = (0, 0, 1)``; each rotor joint spins
about ``(0, 1, 0)`` of its gimbal frame, so the spin axis of rotor i in the bus frame is the
y axis of link ``rotor{i}``. Pinocchio orders the joints depth first: gimbal1, rotor1,
gimbal2, …; the rotor joints' Pinocchio coordinates are (cos, sin) pairs.

Physical values (default; a representative small-satellite cluster, chosen, not a datasheet)
---------------------------------------------------------------------------------------------
- rotor: a 1.0 kg flywheel modelled as a uniform disc of radius 0.0566 m and thickness
  0.03 m: spin inertia I_s = m r²/2 = 1.6e-3 kg·m² (1.6017e-3, rounded), transverse
  I_t = m (3 r² + t²)/12 = 8.76e-4 kg·m²; rotor speed Ω = 625 rad/s (5968 rpm), hence
  h0 = I_s Ω = 1.0 N·m·s — our choice, of the order of the small CMGs of 50–100 kg agile
  satellites, and the unit momentum for which the SR-dither defaults (λ0 = 0.01, μ = 10)
  were tuned (spec/cmg.md: det AAᵀ in h0⁶);
- gimbal (frame, motor, bearings, slip ring): 0.6 kg, inertia 1.2e-3 kg·m² about each axis;
  gimbal rate limit 2 rad/s (output torque h0 δ̇ ≤ 2 N·m per CMG), gimbal motor torque limit
  0.5 N·m; gimbal angles unlimited in practice
  (slip rings), written as a revolute joint limited to ±4π so that q is the plain angle;
- bus: a 0.5 m cube of 50 kg, I = m a²/6 = 2.083 kg·m² about each axis;
- the CMGs sit 0.15 m from the bus centre, on the ±x, ±y sides (positions do not change h).

Example
-------
>>> import numpy as np
>>> delta = np.array([-np.pi / 2, 0.0, np.pi / 2, 0.0])
>>> (momentum(delta).round(4) + 0.0).tolist()   # the classic internal singularity, h = 2 cβ h0 x
[1.1549, 0.0, 0.0]
"""

from __future__ import annotations

from .closed_form import gimbal_angles, momentum, momentum_hessian, momentum_jacobian
from .envelope import EnvelopePoint, envelope, envelope_axes
from .model import (
    build_model,
    check_joints,
    configuration,
    gimbal_v_indices,
    lock_rotors,
    momentum_output,
    pyramid_urdf,
)
from .parameters import (
    BUS_INERTIA,
    BUS_MASS,
    BUS_SIZE,
    DEFAULT_BETA,
    GIMBAL_ANGLE_LIMIT,
    GIMBAL_INERTIA,
    GIMBAL_JOINTS,
    GIMBAL_MASS,
    GIMBAL_RATE_LIMIT,
    GIMBAL_TORQUE_LIMIT,
    MOUNT_RADIUS,
    ROTOR_FRAMES,
    ROTOR_JOINTS,
    ROTOR_MASS,
    ROTOR_SPEED,
    ROTOR_SPIN_INERTIA,
    ROTOR_TRANSVERSE_INERTIA,
    SPIN_AXIS_LOCAL,
    gimbal_axes,
    skew_angle,
    spin_axes_at_zero,
)
from .singularities import Singularity, classify, singular_gimbal_angles

__all__ = [
    "BUS_INERTIA",
    "BUS_MASS",
    "BUS_SIZE",
    "DEFAULT_BETA",
    "GIMBAL_ANGLE_LIMIT",
    "GIMBAL_INERTIA",
    "GIMBAL_JOINTS",
    "GIMBAL_MASS",
    "GIMBAL_RATE_LIMIT",
    "GIMBAL_TORQUE_LIMIT",
    "MOUNT_RADIUS",
    "ROTOR_FRAMES",
    "ROTOR_JOINTS",
    "ROTOR_MASS",
    "ROTOR_SPEED",
    "ROTOR_SPIN_INERTIA",
    "ROTOR_TRANSVERSE_INERTIA",
    "SPIN_AXIS_LOCAL",
    "EnvelopePoint",
    "Singularity",
    "build_model",
    "check_joints",
    "classify",
    "configuration",
    "envelope",
    "envelope_axes",
    "gimbal_angles",
    "gimbal_axes",
    "gimbal_v_indices",
    "lock_rotors",
    "momentum",
    "momentum_hessian",
    "momentum_jacobian",
    "momentum_output",
    "pyramid_urdf",
    "singular_gimbal_angles",
    "skew_angle",
    "spin_axes_at_zero",
]
