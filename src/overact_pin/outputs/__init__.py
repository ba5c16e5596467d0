"""Outputs y = h(q): value (m,), Jacobian (m, nv) and kinematic Hessian (m, nv, nv).

===========================  ====================================================  ===
class                        output                                                m
===========================  ====================================================  ===
:class:`FramePosition`       rows of a frame's world position [m]                  1–3
:class:`FrameOrientation`    log3(R_refᵀ R) of a frame [rad]                       3
:class:`FramePose`           position and orientation error of a frame             6
:class:`WeightedFrameAxes`   Σ_i w_i R_i a_i (rotors' angular momentum [N·m·s])    3
===========================  ====================================================  ===

Every output follows :class:`~overact_pin.outputs.base.Output`: built on a ``pin.Model``,
evaluated with a ``pin.Data`` and a Pinocchio configuration (``value``, ``jacobian``,
``kinematics``, ``kinematics_batch``), from Pinocchio's frame placements, frame Jacobians and
kinematic Hessians.

Example
-------
>>> import numpy as np, pinocchio as pin
>>> from overact_pin.robot import shipped_urdf
>>> model = pin.buildModelFromUrdf(str(shipped_urdf("planar_3r")))
>>> FramePosition(model, "ee", rows=(0, 1)).m
2
"""

from __future__ import annotations

from .base import Kinematics, Output, checked_kinematics
from .frame_orientation import FrameOrientation
from .frame_pose import FramePose
from .frame_position import FramePosition
from .weighted_axes import WeightedFrameAxes

__all__ = [
    "FrameOrientation",
    "FramePose",
    "FramePosition",
    "Kinematics",
    "Output",
    "WeightedFrameAxes",
    "checked_kinematics",
]
