"""A robot's output given as an object of :mod:`overact_pin.outputs` (or a user-written one).

The robot evaluates the output on its own Pinocchio model and data at the Pinocchio
configuration of its plain coordinates (continuous joints become (cos, sin) pairs) and keeps
the Jacobian's and Hessian's columns of its actuated joints, in the order of ``q``. The
actuated joints are the union of the supports of the output's frames (a tree: e.g. the four
gimbals of a CMG cluster, each moving one rotor frame); a joint outside them is an error
(lock it with ``pin.buildReducedModel`` before building the output).

Outputs of the package are trusted; any other object (it needs ``m``, ``nv`` and
``kinematics(data, q)``, optionally ``kinematics_batch(data, Q)`` and ``frame_ids``) goes
through :func:`~overact_pin.outputs.checked_kinematics`, so a wrong-shape Jacobian raises a
clear :class:`~overact_pin.exceptions.InvalidInput`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import FloatArray, as_array
from ..exceptions import InvalidInput, RobotModelError
from ..outputs import FrameOrientation, FramePose, Output, checked_kinematics


def named_output(model: pin.Model, ee_frame: str, name: str) -> Output:
    """Build the output called ``name`` on ``ee_frame``.

    ``"pose"``: :class:`~overact_pin.outputs.FramePose` (m = 6: position [m], then orientation
    error [rad]); ``"orientation"``: :class:`~overact_pin.outputs.FrameOrientation` (m = 3). The
    orientation error's reference is the frame's orientation at the model's neutral
    configuration (so the error stays far from its singularity at a half turn).
    """
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    reference = np.array(data.oMf[model.getFrameId(ee_frame)].rotation)
    if name == "pose":
        return FramePose(model, ee_frame, reference)
    return FrameOrientation(model, ee_frame, reference)


def is_output_object(output: Any) -> bool:
    """Tell whether ``output`` is an output object (not a name or a row selection)."""
    return hasattr(output, "kinematics") and hasattr(output, "m")


class GeneralOutput:
    """An output object evaluated for a robot: plain columns of J and H, checks, batches.

    Parameters
    ----------
    output
        The output object (built on ``model``).
    model
        The robot's Pinocchio model.
    v_columns
        Index in Pinocchio's v (nv,) of each actuated joint, in the order of ``q`` (n,).
    """

    def __init__(self, output: Any, model: pin.Model, v_columns: Sequence[int]) -> None:
        self.output = output
        self.trusted = isinstance(output, Output)
        m, nv = int(output.m), int(output.nv)
        out_model = getattr(output, "model", None)
        if out_model is not None and out_model is not model and (
                out_model.nq != model.nq or out_model.nv != model.nv
                or list(out_model.names) != list(model.names)):
            raise InvalidInput(
                f"the output is built on model {out_model.name!r} (nq = {out_model.nq}, nv = "
                f"{out_model.nv}), expected the robot's model {model.name!r} (nq = {model.nq}, "
                f"nv = {model.nv})", name="output", value=output)
        if nv != model.nv:
            raise InvalidInput(f"output.nv = {nv}, expected the robot model's nv = {model.nv}",
                               name="output", value=output)
        self.m = m
        cols = np.asarray(v_columns, dtype=np.intp)
        self.cols = cols
        self.identity = bool(np.array_equal(cols, np.arange(nv)))

    def kinematics(self, data: pin.Data, qp: FloatArray) -> tuple[FloatArray, FloatArray,
                                                                   FloatArray]:
        """``(y (m,), J (m, n), H (m, n, n))`` at the Pinocchio configuration ``qp``."""
        if self.trusted:
            y, J, H = self.output.kinematics(data, qp)
        else:
            y, J, H = checked_kinematics(self.output, data, qp)
        if self.identity:
            return y, J, H
        c = self.cols
        return y, J[:, c], H[:, c][:, :, c]

    def value(self, data: pin.Data, qp: FloatArray) -> FloatArray:
        """Return y (m,) at ``qp``."""
        if self.trusted:
            return np.asarray(self.output.value(data, qp))
        return self.kinematics(data, qp)[0]

    def jacobian(self, data: pin.Data, qp: FloatArray) -> FloatArray:
        """Return J (m, n) at ``qp``."""
        if self.trusted:
            J = np.asarray(self.output.jacobian(data, qp))
            return J if self.identity else J[:, self.cols]
        return self.kinematics(data, qp)[1]

    def kinematics_batch(self, data: pin.Data, QP: FloatArray) -> tuple[FloatArray, FloatArray,
                                                                        FloatArray]:
        """``(Y (B, m), J (B, m, n), H (B, m, n, n))`` at Pinocchio configurations (B, nq)."""
        out = self.output
        if hasattr(out, "kinematics_batch"):
            Y, J, H = out.kinematics_batch(data, QP)
            if not self.trusted:
                B, m, nv = QP.shape[0], self.m, int(out.nv)
                name = type(out).__name__
                Y = as_array(Y, f"{name} batch value", (B, m))
                J = as_array(J, f"{name} batch Jacobian", (B, m, nv))
                H = as_array(H, f"{name} batch Hessian", (B, m, nv, nv))
        else:
            rows = [self.kinematics(data, q) for q in QP]
            Y = np.stack([r[0] for r in rows])
            return Y, np.stack([r[1] for r in rows]), np.stack([r[2] for r in rows])
        if self.identity:
            return Y, J, H
        c = self.cols
        return Y, np.ascontiguousarray(J[:, :, c]), np.ascontiguousarray(H[:, :, c][:, :, :, c])


def output_support(model: pin.Model, output: Any) -> set[int]:
    """Joint ids that move at least one of the output's frames (the union of their supports).

    An output without ``frame_ids`` is taken to depend on every joint.
    """
    fids = getattr(output, "frame_ids", None)
    if fids is None:
        return set(range(1, model.njoints))
    support: set[int] = set()
    for fid in fids:
        support.update(int(j) for j in model.supports[model.frames[int(fid)].parentJoint])
    support.discard(0)
    return support


def check_dimensions(m: int, n: int, output: Any) -> None:
    """Refuse m > n (the allocation needs at least as many joints as outputs) and m < 1."""
    if m < 1:
        raise InvalidInput(f"output dimension m = {m}, expected m >= 1", name="output",
                           value=output)
    if m > n:
        raise InvalidInput(
            f"output {type(output).__name__} has m = {m} components but the robot has n = {n} "
            "actuated joints: allocation needs m <= n", name="output", value=(m, n))


def check_support(model: pin.Model, output: Any, *, joint_ids: Sequence[int],
                  names: Sequence[str]) -> None:
    """Every actuated joint must move one of the output's frames (else: lock it)."""
    support = output_support(model, output)
    outside = [nm for nm, j in zip(names, joint_ids, strict=True) if j not in support]
    if outside:
        raise RobotModelError(
            f"joints {outside} do not move the output's frames; lock them "
            "(pin.buildReducedModel) and build the output on the reduced model", joints=outside)
    if not support:
        raise RobotModelError("the output's frames are moved by no joint")
