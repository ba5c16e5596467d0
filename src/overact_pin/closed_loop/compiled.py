"""The closed loop's plant on the numba backend: a planar arm's compiled dynamics and loop.

Under ``backend="numba"``, ``dynamics="rigid"`` on a planar arm (revolute z joints, output
``"xy"``: :func:`overact_pin.kernels.planar.planar_geometry`) with the package's Dormand–Prince
integrator (``"RK45"``/``"dopri5"``) runs on kernels instead of Pinocchio's RNEA/ABA:

- with the compiled EKF (``make_allocator("ekf", robot, backend="numba")``) the whole run is
  one kernel call (:func:`overact_pin.kernels.closed_loop.planar_ekf_loop`); the allocator
  continues from the kernel's last posterior (its :meth:`~overact_pin.allocators.EKF.monitor`
  covers every step) as if it had been stepped;
- with any other allocator the Python loop stays and each interval is one kernel call
  (:func:`overact_pin.kernels.dopri5.dopri5_planar_interval`).

The planar dynamics are the closed forms of :mod:`overact_pin.kernels.planar_dynamics`, checked
against Pinocchio when the tables are built (:func:`~overact_pin.kernels.planar_dynamics.
planar_inertia`); they differ from Pinocchio's ABA by round-off only, and the run from the numpy
backend's by that round-off carried along the loop (tested).

Example
-------
>>> from overact_pin import Robot
>>> robot = Robot.planar_3r()
>>> compiled_plant(robot, robot, 100.0, rtol=1e-4, atol=1e-7) is not None
True
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import FloatArray
from ..dopri import TABLEAU_A, TABLEAU_B, TABLEAU_C, TABLEAU_E
from ..exceptions import RobotModelError, SolverError
from ..robot import Robot
from .outer import OuterLoop


class CompiledPlant:
    """The rigid planar arm under the low-level loop, on kernels (built by :func:`compiled_plant`).

    Parameters
    ----------
    geometry, inertia_true, inertia_model, gravity
        The kernels' tables of the robot and of the controller's model
        (:mod:`overact_pin.kernels.planar`, :mod:`overact_pin.kernels.planar_dynamics`).
    kw, rtol, atol
        Low-level gain [rad/s] and the integration tolerances.
    """

    def __init__(self, geometry: FloatArray, inertia_true: FloatArray,
                 inertia_model: FloatArray, gravity: FloatArray, kw: float, *, rtol: float,
                 atol: float) -> None:
        from ..kernels.dopri5 import dopri5_planar_interval
        from ..kernels.planar_dynamics import low_level_torque

        self.geometry, self.gravity = geometry, gravity
        self.inertia_true, self.inertia_model = inertia_true, inertia_model
        self.kw, self.rtol, self.atol = float(kw), float(rtol), float(atol)
        self._interval = dopri5_planar_interval
        self._torque = low_level_torque
        self._work = np.empty((12, geometry.shape[0] - 1))

    def torque(self, q: FloatArray, v: FloatArray, qdot_d: FloatArray, noise_q: FloatArray,
               noise_v: FloatArray) -> FloatArray:
        """Low-level torque τ = RNEA_model(q_m, q̇_m, k_w (q̇_d − q̇_m)) (n,) [N m]."""
        tau = np.empty(q.shape[0])
        self._torque(q, v, qdot_d, noise_q, noise_v, self.kw, self.geometry,
                     self.inertia_model, self.gravity, self._work, tau)
        return tau

    def interval(self, q: FloatArray, v: FloatArray, t0: float, t1: float, qdot_d: FloatArray,
                 noise_q: FloatArray, noise_v: FloatArray,
                 noisy: bool) -> tuple[FloatArray, int]:
        """Integrate one sampling interval from ``(q, q̇)``: ``(x1 (2n,), nfev)``.

        Raises
        ------
        SolverError
            The step size fell below the spacing of the floats or the state diverged.
        """
        x, nfev, ok = self._interval(np.concatenate((q, v)), t0, t1, self.rtol, self.atol,
                                     TABLEAU_A, TABLEAU_B, TABLEAU_C, TABLEAU_E, qdot_d,
                                     noise_q, noise_v, noisy, self.kw, self.geometry,
                                     self.inertia_true, self.inertia_model, self.gravity)
        if not ok:
            raise SolverError(f"the compiled RK45 integration diverged or stalled in "
                              f"[{t0:.6g}, {t1:.6g}] s (a non-finite state or a step below the "
                              "spacing of the floats)", t=t0, method="RK45")
        return x, int(nfev)

    @staticmethod
    def fuses(alloc: Any) -> bool:
        """Whether the whole loop runs in one kernel with ``alloc`` (the compiled planar EKF)."""
        state = getattr(alloc, "compiled_planar_state", None)
        return callable(state) and state() is not None

    def run_loop(self, alloc: Any, q0: FloatArray, ts: float, Yd: FloatArray, Vd: FloatArray,
                 outer: OuterLoop | None, feedforward: bool, noise_q: FloatArray,
                 noise_v: FloatArray, noisy: bool, delay_steps: int, q_lim: FloatArray,
                 v_lim: FloatArray, limited: bool, Q: FloatArray, V: FloatArray,
                 U: FloatArray, QD: FloatArray, TAU: FloatArray) -> int:
        """Run the K = ``len(U)`` samples with the EKF ``alloc`` (reset); return the nfev.

        Fills ``Q``, ``V`` (K + 1, n), ``U`` (K, m), ``QD``, ``TAU`` (K, n) and continues the
        allocator from the last step (:meth:`~overact_pin.allocators.EKF.continue_from`).

        Raises
        ------
        SolverError
            As the numpy loop: the EKF diverged, returned non-finite rates, or the integration
            failed (at the same sample).
        """
        from ..kernels.closed_loop import EKF_BROKEN, EKF_NOT_FINITE, OK, planar_ekf_loop

        v0, P0, qd, rd, kappa, geom = alloc.compiled_planar_state()
        K, m = U.shape
        N = v0.shape[0]
        if outer is None:
            A, B, C, D = np.zeros((0, 0)), np.zeros((0, m)), np.zeros((m, 0)), np.zeros((m, m))
        else:
            A, B, C, D = outer.A, outer.B, outer.C, outer.D
        PH, KAP = np.empty((K, N, N)), np.empty(K)
        A, B, C, D = (np.ascontiguousarray(M) for M in (A, B, C, D))
        done, status, nfev, v, P = planar_ekf_loop(
            q0, ts, Yd, Vd, outer is not None, bool(feedforward), A, B, C, D,
            np.ascontiguousarray(noise_q), np.ascontiguousarray(noise_v), bool(noisy),
            int(delay_steps), np.ascontiguousarray(q_lim, dtype=np.float64),
            np.ascontiguousarray(v_lim, dtype=np.float64), bool(limited), self.kw, geom,
            self.inertia_true, self.inertia_model, self.gravity, self.rtol, self.atol,
            TABLEAU_A, TABLEAU_B, TABLEAU_C, TABLEAU_E, v0, P0, qd, rd, kappa, Q, V, U, QD,
            TAU, PH, KAP)
        steps = done + (1 if status == EKF_NOT_FINITE else 0)
        alloc.continue_from(v, P, covariances=PH[:steps], kappas=KAP[:steps])
        if status == OK:
            return int(nfev)
        t0 = done * ts
        if status == EKF_BROKEN:
            raise SolverError(f"EKF covariance not positive definite at step {done + 1} (the "
                              "compiled filter's Cholesky factorisation failed): the filter has "
                              "diverged", step=done + 1, info=(1, 1))
        if status == EKF_NOT_FINITE:
            raise SolverError(f"EKF produced non-finite joint rates at step {done + 1}: "
                              f"{QD[done]!r}", step=done + 1, value=QD[done])
        raise SolverError(f"the compiled RK45 integration diverged or stalled in [{t0:.6g}, "
                          f"{t0 + ts:.6g}] s (a non-finite state or a step below the spacing "
                          "of the floats)", t=t0, method="RK45")


def compiled_plant(robot: Robot, model: Robot, kw: float, *, rtol: float,
                   atol: float) -> CompiledPlant | None:
    """Return the compiled plant of a planar arm, ``None`` for any other robot.

    ``model`` is the low-level controller's model (the robot itself, or an inertia-scaled copy).
    """
    from ..kernels.planar import planar_geometry_or_none
    from ..kernels.planar_dynamics import planar_gravity, planar_inertia

    geom = planar_geometry_or_none(robot)
    if geom is None:
        return None
    try:
        tables = planar_inertia(robot, geometry=geom), planar_inertia(model, geometry=geom)
    except RobotModelError:  # planar kinematics, but links that do not move in the plane only
        return None
    return CompiledPlant(geom, tables[0], tables[1], planar_gravity(robot), kw, rtol=rtol,
                         atol=atol)


__all__ = ["CompiledPlant", "compiled_plant"]
