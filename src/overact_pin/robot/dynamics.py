"""The rigid-body dynamics of a :class:`~overact_pin.robot.Robot`: M, C, g, ABA, RNEA.

:class:`_Dynamics` is a base of :class:`~overact_pin.robot.Robot` (the constructor sets the
model, its data and the crba probe); every call goes to Pinocchio.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import FloatArray, as_vector
from ..exceptions import RobotModelError
from .coordinates import _Coordinates, _plain

# Hot-path aliases (a module-global lookup is cheaper than two attribute lookups).
_crba = pin.crba
_nle = pin.nonLinearEffects
_aba = pin.aba
_rnea = pin.rnea


class _Dynamics(_Coordinates):
    """Dynamics methods of :class:`~overact_pin.robot.Robot`."""

    data: pin.Data
    _crba_full: bool
    _tril: tuple[Any, Any]

    # Each method checks its clean float64 inputs inline (one finiteness test on the sum of
    # all of them); anything else goes through _vec, which names the offending argument.
    def _state(self, q: Any, v: Any) -> tuple[FloatArray, FloatArray]:
        q, v = self._vec(q, "q"), self._vec(v, "v")
        return (q if self._identity_q else self._pin_q(q)), v

    def mass_matrix(self, q: Any) -> FloatArray:
        """Joint-space mass matrix M(q) (n, n) [kg m²], symmetric positive definite.

        Example
        -------
        >>> import numpy as np
        >>> from overact_pin import Robot
        >>> float(Robot.planar_3r().mass_matrix(np.zeros(3))[0, 0].round(12))  # 3 kg, 1.2 m
        1.44
        """
        if not _plain(q, self._shape):
            q = as_vector(q, "q", self._n)
        if not self._identity_q:
            q = self._pin_q(q)
        M = _crba(self.model, self.data, q)
        if not self._crba_full:  # an older binding: only the upper triangle is filled
            M[self._tril] = M.T[self._tril]
        return M

    def nonlinear_effects(self, q: Any, v: Any) -> FloatArray:
        """Coriolis, centrifugal and gravity torques C(q, v) v + g(q) (n,) [N m]."""
        shape = self._shape
        if self._identity_q and _plain(q, shape) and _plain(v, shape):
            return _nle(self.model, self.data, q, v)
        return _nle(self.model, self.data, *self._state(q, v))

    def coriolis_matrix(self, q: Any, v: Any) -> FloatArray:
        """Coriolis matrix C(q, v) (n, n) [N m s] with Ṁ − 2C skew-symmetric."""
        return pin.computeCoriolisMatrix(self.model, self.data, *self._state(q, v))

    def gravity(self, q: Any) -> FloatArray:
        """Generalised gravity torques g(q) (n,) [N m] (zero for the horizontal planar arm)."""
        return pin.computeGeneralizedGravity(self.model, self.data,
                                             self._pin_q(self._vec(q, "q")))

    def _plain_triple(self, q: Any, v: Any, w: Any) -> bool:
        """Tell whether ``q, v, w`` can go straight to Pinocchio: finite float64 (n,) arrays."""
        shape = self._shape
        return (self._identity_q and _plain(q, shape) and _plain(v, shape)
                and _plain(w, shape))

    def check_mass_matrix(self, q: Any) -> FloatArray:
        """Return M(q) (n, n) [kg m²] after checking that it is positive definite.

        Raises
        ------
        RobotModelError
            M(q) is not positive definite (e.g. a joint that moves only massless bodies):
            the message gives its smallest eigenvalue.

        Example
        -------
        >>> import numpy as np
        >>> from overact_pin import Robot
        >>> Robot.planar_3r().check_mass_matrix(np.zeros(3)).shape
        (3, 3)
        """
        M = self.mass_matrix(q)
        try:
            if not np.isfinite(M).all():
                raise np.linalg.LinAlgError("non-finite entries")
            np.linalg.cholesky(M)
        except np.linalg.LinAlgError as e:
            eig = np.linalg.eigvalsh(M) if np.isfinite(M).all() else np.array([np.nan])
            raise RobotModelError(
                f"the mass matrix M(q) of robot {getattr(self, 'name', '?')!r} is not positive "
                f"definite at q = {np.asarray(q, dtype=float).tolist()} (smallest eigenvalue "
                f"{float(eig.min()):.6g} kg m²): a joint moves no mass or inertia, or a mass "
                "is not physical", eigenvalues=eig) from e
        return M

    def forward_dynamics(self, q: Any, v: Any, tau: Any) -> FloatArray:
        """Joint accelerations q̈ = M⁻¹(τ − C v − g) (n,) [rad/s²] (Pinocchio's ABA).

        Raises
        ------
        RobotModelError
            The accelerations are not finite because M(q) is not positive definite.
        """
        if self._plain_triple(q, v, tau):
            a = _aba(self.model, self.data, q, v, tau)
        else:
            qp, v = self._state(q, v)
            a = _aba(self.model, self.data, qp, v, self._vec(tau, "tau"))
        if not np.isfinite(a @ a):  # the failure path only: say why
            self.check_mass_matrix(q)
        return a

    def inverse_dynamics(self, q: Any, v: Any, a: Any) -> FloatArray:
        """Joint torques τ = M a + C v + g (n,) [N m] (Pinocchio's RNEA)."""
        if self._plain_triple(q, v, a):
            return _rnea(self.model, self.data, q, v, a)
        qp, v = self._state(q, v)
        return _rnea(self.model, self.data, qp, v, self._vec(a, "a"))

    def unchecked_dynamics(
        self,
    ) -> tuple[Callable[[FloatArray, FloatArray, FloatArray], FloatArray],
               Callable[[FloatArray, FloatArray, FloatArray], FloatArray]]:
        """Return ``(inverse_dynamics, forward_dynamics)`` without input checks.

        For ODE right-hand sides, called thousands of times per simulation with arrays the
        integrator made (float64, shape (n,), finite unless the integration diverged): the
        calls go straight to Pinocchio's RNEA and ABA. The caller guarantees the inputs; a
        non-finite state gives non-finite outputs instead of an error. Robots with continuous
        joints get the checked methods (their configuration needs converting).

        Example
        -------
        >>> import numpy as np
        >>> from overact_pin import Robot
        >>> rnea, aba = Robot.planar_3r().unchecked_dynamics()
        >>> q, v, a = np.zeros(3), np.ones(3), np.ones(3)
        >>> bool(np.allclose(aba(q, v, rnea(q, v, a)), a))
        True
        """
        if not self._identity_q:
            return self.inverse_dynamics, self.forward_dynamics
        model, data = self.model, self.data

        def inverse(q: FloatArray, v: FloatArray, a: FloatArray) -> FloatArray:
            return _rnea(model, data, q, v, a)

        def forward(q: FloatArray, v: FloatArray, tau: FloatArray) -> FloatArray:
            return _aba(model, data, q, v, tau)

        return inverse, forward
