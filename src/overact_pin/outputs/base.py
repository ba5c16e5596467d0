"""The output interface: y = h(q) (m,), its Jacobian (m, nv) and kinematic Hessian (m, nv, nv).

An :class:`Output` is built on a ``pin.Model`` (it resolves and checks its frame names once) and
evaluated with a ``pin.Data`` of that model and a Pinocchio configuration ``q`` (nq,). Every
quantity comes from Pinocchio's frame placements, frame Jacobians and kinematic Hessians of one
pass (``computeJointJacobians`` + ``computeJointKinematicHessians``), never from finite
differences.

Conventions
-----------
- Derivatives are taken along Pinocchio's tangent space, at v = 0 of ``q ⊕ v``
  (``pin.integrate``): ``J[:, j] = ∂y/∂v_j`` and ``H[:, j, k] = ∂J[:, j]/∂v_k``. With 1-DoF
  joints only (revolute, continuous, prismatic: every robot :class:`~overact_pin.Robot`
  accepts), v_j is the plain coordinate and ``H[i, j, k] = ∂²y_i/∂q_j∂q_k``, symmetric in
  (j, k). With a multi-DoF joint (spherical, free-flyer) the tangent directions do not commute
  and H is not symmetric (still exact: tested against finite differences of J).
- Pinocchio's ``getFrameKinematicHessian`` returns a (6, nv, nv) tensor whose buffer is
  column-major: :func:`frame_hessian` reads it as ``H6[:, j, k] = ∂J6[:, j]/∂q_k``
  (LOCAL_WORLD_ALIGNED; checked against finite differences in the tests).
- Batched forms (B rows) loop over the rows with the same single pass (Pinocchio has no batched
  pass), so a row's numbers do not depend on B.

Example
-------
>>> import numpy as np, pinocchio as pin
>>> from overact_pin.robot import shipped_urdf
>>> from overact_pin.outputs import FramePosition
>>> model = pin.buildModelFromUrdf(str(shipped_urdf("planar_3r")))
>>> out = FramePosition(model, "ee", rows=(0, 1))
>>> y, J, H = out.kinematics(model.createData(), np.zeros(3))
>>> y.round(12).tolist(), J.shape, H.shape
([1.2, 0.0], (2, 3), (2, 3, 3))
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import FloatArray, as_array
from ..exceptions import InvalidInput, UnknownName

Kinematics = tuple[FloatArray, FloatArray, FloatArray]

_LWA = pin.LOCAL_WORLD_ALIGNED


def frame_id(model: pin.Model, name: str) -> int:
    """Index of frame ``name`` in ``model``; :class:`UnknownName` listing the valid frames."""
    if not isinstance(name, str) or not model.existFrame(name):
        frames = [f.name for f in model.frames if f.name != "universe"]
        raise UnknownName(f"frame {name!r} does not exist in model {model.name!r}; frames: "
                          f"{', '.join(frames)}", name=name, valid=frames)
    return int(model.getFrameId(name))


def frame_jacobian(model: pin.Model, data: pin.Data, fid: int) -> FloatArray:
    """(6, nv) LOCAL_WORLD_ALIGNED frame Jacobian (linear rows 0–2, world angular rows 3–5).

    Needs ``computeJointJacobians`` on ``data`` first.
    """
    return np.asarray(pin.getFrameJacobian(model, data, fid, _LWA))


def frame_hessian(model: pin.Model, data: pin.Data, fid: int) -> FloatArray:
    """(6, nv, nv) ``H6[:, j, k] = ∂J6[:, j]/∂q_k`` of :func:`frame_jacobian`.

    Needs ``computeJointKinematicHessians`` on ``data`` first. The linear part is the
    position's true Hessian (symmetric); the angular part is the derivative of the world
    angular-velocity Jacobian (not symmetric: ω is not a gradient).
    """
    H = np.asarray(pin.getFrameKinematicHessian(model, data, fid, _LWA))
    nv = model.nv
    return H.reshape(-1).reshape((6, nv, nv), order="F")


class Output(abc.ABC):
    """Base class of outputs y = h(q) ∈ R^m of a Pinocchio model.

    Subclasses call ``super().__init__(model, frames)`` with the frame names they read, set
    :attr:`m` and implement :meth:`_from_data`.

    Parameters
    ----------
    model
        The Pinocchio model (any joints; derivatives are along its tangent space, nv).
    frames
        Names of the frames the output reads (checked: :class:`UnknownName` lists the valid
        ones).
    """

    #: Output dimension.
    m: int = 0

    def __init__(self, model: pin.Model, frames: Sequence[str]) -> None:
        if not isinstance(model, pin.Model):
            raise InvalidInput(f"model is a {type(model).__name__}, expected a pinocchio.Model",
                               name="model", value=model)
        self.model = model
        self.frames = tuple(frames)
        self.frame_ids = tuple(frame_id(model, f) for f in self.frames)

    @property
    def nq(self) -> int:
        """Size of the Pinocchio configuration."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Size of the tangent space (columns of J)."""
        return int(self.model.nv)

    # ------------------------------------------------------------------ checks
    def _check_data(self, data: Any) -> None:
        if not isinstance(data, pin.Data):
            raise InvalidInput(f"data is a {type(data).__name__}, expected a pinocchio.Data of "
                               "the output's model (model.createData())", name="data",
                               value=data)
        if len(data.oMi) != self.model.njoints or len(data.oMf) != self.model.nframes:
            raise InvalidInput(
                f"data has {len(data.oMi)} joints and {len(data.oMf)} frames, expected "
                f"{self.model.njoints} and {self.model.nframes} (a Data of another model)",
                name="data", value=(len(data.oMi), len(data.oMf)))

    def _check_q(self, q: Any) -> FloatArray:
        return as_array(q, "q", (self.nq,))

    # ------------------------------------------------------------------ evaluation
    def _pass(self, data: pin.Data, q: FloatArray, order: int) -> None:
        model = self.model
        if order == 0:
            pin.forwardKinematics(model, data, q)
        else:
            pin.computeJointJacobians(model, data, q)
            if order == 2:
                pin.computeJointKinematicHessians(model, data)
        for fid in self.frame_ids:
            pin.updateFramePlacement(model, data, fid)

    @abc.abstractmethod
    def _from_data(self, data: pin.Data, order: int) -> tuple[FloatArray, ...]:
        """Read (y,), (y, J) or (y, J, H) from ``data`` after a pass of ``order`` (0, 1, 2)."""

    def value(self, data: pin.Data, q: Any) -> FloatArray:
        """Return y = h(q) (m,) at the Pinocchio configuration ``q`` (nq,)."""
        self._check_data(data)
        q = self._check_q(q)
        self._pass(data, q, 0)
        return self._from_data(data, 0)[0]

    def jacobian(self, data: pin.Data, q: Any) -> FloatArray:
        """Return J = ∂h/∂v (m, nv)."""
        self._check_data(data)
        q = self._check_q(q)
        self._pass(data, q, 1)
        return self._from_data(data, 1)[1]

    def kinematics(self, data: pin.Data, q: Any) -> Kinematics:
        """Return ``(y (m,), J (m, nv), H (m, nv, nv))``, H[i, j, k] = ∂²y_i/∂v_j∂v_k."""
        self._check_data(data)
        q = self._check_q(q)
        self._pass(data, q, 2)
        y, J, H = self._from_data(data, 2)
        return y, J, H

    def kinematics_batch(self, data: pin.Data, Q: Any) -> Kinematics:
        """Return ``(Y (B, m), J (B, m, nv), H (B, m, nv, nv))`` for configurations ``Q`` (B, nq).

        One Pinocchio pass per row (the same as :meth:`kinematics`, row for row).
        """
        self._check_data(data)
        Q = as_array(Q, "Q", (None, self.nq))
        B, m, nv = Q.shape[0], self.m, self.nv
        Y, J, H = np.empty((B, m)), np.empty((B, m, nv)), np.empty((B, m, nv, nv))
        for b in range(B):
            self._pass(data, Q[b], 2)
            Y[b], J[b], H[b] = self._from_data(data, 2)
        return Y, J, H

    def __repr__(self) -> str:
        return f"{type(self).__name__}(frames={list(self.frames)}, m={self.m})"


def checked_kinematics(output: Output, data: pin.Data, q: Any) -> Kinematics:
    """Evaluate ``output.kinematics(data, q)`` and check its shapes and finiteness.

    For outputs written outside the package (any object with ``m``, ``nv`` and
    ``kinematics``): a wrong shape raises :class:`InvalidInput` naming the expected one.

    Example
    -------
    >>> import numpy as np, pinocchio as pin
    >>> from overact_pin.robot import shipped_urdf
    >>> from overact_pin.outputs import FramePosition
    >>> model = pin.buildModelFromUrdf(str(shipped_urdf("planar_3r")))
    >>> y, J, H = checked_kinematics(FramePosition(model, "ee"), model.createData(), np.zeros(3))
    >>> J.shape
    (3, 3)
    """
    m, nv = int(output.m), int(output.nv)
    res = output.kinematics(data, q)
    if not (isinstance(res, tuple) and len(res) == 3):
        raise InvalidInput(f"{type(output).__name__}.kinematics returned {type(res).__name__},"
                           " expected a tuple (y, J, H)", name="output", value=output)
    y = as_array(res[0], f"{type(output).__name__} value", (m,))
    J = as_array(res[1], f"{type(output).__name__} Jacobian", (m, nv))
    H = as_array(res[2], f"{type(output).__name__} Hessian", (m, nv, nv))
    return y, J, H


__all__ = [
    "Kinematics",
    "Output",
    "checked_kinematics",
    "frame_hessian",
    "frame_id",
    "frame_jacobian",
]
