"""Plain coordinates ``q`` (one per actuated joint) and Pinocchio's configuration vector.

A continuous joint's plain angle becomes Pinocchio's ``(cos, sin)`` pair; every other joint's
coordinate is copied. :class:`_Coordinates` is the base of :class:`~overact_pin.robot.Robot`
holding these conversions and the one fast input check of its hot paths.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import FloatArray, as_vector, is_finite_float64

_plain = is_finite_float64  # the package's one fast input check (_validation)


class _Coordinates:
    """Conversions of :class:`~overact_pin.robot.Robot` (its constructor sets the attributes)."""

    model: pin.Model
    _identity_q: bool
    _n: int
    _shape: tuple[int, ...]
    _cont: np.ndarray
    _cont_iq: np.ndarray
    _other: np.ndarray
    _other_iq: np.ndarray

    def _pin_q(self, q: FloatArray) -> FloatArray:
        """Plain coordinates (n,) -> Pinocchio configuration (nq,)."""
        if self._identity_q:
            return q
        qp = np.empty(self.model.nq)
        qp[self._other_iq] = q[self._other]
        angle = q[self._cont]
        qp[self._cont_iq] = np.cos(angle)
        qp[self._cont_iq + 1] = np.sin(angle)
        return qp

    def _pin_q_batch(self, Q: FloatArray) -> FloatArray:
        """Plain coordinates (B, n) -> Pinocchio configurations (B, nq)."""
        if self._identity_q:
            return Q
        QP = np.empty((Q.shape[0], self.model.nq))
        QP[:, self._other_iq] = Q[:, self._other]
        angle = Q[:, self._cont]
        QP[:, self._cont_iq] = np.cos(angle)
        QP[:, self._cont_iq + 1] = np.sin(angle)
        return QP

    def pin_configuration(self, q: Any) -> FloatArray:
        """Pinocchio configuration vector (nq,) for the plain coordinates ``q`` (n,)."""
        return np.array(self._pin_q(self._q(q)))

    def _vec(self, x: Any, name: str) -> FloatArray:
        """``x`` as a finite float64 vector (n,): a sub-microsecond check for a clean ndarray.

        The sum of a float vector is finite iff every entry is (NaN and ±inf propagate; an
        overflow of finite entries only sends the vector to the full check, which passes it).
        """
        if _plain(x, self._shape):
            return x
        return as_vector(x, name, self._n)

    def _q(self, q: Any) -> FloatArray:
        return self._vec(q, "q")

    def _v(self, v: Any, name: str = "v") -> FloatArray:
        return self._vec(v, name)

