"""The sum of weighted frame axes h(q) = Σ_i w_i R_i(q) a_i ∈ R³ (e.g. rotors' angular momentum).

With R_i the world rotation of frame i, a_i a fixed axis in that frame and w_i a weight, this is
the angular momentum of spinning rotors on gimbals when a_i is rotor i's spin axis and
w_i = I_i Ω_i (spin inertia [kg·m²] × rotor speed [rad/s], so h is in [N·m·s]); the rotors'
own angle does not change it. With v_i = R_i a_i and ω_i(q̇) = J_ω,i q̇ the frame's world angular
velocity (rows 3–5 of its LOCAL_WORLD_ALIGNED Jacobian):

    J[:, j]    = Σ_i w_i J_ω,i[:, j] × v_i
    H[:, j, k] = Σ_i w_i ( ∂J_ω,i[:, j]/∂q_k × v_i + J_ω,i[:, j] × (J_ω,i[:, k] × v_i) )

with ∂J_ω/∂q the angular part of Pinocchio's frame kinematic Hessian (H comes out symmetric in
(j, k) by the Jacobi identity; tested).

Example
-------
>>> import numpy as np
>>> from overact_pin.systems import cmg
>>> model = cmg.build_model()
>>> out = WeightedFrameAxes(model, cmg.ROTOR_FRAMES, [(0, 1, 0)] * 4, [1.0] * 4)
>>> q = cmg.configuration(model, [-np.pi / 2, 0, np.pi / 2, 0])
>>> (out.value(model.createData(), q).round(4) + 0.0).tolist()
[1.1548, 0.0, 0.0]
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import FloatArray, as_array
from ..exceptions import InvalidInput
from .base import Output, frame_hessian, frame_jacobian


class WeightedFrameAxes(Output):
    """h(q) = Σ_i w_i R_i(q) a_i (3,) in the world axes.

    Parameters
    ----------
    model
        Pinocchio model.
    frames
        Names of the k frames (k ≥ 1).
    axes
        (k, 3) axis a_i of each frame, in that frame's own axes (non-zero).
    weights
        (k,) weights w_i (e.g. I_i Ω_i [N·m·s]).
    """

    m = 3

    def __init__(self, model: pin.Model, frames: Sequence[str], axes: Any,
                 weights: Any) -> None:
        if isinstance(frames, str) or len(frames) == 0:
            raise InvalidInput(f"frames = {frames!r}, expected a non-empty sequence of frame "
                               "names", name="frames", value=frames)
        super().__init__(model, frames)
        k = len(self.frames)
        self.axes = as_array(axes, "axes", (k, 3))
        if np.any(np.linalg.norm(self.axes, axis=1) == 0.0):
            raise InvalidInput(f"axes = {self.axes.tolist()} has a zero axis, expected "
                               "non-zero vectors", name="axes", value=self.axes)
        self.weights = as_array(weights, "weights", (k,))

    def _from_data(self, data: pin.Data, order: int) -> tuple[FloatArray, ...]:
        model, nv = self.model, self.nv
        h = np.zeros(3)
        J = np.zeros((3, nv)) if order else None
        H = np.zeros((3, nv, nv)) if order == 2 else None
        for fid, a, w in zip(self.frame_ids, self.axes, self.weights, strict=True):
            v = np.asarray(data.oMf[fid].rotation) @ a
            h += w * v
            if J is None:
                continue
            Jw = frame_jacobian(model, data, fid)[3:]  # (3, nv)
            Jv = np.cross(Jw.T, v).T  # ω_j × v
            J += w * Jv
            if H is None:
                continue
            dJw = frame_hessian(model, data, fid)[3:]  # (3, nv, nv)
            t1 = np.cross(np.moveaxis(dJw, 0, -1), v)  # (j, k, 3)
            t2 = np.cross(Jw.T[:, None, :], Jv.T[None, :, :])  # ω_j × (ω_k × v)
            H += w * np.moveaxis(t1 + t2, -1, 0)
        if J is None:
            return (h,)
        if H is None:
            return h, J
        return h, J, H

    def __repr__(self) -> str:
        return f"WeightedFrameAxes(frames={list(self.frames)}, weights={self.weights.tolist()})"
