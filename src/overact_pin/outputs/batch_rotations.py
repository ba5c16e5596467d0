"""Frame rotations and world angular Jacobians of a Pinocchio model, vectorised over B rows.

For models whose joints all have one degree of freedom (revolute, continuous, prismatic,
aligned or not), the forward pass over the kinematic tree is run once for all B configurations
with numpy: every joint's world rotation R_j = R_parent · R_placement · Rot(a_j, θ_j) (B, 3, 3)
(Rodrigues; a prismatic joint does not rotate), and its world axis R_parent R_placement a_j is
its column of every supported frame's angular Jacobian (zero for a prismatic joint). This is
all :class:`~overact_pin.outputs.WeightedFrameAxes` needs; positions are not computed.

Example
-------
>>> import numpy as np
>>> from overact_pin.systems import cmg
>>> model = cmg.build_model()
>>> tree = BatchRotations(model)
>>> Q = np.stack([cmg.configuration(model, [0.1, 0.2, 0.3, 0.4])] * 5)
>>> R, Jw = tree.frames(Q, [model.getFrameId("rotor1_link")])
>>> R.shape, Jw.shape
((5, 1, 3, 3), (5, 1, 3, 8))
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from .._validation import FloatArray
from ..exceptions import RobotModelError


def joint_kinds(model: pin.Model) -> list[tuple[str, FloatArray] | None]:
    """``(kind, unit axis)`` of joints 1 … njoints − 1 when 1-DoF, else None (one FK pass).

    Read from each joint's motion subspace S (6, 1) in its own frame (Pinocchio's
    ``data.joints[j].S``): a revolute joint (``"revolute"``, or ``"continuous"`` with its
    (cos, sin) coordinates) has a pure angular S, a prismatic joint a pure linear one; any other
    joint (several DoF, helical, …), or a joint whose axis is not a unit vector (Pinocchio
    then turns by θ‖a‖; URDF axes are normalised by the parser), gives None. (Pinocchio 4.1's
    Python binding of ``JointModelRevoluteUnboundedUnaligned`` has no ``axis`` attribute; S
    works for all.)
    """
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    out: list[tuple[str, FloatArray] | None] = []
    for j in range(1, model.njoints):
        jm = model.joints[j]
        kind: tuple[str, FloatArray] | None = None
        if jm.nv == 1 and jm.nq in (1, 2):
            S = np.asarray(data.joints[j].S, dtype=float).reshape(6)
            lin, ang = S[:3], S[3:]
            unit = abs(float(np.linalg.norm(S)) - 1.0) < 1e-12
            if not unit:  # a non-unit axis scales the angle (pin.JointModelRevoluteUnaligned)
                kind = None
            elif not np.any(lin) and np.any(ang):
                kind = ("continuous" if jm.nq == 2 else "revolute"), ang / np.linalg.norm(ang)
            elif np.any(lin) and not np.any(ang) and jm.nq == 1:
                kind = "prismatic", lin / np.linalg.norm(lin)
        out.append(kind)
    return out


def joint_kind(model: pin.Model, j: int) -> tuple[str, FloatArray] | None:
    """``(kind, unit axis)`` of joint ``j`` ≥ 1 (see :func:`joint_kinds`)."""
    return joint_kinds(model)[j - 1]


def supported(model: pin.Model) -> bool:
    """Return True when every joint of ``model`` has one degree of freedom (:func:`joint_kinds`)."""
    return all(k is not None for k in joint_kinds(model))


class BatchRotations:
    """The vectorised rotation pass of a model with 1-DoF joints only.

    Parameters
    ----------
    model
        Pinocchio model.

    Raises
    ------
    RobotModelError
        A joint has more than one degree of freedom (spherical, free-flyer, …).
    """

    def __init__(self, model: pin.Model) -> None:
        self.model = model
        self._joints: list[tuple[int, FloatArray, str, FloatArray, int, int]] = []
        for j, info in enumerate(joint_kinds(model), start=1):
            if info is None:
                raise RobotModelError(
                    f"joint {model.names[j]!r} ({model.joints[j].shortname()}) has "
                    f"{model.joints[j].nv} degrees of freedom; the batched rotation pass "
                    "takes 1-DoF joints only", name=model.names[j])
            kind, axis = info
            placement = np.asarray(model.jointPlacements[j].rotation, dtype=float)
            self._joints.append((int(model.parents[j]), placement, kind, axis,
                                 int(model.joints[j].idx_q), int(model.joints[j].idx_v)))

    def joints(self, Q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """World rotations (B, njoints, 3, 3) and world axes (B, njoints, 3) at ``Q`` (B, nq).

        Row 0 is the universe (identity, zero axis); a prismatic joint's axis is zero (no
        angular velocity).
        """
        B = Q.shape[0]
        nj = self.model.njoints
        R = np.empty((B, nj, 3, 3))
        R[:, 0] = np.eye(3)
        axes = np.zeros((B, nj, 3))
        for j, (parent, placement, kind, a, iq, _) in enumerate(self._joints, start=1):
            # (B, 3, 3) @ constant (3, 3) as one (3B, 3) @ (3, 3) product
            base = (R[:, parent].reshape(-1, 3) @ placement).reshape(B, 3, 3)
            if kind == "prismatic":
                R[:, j] = base
                continue
            if kind == "continuous":
                c, s = Q[:, iq], Q[:, iq + 1]
            else:
                c, s = np.cos(Q[:, iq]), np.sin(Q[:, iq])
            K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
            flat = base.reshape(-1, 3)
            bK = (flat @ K).reshape(B, 3, 3)
            bK2 = (flat @ (K @ K)).reshape(B, 3, 3)
            # Rodrigues: base Rot(a, θ) = base + sin θ base K + (1 − cos θ) base K²
            R[:, j] = base + s[:, None, None] * bK + (1.0 - c)[:, None, None] * bK2
            axes[:, j] = (flat @ a).reshape(B, 3)
        return R, axes

    def frames(self, Q: FloatArray, frame_ids: Sequence[int]) -> tuple[FloatArray, FloatArray]:
        """Rotations (B, k, 3, 3) and world angular Jacobians (B, k, 3, nv) of the frames."""
        model = self.model
        R, axes = self.joints(Q)
        B, k = Q.shape[0], len(frame_ids)
        Rf = np.empty((B, k, 3, 3))
        Jw = np.zeros((B, k, 3, model.nv))
        for i, fid in enumerate(frame_ids):
            frame = model.frames[fid]
            parent = int(frame.parentJoint)
            Rf[:, i] = (R[:, parent].reshape(-1, 3)
                        @ np.asarray(frame.placement.rotation)).reshape(B, 3, 3)
            for j in model.supports[parent]:
                if j > 0:
                    Jw[:, i, :, self._joints[j - 1][5]] = axes[:, j]
        return Rf, Jw


__all__ = ["BatchRotations", "joint_kind", "joint_kinds", "supported"]
