"""The closed loop's plant on the numpy backend: rigid-body dynamics under the low-level loop.

:class:`RigidBody` is the ODE right-hand side (Pinocchio's RNEA of the controller's model and
ABA of the true robot), :func:`integrate` one sampling interval of it with the package's
Dormand–Prince integrator or a ``solve_ivp`` method.

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot
>>> plant = RigidBody(Robot.planar_3r(), None, 100.0)          # no model: free motion
>>> x, nfev = integrate(plant, np.r_[0.0, 0.0, 0.0, 1.0, 0.0, 0.0], 0.0, 0.01, "RK45",
...                     1e-10, 1e-12)
>>> bool(x[0] > 0.0), nfev > 0
(True, True)
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from .._validation import FloatArray
from ..dopri import dopri5
from ..exceptions import OveractError, SolverError
from ..robot import Robot


class RigidBody:
    """ODE right-hand side ``ẋ = (q̇, q̈)`` of the true dynamics under the low-level controller.

    ``robot`` is the truth, ``model`` the controller's model (``None``: no torque).

    ``model=None`` applies no torque (free motion, used to test the integration). The held
    inputs ``qdot_d`` and the held measurement noise are set before each interval.
    """

    def __init__(self, robot: Robot, model: Robot | None, kw: float) -> None:
        self.n = robot.n
        self.kw = kw
        # the integrator's own arrays: Pinocchio directly (the robot's checked methods cost
        # more than the dynamics themselves at this size)
        self._forward = robot.unchecked_dynamics()[1]
        self._inverse = None if model is None else model.unchecked_dynamics()[0]
        self._zero = np.zeros(robot.n)
        self.qdot_d = np.zeros(robot.n)
        self.noise: tuple[FloatArray, FloatArray] | None = None  # held (n_q, n_q̇)

    def torque(self, q: FloatArray, v: FloatArray) -> FloatArray:
        """Low-level torque τ = k_w M̂(q_m)(q̇_d − q̇_m) + Ĉ(q_m, q̇_m) (n,) [N m]."""
        if self._inverse is None:
            return self._zero
        if self.noise is not None:
            q = q + self.noise[0]
            v = v + self.noise[1]
        return self._inverse(q, v, self.kw * (self.qdot_d - v))

    def __call__(self, t: float, x: FloatArray) -> FloatArray:
        """Return ẋ = (q̇, q̈) (2n,) at x = (q, q̇) (2n,) (time-invariant over an interval)."""
        n = self.n
        q, v = x[:n], x[n:]
        if self._inverse is None or self.noise is not None:
            tau = self.torque(q, v)
        else:  # the hot path, inlined
            tau = self._inverse(q, v, self.kw * (self.qdot_d - v))
        return np.concatenate((v, self._forward(q, v, tau)))


def finite(rhs: Callable[[float, FloatArray], FloatArray]
            ) -> Callable[[float, FloatArray], FloatArray]:
    """Wrap ``rhs`` to raise :class:`SolverError` on a non-finite derivative.

    The dynamics are called without input checks; an overflowing state would otherwise make
    the step-size control shrink the step forever instead of failing.
    """
    def checked(t: float, x: FloatArray) -> FloatArray:
        dx = rhs(t, x)
        if not math.isfinite(float(dx.sum())):
            raise SolverError(f"the integration diverged at t = {t:.9g} s (non-finite "
                              "derivative)", t=t)
        return dx

    return checked


def integrate(rhs: Callable[[float, FloatArray], FloatArray], x: FloatArray, t0: float,
               t1: float, method: str, rtol: float, atol: float) -> tuple[FloatArray, int]:
    """Integrate ``rhs`` from ``(t0, x)`` to ``t1``; return ``(x1, nfev)``.

    ``method`` is ``"RK45"``/``"dopri5"`` (:func:`~overact_pin.dopri.dopri5`), or a
    ``solve_ivp`` method, optionally prefixed ``"solve_ivp:"``. The first step tried is the
    whole interval (the step-size control shortens it as needed), which saves the initial-step
    estimate on every interval. A non-finite derivative raises :class:`SolverError`
    ("diverged") at once.
    """
    try:
        if method in ("RK45", "dopri5"):
            return dopri5(rhs, x, t0, t1, rtol=rtol, atol=atol)
        sol = solve_ivp(finite(rhs), (t0, t1), x, method=method.removeprefix("solve_ivp:"),
                        rtol=rtol, atol=atol, first_step=t1 - t0)
    except OveractError as e:
        if isinstance(e, SolverError):
            raise
        # the robot rejected a diverged (non-finite) state
        raise SolverError(f"the {method} integration diverged in [{t0:.6g}, {t1:.6g}] s: {e}",
                          t=t0, method=method) from e
    if sol.status != 0:
        raise SolverError(
            f"scipy solve_ivp ({method.removeprefix('solve_ivp:')}) failed in "
            f"[{t0:.6g}, {t1:.6g}] s: {sol.message}",
            t=t0, method=method, message_scipy=sol.message,
        )
    return sol.y[:, -1], int(sol.nfev)


__all__ = ["RigidBody", "finite", "integrate"]
