"""The kinematics of a :class:`~overact_pin.robot.Robot`: y, J, H, one configuration or a batch.

:class:`_Kinematics` is a base of :class:`~overact_pin.robot.Robot` (the constructor sets the
model, its data, the output rows and the batch plan): the single-configuration methods are the
allocators' hot path (one Pinocchio pass, the fast input check of :mod:`.coordinates`), the
batched ones run the closed forms of :mod:`.batch` (or the output object's own batch).

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot
>>> robot = Robot.planar_3r()
>>> y, J, H = robot.kinematics(np.zeros(3))
>>> Y, JB, HB = robot.kinematics_batch(np.zeros((1, 3)))
>>> bool(np.allclose(JB[0], J) and np.allclose(HB[0], H))
True
"""

from __future__ import annotations

import functools
from typing import Any, cast

import numpy as np
import pinocchio as pin

from .._validation import FloatArray, as_array, is_finite_float64_rows
from .batch import _batch_pass
from .coordinates import _Coordinates, _plain
from .general import GeneralOutput

# Hot-path aliases (a module-global lookup is cheaper than two attribute lookups).
_LWA = pin.LOCAL_WORLD_ALIGNED
_compute_joint_jacobians = pin.computeJointJacobians
_compute_joint_hessians = pin.computeJointKinematicHessians
_frame_jacobian = pin.getFrameJacobian
_frame_hessian = pin.getFrameKinematicHessian
_update_frame = pin.updateFramePlacement
_forward_kinematics = pin.forwardKinematics


class _Kinematics(_Coordinates):
    """Kinematics methods of :class:`~overact_pin.robot.Robot`."""

    data: pin.Data
    frame_id: int
    rows: tuple[int, ...]
    _rsel: slice | np.ndarray
    _hshape: tuple[int, int, int]
    _general: GeneralOutput | None
    #: A frame-position output on plain coordinates: a clean q goes to Pinocchio as is.
    _direct: bool
    _batch_plan: Any

    # ------------------------------------------------------------------ the output
    @property
    def output_object(self) -> Any:
        """The output object y = h(q) the robot was built with, ``None`` for its frame rows."""
        return None if self._general is None else self._general.output

    @functools.cached_property
    def output_scale(self) -> tuple[float, ...]:
        """Each output row's own scale s (m,) against its calibration system, 1 on the planar arm.

        The EKF's default output covariances (Q's v3, R's m1) are the paper's numbers times s²
        (:mod:`overact_pin.robot.characteristic`: a length ratio for rows in metres, a momentum
        ratio against the package's CMG pyramid, 1 for other rows). Computed on first use (a
        batch of 1024 configurations), then kept.
        """
        from .characteristic import output_scale

        return output_scale(self)

    # ------------------------------------------------------------------ kinematics
    def output(self, q: Any) -> FloatArray:
        """Return the controlled output y = h(q) (m,) [m].

        Example
        -------
        >>> import numpy as np
        >>> from overact_pin import Robot
        >>> (Robot.planar_3r().output(np.zeros(3)).round(12) + 0.0).tolist()
        [1.2, 0.0]
        """
        qp = self._pin_q(self._vec(q, "q"))
        if self._general is not None:
            return self._general.value(self.data, qp)
        _forward_kinematics(self.model, self.data, qp)
        return _update_frame(self.model, self.data, self.frame_id).translation[self._rsel]

    def jacobian(self, q: Any) -> FloatArray:
        """Output Jacobian J = ∂h/∂q (m, n), equal bit for bit to ``kinematics(q)[1]``.

        The lean path for allocators that need only J (pseudo-inverse, damped least squares).

        Example
        -------
        >>> import numpy as np
        >>> from overact_pin import Robot
        >>> (Robot.planar_3r().jacobian(np.zeros(3)).round(12) + 0.0).tolist()
        [[0.0, 0.0, 0.0], [1.2, 0.8, 0.4]]
        """
        if not (self._direct and _plain(q, self._shape)):  # one test on the hot path
            q = self._pin_q(self._vec(q, "q"))
            if self._general is not None:
                return self._general.jacobian(self.data, q)
        model, data = self.model, self.data
        _compute_joint_jacobians(model, data, q)
        return _frame_jacobian(model, data, self.frame_id, _LWA)[self._rsel]

    def hessian(self, q: Any) -> FloatArray:
        """Kinematic Hessian H[i, j, k] = ∂²y_i/∂q_j∂q_k (m, n, n)."""
        return self.kinematics(q)[2]

    def kinematics(self, q: Any) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(y (m,) [m], J (m, n), H (m, n, n))`` at ``q``, from one Pinocchio pass.

        This is the allocators' hot path: one forward pass computes the joint Jacobians and
        their derivatives, then the frame Jacobian, the frame kinematic Hessian and the frame
        position are read from it. ``H`` is a (non-contiguous) view of a fresh array.

        Example
        -------
        >>> import numpy as np
        >>> from overact_pin import Robot
        >>> y, J, H = Robot.planar_3r().kinematics(np.zeros(3))
        >>> (H[:, 2, 2].round(12) + 0.0).tolist()  # -l3 u3 (spec §0)
        [-0.4, 0.0]
        """
        if not (self._direct and _plain(q, self._shape)):  # one test on the hot path
            q = self._pin_q(self._vec(q, "q"))
            if self._general is not None:
                return self._general.kinematics(self.data, q)
        model, data, fid, rows = self.model, self.data, self.frame_id, self._rsel
        _compute_joint_jacobians(model, data, q)
        _compute_joint_hessians(model, data)
        J6 = _frame_jacobian(model, data, fid, _LWA)
        H6 = _frame_hessian(model, data, fid, _LWA)
        # Pinocchio's (6, nv, nv) tensor is column-major in memory: reading its buffer in C
        # order as (nv, nv, 6) and reversing the axes gives H[i, j, k] = ∂J[i, j]/∂q_k (spec §0,
        # checked against finite differences of J in the tests).
        y = _update_frame(model, data, fid).translation
        return y[rows], J6[rows], H6.reshape(self._hshape).T[rows]

    # ------------------------------------------------------------------ batched kinematics
    def _batch_input(self, Q: Any) -> FloatArray:
        if is_finite_float64_rows(Q, self._n):
            return Q
        return as_array(Q, "Q", (None, self._n))

    def kinematics_batch(self, Q: Any) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Batched ``(Y (B, m) [m], J (B, m, n), H (B, m, n, n))`` for configurations ``Q`` (B, n).

        Pure numpy over the batch (loops over the joints, none over configurations), for the
        lock-step manoeuvre simulations and the genetic tuning. Uses the serial-chain closed
        forms: for a revolute joint j, J_j = a_j × (p_e − p_j), for a prismatic one J_j = a_j;
        ∂J_j/∂q_k = a_min(j,k) × J_max(j,k), 0 for a prismatic ``min(j, k)`` (a_j, p_j: world
        axis and origin of joint j, p_e: end effector). Equal to :meth:`kinematics` to
        round-off (tested to 1e-12; cos and sin come from the half-angle tangent, within a few
        1e-16 of numpy's). Every operation is element-wise over the batch, so a row's result
        does not depend on the batch size or on the other rows, bit for bit (tested): results
        are independent of how a batch is chunked. The arrays are fresh and C-contiguous.

        Example
        -------
        >>> import numpy as np
        >>> from overact_pin import Robot
        >>> Y, J, H = Robot.planar_3r().kinematics_batch(np.zeros((4, 3)))
        >>> Y.shape, J.shape, H.shape
        ((4, 2), (4, 2, 3), (4, 2, 3, 3))
        """
        if self._batch_plan is None:
            return self._general_batch(Q)
        Y, J, H = _batch_pass(self._batch_plan, self.rows, self._batch_input(Q), True, True)
        return Y, J, H  # type: ignore[return-value]

    def jacobian_batch(self, Q: Any) -> tuple[FloatArray, FloatArray]:
        """Batched ``(Y (B, m) [m], J (B, m, n))``: :meth:`kinematics_batch` without H.

        The same numbers as :meth:`kinematics_batch` (bit for bit), for Jacobian-only
        allocators.

        Example
        -------
        >>> import numpy as np
        >>> from overact_pin import Robot
        >>> Y, J = Robot.planar_3r().jacobian_batch(np.zeros((4, 3)))
        >>> J.shape
        (4, 2, 3)
        """
        if self._batch_plan is None:
            return self._general_batch(Q)[:2]
        Y, J, _ = _batch_pass(self._batch_plan, self.rows, self._batch_input(Q), True, False)
        return Y, J  # type: ignore[return-value]

    def output_batch(self, Q: Any) -> FloatArray:
        """Batched outputs ``Y (B, m)`` [m] (the ``Y`` of :meth:`kinematics_batch`, bit for bit).

        Example
        -------
        >>> import numpy as np
        >>> from overact_pin import Robot
        >>> (Robot.planar_3r().output_batch(np.zeros((2, 3))).round(12) + 0.0).tolist()
        [[1.2, 0.0], [1.2, 0.0]]
        """
        if self._batch_plan is None:
            return self._general_batch(Q)[0]
        return _batch_pass(self._batch_plan, self.rows, self._batch_input(Q), False, False)[0]

    def _general_batch(self, Q: Any) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Evaluate the output object at the Pinocchio configurations of ``Q`` (B, n)."""
        general = cast(GeneralOutput, self._general)
        return general.kinematics_batch(self.data, self._pin_q_batch(self._batch_input(Q)))

    def manipulability(self, q: Any) -> float:
        """Yoshikawa manipulability √det(J Jᵀ) at ``q``."""
        J = self.jacobian(q)
        return float(np.sqrt(max(np.linalg.det(J @ J.T), 0.0)))
