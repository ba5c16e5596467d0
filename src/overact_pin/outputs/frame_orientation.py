"""A frame's orientation error e = log3(R_refᵀ R(q)) ∈ R³ [rad], with exact J and Hessian.

Choice of error: the rotation vector of E = R_refᵀ R (axis × angle, θ = ‖e‖ < π), the standard
of Pinocchio-based task solvers (pink, mink). With ω the frame's angular velocity in the world
axes (rows 3–5 of the LOCAL_WORLD_ALIGNED frame Jacobian, J_ω), Ė Eᵀ = [R_refᵀ ω]×, so

    ė = Jl⁻¹(e) R_refᵀ ω,   Jl⁻¹(e) = I − ½[e]× + c(θ)[e]×²,
    c(θ) = 1/θ² − (1 + cos θ)/(2θ sin θ)                     (left Jacobian inverse of SO(3))

hence J_e = Jl⁻¹(e) W with W = R_refᵀ J_ω (3, nv), and

    H_e[:, j, k] = (∂Jl⁻¹/∂q_k) w_j + Jl⁻¹ R_refᵀ ∂J_ω[:, j]/∂q_k,
    (∂Jl⁻¹/∂q_k) w = −½ d_k × w + g(θ)(e·d_k)[e]×² w + c(θ)(d_k × (e × w) + e × (d_k × w)),

with d_k = J_e[:, k] and g(θ) = c′(θ)/θ; ∂J_ω/∂q is the angular part of Pinocchio's frame
kinematic Hessian. c and g use their Taylor series below θ = 0.1 rad (no cancellation). The
error is smooth for θ < π; at θ = π (a half-turn from the reference) log3 is not
differentiable and c(θ) diverges.

Example
-------
>>> import numpy as np, example_robot_data as erd
>>> model = erd.load("panda").model
>>> out = FrameOrientation(model, "panda_hand_tcp")
>>> y, J, H = out.kinematics(model.createData(), np.zeros(model.nq) + 0.1)
>>> y.shape, J.shape, H.shape
((3,), (3, 9), (3, 9, 9))
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import FloatArray, as_array
from ..exceptions import InvalidInput
from .base import Output, frame_hessian, frame_jacobian

#: Below this angle [rad] c(θ) and g(θ) come from their Taylor series.
SERIES_BELOW = 0.1


def skew(v: FloatArray) -> FloatArray:
    """[v]× (3, 3): skew(v) @ w = v × w."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def log3_coefficients(theta: float) -> tuple[float, float]:
    """``(c(θ), g(θ))``: c = 1/θ² − (1 + cos θ)/(2θ sin θ), g = c′(θ)/θ (0 ≤ θ < π).

    Example
    -------
    >>> c, g = log3_coefficients(0.0)
    >>> round(c * 12, 12), round(g * 360, 12)
    (1.0, 1.0)
    """
    t2 = theta * theta
    if theta < SERIES_BELOW:
        # cot x = 1/x − x/3 − x³/45 − 2x⁵/945 − x⁷/4725 − 2x⁹/93555 …, x = θ/2
        c = 1 / 12 + t2 * (1 / 720 + t2 * (1 / 30240 + t2 * (1 / 1209600 + t2 / 47900160)))
        g = 1 / 360 + t2 * (4 / 30240 + t2 * (6 / 1209600 + t2 * 8 / 47900160))
        return c, g
    half = 0.5 * theta
    cot = math.cos(half) / math.sin(half)
    csc2 = 1.0 / math.sin(half) ** 2
    c = 1.0 / t2 - cot / (2.0 * theta)
    dc = -2.0 / (t2 * theta) + csc2 / (4.0 * theta) + cot / (2.0 * t2)
    return c, dc / theta


def jl_inverse(e: FloatArray) -> FloatArray:
    """Jl⁻¹(e) (3, 3), the inverse left Jacobian of SO(3) (= Pinocchio's ``Jlog3`` transposed)."""
    c, _ = log3_coefficients(float(np.linalg.norm(e)))
    K = skew(e)
    return np.eye(3) - 0.5 * K + c * (K @ K)


def orientation_derivatives(e: FloatArray, W: FloatArray,
                            dW: FloatArray | None) -> tuple[FloatArray, FloatArray | None]:
    """``(J_e (3, nv), H_e (3, nv, nv) or None)`` for e = log3(E), Ė Eᵀ = [W q̇]×.

    ``W`` (3, nv) maps q̇ to the left (spatial) angular velocity of E; ``dW`` (3, nv, nv)
    is ``dW[:, j, k] = ∂W[:, j]/∂q_k`` (or None for the Jacobian only).
    """
    theta = float(np.linalg.norm(e))
    c, g = log3_coefficients(theta)
    K = skew(e)
    K2 = K @ K
    Jl_inv = np.eye(3) - 0.5 * K + c * K2
    Je = Jl_inv @ W
    if dW is None:
        return Je, None
    Wt, Dt = W.T, Je.T  # (nv, 3): w_j, d_k
    Wj, Dk = Wt[:, None, :], Dt[None, :, :]  # broadcast over (j, k)
    t1 = -0.5 * np.cross(Dk, Wj)
    t2 = g * (Dt @ e)[None, :, None] * (Wt @ K2.T)[:, None, :]
    ew = np.cross(e, Wt)[:, None, :]  # e × w_j
    t3 = c * (np.cross(Dk, ew) + np.cross(e, np.cross(Dk, Wj)))
    H = np.moveaxis(t1 + t2 + t3, -1, 0) + np.einsum("ab,bjk->ajk", Jl_inv, dW)
    return Je, H


def rotation(R: Any, name: str) -> FloatArray:
    """``R`` as a (3, 3) rotation matrix (orthonormal to 1e-9, det +1) or InvalidInput."""
    M = as_array(R, name, (3, 3))
    if not (np.allclose(M.T @ M, np.eye(3), atol=1e-9) and np.linalg.det(M) > 0):
        raise InvalidInput(f"{name} = {M.tolist()} is not a rotation matrix (expected "
                           "RᵀR = I to 1e-9 and det R = +1)", name=name, value=M)
    return M


class FrameOrientation(Output):
    """Orientation error e = log3(R_refᵀ R(q)) (3,) [rad] of a frame w.r.t. a reference.

    Parameters
    ----------
    model
        Pinocchio model.
    frame
        Frame name.
    reference
        R_ref (3, 3), a rotation matrix in the world frame (default identity).
    """

    m = 3

    def __init__(self, model: pin.Model, frame: str, reference: Any = None) -> None:
        super().__init__(model, [frame])
        self.reference = np.eye(3) if reference is None else rotation(reference, "reference")

    def _from_data(self, data: pin.Data, order: int) -> tuple[FloatArray, ...]:
        fid = self.frame_ids[0]
        E = self.reference.T @ np.asarray(data.oMf[fid].rotation)
        e = np.array(pin.log3(E))
        if order == 0:
            return (e,)
        W = self.reference.T @ frame_jacobian(self.model, data, fid)[3:]
        dW = None
        if order == 2:
            dW = np.einsum("ab,bjk->ajk", self.reference.T, frame_hessian(self.model, data,
                                                                            fid)[3:])
        Je, He = orientation_derivatives(e, W, dW)
        return (e, Je) if He is None else (e, Je, He)

    def __repr__(self) -> str:
        return f"FrameOrientation(frame={self.frames[0]!r})"
