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
[1.1549, 0.0, 0.0]
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import FloatArray, as_array
from ..exceptions import InvalidInput
from .base import Kinematics, Output, frame_hessian, frame_jacobian
from .batch_rotations import BatchRotations, joint_kinds, supported


class SingleJointAxes:
    """The batch of Σ_i w_i R_i(q) a_i when each frame is turned by one revolute joint only.

    If frame i hangs (through fixed placements) on a single revolute joint j_i whose parent is
    the world, R_i(θ) a_i = P_i Rot(u_i, θ) b_i with P_i the joint placement's rotation, u_i
    its axis and b_i = F_i a_i (F_i the frame's placement in the joint), so by Rodrigues

        v_i(θ) = c0_i + cos θ c1_i + sin θ c2_i,
        c0_i = P_i (u_i·b_i) u_i,   c1_i = P_i (b_i − (u_i·b_i) u_i),   c2_i = P_i (u_i × b_i),

    and h = Σ w_i v_i, ∂h/∂θ_j = Σ_{i: j_i = j} w_i (−sin θ c1_i + cos θ c2_i), ∂²h/∂θ_j² =
    Σ_{i: j_i = j} w_i (−cos θ c1_i − sin θ c2_i), every mixed second derivative 0. The
    constants are read once from the Pinocchio model (placements, motion subspaces); y, J and
    H are linear in (cos θ_i, sin θ_i), so each call is the (B, 2k) cosines and sines (from the
    half-angle tangent, as the arms' batch: numpy's tan is vectorised) times three constant
    matrices (a gimbal cluster: the CMG pyramid's locked model). :meth:`build` returns None
    for any other model.
    """

    def __init__(self, c0: FloatArray, c1: FloatArray, c2: FloatArray, iq: np.ndarray,
                 continuous: np.ndarray, select: FloatArray) -> None:
        k, nv = select.shape
        self.c0 = c0  # (3,)
        self.iq, self.continuous = iq, continuous  # (k,)
        self.nv = nv
        # Y = [c s] @ MY + c0;  J = [c s] @ MJ;  H = [c s] @ MH (flattened (3, nv), (3, nv, nv))
        self.MY = np.vstack([c1, c2])  # (2k, 3)
        self.MJ = np.vstack([np.einsum("ix,iv->ixv", c2, select).reshape(k, 3 * nv),
                             np.einsum("ix,iv->ixv", -c1, select).reshape(k, 3 * nv)])
        diag = np.einsum("iv,vw->ivw", select, np.eye(nv))  # (k, nv, nv): e_v e_vᵀ per frame
        self.MH = np.vstack([np.einsum("ix,ivw->ixvw", -c1, diag).reshape(k, 3 * nv * nv),
                             np.einsum("ix,ivw->ixvw", -c2, diag).reshape(k, 3 * nv * nv)])

    @classmethod
    def build(cls, model: pin.Model, frame_ids: Sequence[int], axes: FloatArray,
              weights: FloatArray) -> SingleJointAxes | None:
        """Return the plan for ``model``'s frames, or None if a frame is not on one joint."""
        kinds = joint_kinds(model)
        k = len(frame_ids)
        c0, c1, c2 = np.zeros(3), np.empty((k, 3)), np.empty((k, 3))
        iq, cont = np.empty(k, dtype=np.intp), np.zeros(k, dtype=bool)
        select = np.zeros((k, model.nv))
        for i, (fid, a, w) in enumerate(zip(frame_ids, axes, weights, strict=True)):
            frame = model.frames[fid]
            j = int(frame.parentJoint)
            if j == 0 or list(model.supports[j]) != [0, j] or int(model.parents[j]) != 0:
                return None
            info = kinds[j - 1]
            if info is None or info[0] == "prismatic":
                return None
            kind, u = info
            P = np.asarray(model.jointPlacements[j].rotation, dtype=float)
            b = np.asarray(frame.placement.rotation, dtype=float) @ a
            along = float(u @ b) * u
            c0 += w * (P @ along)
            c1[i] = w * (P @ (b - along))
            c2[i] = w * (P @ np.cross(u, b))
            iq[i] = int(model.joints[j].idx_q)
            cont[i] = kind == "continuous"
            select[i, int(model.joints[j].idx_v)] = 1.0
        return cls(c0, c1, c2, iq, cont, select)

    def __call__(self, Q: FloatArray) -> Kinematics:
        """``(Y (B, 3), J (B, 3, nv), H (B, 3, nv, nv))`` at Pinocchio configurations ``Q``."""
        B, k, nv = Q.shape[0], len(self.iq), self.nv
        tq = np.tan(0.5 * Q[:, self.iq])  # (B, k)
        t2 = tq * tq
        inv = 1.0 / (1.0 + t2)
        cs = np.empty((B, 2 * k))
        np.multiply(1.0 - t2, inv, out=cs[:, :k])
        np.multiply(tq + tq, inv, out=cs[:, k:])
        if np.any(self.continuous):  # (cos, sin) are the joint's own coordinates
            cols = np.flatnonzero(self.continuous)
            cs[:, cols] = Q[:, self.iq[cols]]
            cs[:, k + cols] = Q[:, self.iq[cols] + 1]
        Y = cs @ self.MY
        Y += self.c0
        J = (cs @ self.MJ).reshape(B, 3, nv)
        H = (cs @ self.MH).reshape(B, 3, nv, nv)
        return Y, J, H


def weighted_axes_batch(R: FloatArray, Jw: FloatArray, *, axes: FloatArray,
                        weights: FloatArray) -> Kinematics:
    """h, J, H of Σ_i w_i R_i a_i from rotations and angular Jacobians, vectorised over rows.

    ``R`` (B, k, 3, 3) frame rotations, ``Jw`` (B, k, 3, nv) their world angular Jacobians on a
    model whose frames are moved by 1-DoF joints numbered ancestors first; ``axes`` (k, 3),
    ``weights`` (k,). Returns ``(Y (B, 3), J (B, 3, nv), H (B, 3, nv, nv))`` (see
    :meth:`WeightedFrameAxes.kinematics_batch`).
    """
    V = np.einsum("bixy,iy->bix", R, axes)  # (B, k, 3) world axes
    Y = np.einsum("i,bix->bx", weights, V)
    Wv = weights[None, :, None] * V  # w_i v_i
    # Jv[b, i, :, j] = w_i ω_ij × v_i
    Jv = np.empty_like(Jw)
    Jv[:, :, 0] = Jw[:, :, 1] * Wv[:, :, 2, None] - Jw[:, :, 2] * Wv[:, :, 1, None]
    Jv[:, :, 1] = Jw[:, :, 2] * Wv[:, :, 0, None] - Jw[:, :, 0] * Wv[:, :, 2, None]
    Jv[:, :, 2] = Jw[:, :, 0] * Wv[:, :, 1, None] - Jw[:, :, 1] * Wv[:, :, 0, None]
    J = Jv.sum(axis=1)
    # T[b, :, j, l] = Σ_i ω_ij × (w_i ω_il × v_i); H takes T at (min, max) of (j, l)
    A = np.swapaxes(Jw, 1, 3)  # (B, nv, 3, k)
    C = np.swapaxes(Jv, 1, 2)  # (B, 3, k, nv)
    T = np.empty((Jw.shape[0], 3, Jw.shape[3], Jw.shape[3]))
    T[:, 0] = A[:, :, 1] @ C[:, 2] - A[:, :, 2] @ C[:, 1]
    T[:, 1] = A[:, :, 2] @ C[:, 0] - A[:, :, 0] @ C[:, 2]
    T[:, 2] = A[:, :, 0] @ C[:, 1] - A[:, :, 1] @ C[:, 0]
    upper = np.triu(np.ones(T.shape[-2:], dtype=bool))
    H = np.where(upper, T, np.swapaxes(T, -1, -2))
    return Y, J, H


def _skew(v: FloatArray) -> FloatArray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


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
        # the vectorised batch needs 1-DoF joints only (see :meth:`kinematics_batch`)
        self._tree = BatchRotations(model) if supported(model) else None
        self._one_dof = self._tree is not None
        self._single = (SingleJointAxes.build(model, self.frame_ids, self.axes, self.weights)
                        if self._one_dof else None)

    def _from_data(self, data: pin.Data, order: int) -> tuple[FloatArray, ...]:
        model, nv = self.model, self.nv
        k = len(self.frame_ids)
        V = np.stack([np.asarray(data.oMf[f].rotation) @ a
                      for f, a in zip(self.frame_ids, self.axes, strict=True)])  # (k, 3)
        h = self.weights @ V
        if order == 0:
            return (h,)
        Jw = np.empty((k, 3, nv))  # world angular Jacobian of each frame
        Jv = np.empty((k, 3, nv))  # w_i ω_j × v_i
        minus_vx = []
        for i, (fid, w, v) in enumerate(zip(self.frame_ids, self.weights, V, strict=True)):
            Jw[i] = frame_jacobian(model, data, fid)[3:]
            minus_vx.append(_skew(-w * v))  # w ω × v = −w [v]× ω
            Jv[i] = minus_vx[-1] @ Jw[i]
        J = Jv.sum(axis=0)
        if order == 1:
            return h, J
        flat = np.zeros((3, nv * nv))
        for i, fid in enumerate(self.frame_ids):  # w ∂ω_j/∂q_k × v
            flat += minus_vx[i] @ frame_hessian(model, data, fid)[3:].reshape(3, nv * nv)
        H = flat.reshape(3, nv, nv)
        # Σ_i w_i ω_j × (ω_k × v_i): cross products of Jw's columns j with Jv's columns k
        A, B = Jw.transpose(1, 2, 0), Jv.transpose(1, 0, 2)  # (3, nv, k), (3, k, nv)
        H[0] += A[1] @ B[2] - A[2] @ B[1]
        H[1] += A[2] @ B[0] - A[0] @ B[2]
        H[2] += A[0] @ B[1] - A[1] @ B[0]
        return h, J, H

    def kinematics_batch(self, data: pin.Data, Q: Any) -> Kinematics:
        """Return ``(Y (B, 3), J (B, 3, nv), H (B, 3, nv, nv))`` for configurations ``Q`` (B, nq).

        When every joint of the model has one degree of freedom (revolute, continuous,
        prismatic), the rotations and world angular Jacobians of every row come from one
        vectorised numpy pass (:class:`~overact_pin.outputs.batch_rotations.BatchRotations`),
        and so does the Hessian: on such a chain ∂ω_j/∂q_k = ω_k × ω_j when joint k precedes
        joint j (Pinocchio numbers ancestors first), else 0, so by the Jacobi identity
        H[:, j, k] = Σ_i w_i ω_a × (ω_b × v_i) with a = min(j, k), b = max(j, k) — the same
        tensor as Pinocchio's kinematic Hessian (the tests check both paths agree to round-off).
        When moreover each frame is turned by a single revolute joint on the world (a gimbal
        cluster), the closed Rodrigues form of :class:`SingleJointAxes` (constants read from
        the model once). Otherwise, the generic per-row Pinocchio pass.
        """
        if self._tree is None:
            return super().kinematics_batch(data, Q)
        self._check_data(data)
        Q = as_array(Q, "Q", (None, self.nq))
        if self._single is not None:
            return self._single(Q)
        R, Jw = self._tree.frames(Q, self.frame_ids)
        return weighted_axes_batch(R, Jw, axes=self.axes, weights=self.weights)

    def __repr__(self) -> str:
        return f"WeightedFrameAxes(frames={list(self.frames)}, weights={self.weights.tolist()})"
