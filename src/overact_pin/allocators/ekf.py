"""The paper's allocator: an extended Kalman filter on (Δq, Δq∘Δq, Δy) (spec §2, paper eqs 7–9).

The filter estimates the joint increment over one sample that realises the commanded output
increment ``w = ẏ_d Ts`` under the second-order kinematics, the constraint ``v2 = v1∘v1`` and
the singularity-escape pseudo-measurement ``v1 = κ 1`` with ``κ = (1 + g det(J Jᵀ))^(−e)``
(g = 1000, e = 5, eq 9), which is ≈ 0 away from singularities and → 1 at one. It returns
``q̇_d = v1 / Ts``.

Layout: this module holds the single filter (:class:`EKF`); the parameters (:class:`EKFParams`)
are in :mod:`.ekf_params` and the batch (:class:`BatchEKF`) in :mod:`.ekf_batch`, both
importable from here. The filter's equations exist once, in
:func:`.ekf_filter.ekf_update`, which both call (one filter, or a stack of B filters); the
covariance monitor (per-step record, certification) lives in :mod:`.ekf_monitor`. Both are
tested against a dense re-implementation of spec §2 (to 1e-12).

The per-step monitor (λ_min, λ_max of P) keeps each step's P and computes the eigenvalues in
one vectorised call when :meth:`EKF.monitor` is asked (≈ 3 µs per recorded step for the
planar arm), not inside the step.

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot
>>> from overact_pin.allocators import make_allocator
>>> robot = Robot.planar_3r()
>>> ekf = make_allocator("ekf", robot)
>>> ekf.reset(np.zeros(3))                      # exactly stretched: a singularity
>>> q = np.zeros(3)
>>> for _ in range(100):                        # 1 s of an inward command
...     q = q + ekf.ts * ekf.step(q, np.array([-1.0, 0.0]))
>>> bool(robot.output(q)[0] < 0.5)              # escaped (the pseudo-inverse stays at 1.2 m)
True
>>> rec = ekf.monitor()
>>> bool(rec["finite"].all() and (rec["p_eig_min"] > 0).all())
True
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np

from .._validation import FloatArray
from ..exceptions import SolverError
from ..robot import Robot
from .base import Allocator
from .ekf_batch import BatchEKF
from .ekf_filter import A_BLOCKS, SINGLE, Structure, ekf_update
from .ekf_monitor import CERTIFY_SHIFT, CERTIFY_TRACE_MARGIN, StepRecord, certify_covariances
from .ekf_params import (
    DEFAULT_KAPPA_EXPONENT,
    DEFAULT_KAPPA_GAIN,
    DEFAULT_QD_BLOCKS,
    DEFAULT_RD_BLOCKS,
    EKFParams,
)
from .params import AllocatorParams

__all__ = ["A_BLOCKS", "CERTIFY_SHIFT", "CERTIFY_TRACE_MARGIN", "DEFAULT_KAPPA_EXPONENT",
           "DEFAULT_KAPPA_GAIN", "DEFAULT_QD_BLOCKS", "DEFAULT_RD_BLOCKS", "EKF", "BatchEKF",
           "EKFParams", "certify_covariances", "ekf_update"]

class EKF(Allocator):
    """The paper's EKF allocator (spec §2) for one simulation.

    Parameters
    ----------
    robot
        Any robot with m ≤ n.
    ts
        Sampling period [s] (default 0.01 s).
    params
        :class:`EKFParams` (default: spec §2's untuned values, κ gain 1000, exponent 5).
    **overrides
        Fields of :class:`EKFParams` (``kappa=False``, ``qd=...``).

    Attributes
    ----------
    state
        Posterior v = (Δq [rad], Δq∘Δq [rad²], Δy [m]) (2n+m,), read-only copy.
    covariance
        Posterior covariance P (2n+m, 2n+m), read-only copy.

    Raises
    ------
    SolverError
        From :meth:`step`, if the filter diverges (S not positive definite, non-finite rates).

    Examples
    --------
    >>> import numpy as np
    >>> from overact_pin import Robot
    >>> robot = Robot.planar_3r()
    >>> ekf = EKF(robot, kappa=False)
    >>> ekf.reset(np.zeros(3))
    >>> ekf.step(np.zeros(3), np.array([-1.0, 0.0]))   # stuck at the singularity without κ
    array([0., 0., 0.])
    """

    name: ClassVar[str] = "ekf"
    Params: ClassVar[type[AllocatorParams]] = EKFParams
    params: EKFParams

    _derived: ClassVar[tuple[str, ...]] = ("_st", "_work", "_kappa", "_cw", "_inv_ts", "_kin",
                                               "_compiled", "_fused", "_buf")

    def _setup(self) -> None:
        p = self.params
        self._compiled: tuple[Any, ...] | None = None
        self._fused: tuple[Any, FloatArray] | None = None
        self._buf: FloatArray | None = None  # (2, N, N) buffer holding the fused step's v, P
        if self.backend == "numba":  # kernels imported (and compiled or loaded) on first use
            # every robot (the Panda's 5.8e-5 rad drift of 808f418 was the κ gain g instead
            # of g / d_ref in the compiled single step, fixed in 4365d61)
            self._compiled = _compiled_single(self.robot, p)
            _, fused, geom, qd, rd, kappa = self._compiled
            if geom is not None:  # planar arm: kinematics and step in one call
                from ..kernels.ekf import planar_step_context

                self._fused = (fused, planar_step_context(qd, rd, kappa, self.ts, geom))
        self._st = st = Structure(self.n, self.m)
        self._work = st.work((), np.array(p.qd, dtype=float), np.array(p.rd, dtype=float))
        # the scale-free κ: the effective gain g / d_ref (overact_pin.robot.characteristic)
        self._kappa = (p.kappa_gain / self.robot.kappa_reference, p.kappa_exponent,
                       1.0 if p.kappa else 0.0)
        self._cw, self._inv_ts = 0.5 * self.ts, 1.0 / self.ts  # B w = [0; 0; ½ Ts ẏ_d]
        self._kin = self.robot.kinematics

    def _reset(self, q0: FloatArray) -> None:
        self._v = np.zeros(self._st.N)
        self._P: FloatArray = np.diag(np.array(self.params.p0_diagonal, dtype=float))
        self._k = 0
        self._record = StepRecord()

    def _step(self, q: FloatArray, ydot_d: FloatArray) -> FloatArray:
        if self._fused is not None:
            return self._step_fused(q, ydot_d)
        if self._compiled is not None:
            v, P, kap, info = self._step_compiled(q, ydot_d)
        else:  # the filter's one numpy implementation (ekf_filter.ekf_update) on one filter
            _, J, T = self._kin(q)
            v, P, kap, info = ekf_update(self._st, SINGLE, self._v, self._P, J, T,
                                         self._cw * ydot_d, self._work, self._kappa)
        return self._commit(v, P, kap, info, v[:self._st.n] * self._inv_ts)

    def _step_fused(self, q: FloatArray, ydot_d: FloatArray) -> FloatArray:
        """Run the planar arm's compiled step (:func:`.kernels.ekf.ekf_step_planar_into`).

        Its posterior lives in a (2, N, N) buffer (:attr:`_buf`; v and P are views of it),
        rebuilt when the state came from elsewhere (reset, :meth:`continue_from`, unpickling).
        """
        kernel, ctx = self._fused  # type: ignore[misc]
        buf = self._buf
        if buf is None or self._P.base is not buf:
            buf = np.empty((2, self._st.N, self._st.N))
            buf[0, 0] = self._v
            buf[1] = self._P
        out = np.empty_like(buf)
        ok = kernel(q, ydot_d, buf, out, ctx)
        qdot = self._commit(out[0, 0], out[1], float(out[0, 2, 0]), None if ok else (1, 1),
                            out[0, 1, :self._st.n])
        self._buf = out
        return qdot

    def _commit(self, v: FloatArray, P: FloatArray, kap: Any, info: Any,
                qdot: FloatArray) -> FloatArray:
        """Check a step's outcome, record it, make (v, P) the state; return q̇_d."""
        if info is not None:
            raise SolverError(
                f"EKF covariance not positive definite at step {self._k + 1} (LAPACK info: "
                f"S {info[0]}, P⁻ {info[1]}): the filter has diverged",
                step=self._k + 1, info=info)
        self._k += 1
        rec = self._record
        rec.P.append(P)
        rec.kappa.append(kap)
        if len(rec.P) >= rec.FLUSH:
            rec.flush()
        if not math.isfinite(sum(qdot.tolist())):
            raise SolverError(f"EKF produced non-finite joint rates at step {self._k}: {qdot!r}",
                              step=self._k, value=qdot)
        self._v, self._P = v, P
        return qdot

    def _step_compiled(self, q: FloatArray, ydot_d: FloatArray) -> tuple[Any, Any, Any, Any]:
        """Run the numba kernel's step (:mod:`overact_pin.kernels.ekf`): ``(v, P, κ, info)``.

        Robots other than planar arms (Pinocchio's kinematics, then the compiled step).
        """
        step, _, _, qd, rd, kappa = self._compiled  # type: ignore[misc]
        _, J, T = self._kin(q)
        v, P, kap, ok = step(self._v, self._P, J, np.ascontiguousarray(T), ydot_d * self.ts, qd,
                             rd, kappa)
        return v, P, float(kap), (None if ok else (1, 1))

    def compiled_planar_state(self) -> tuple[FloatArray, ...] | None:
        """``(v, P, qd, rd, kappa, geometry)`` of the compiled planar filter, else ``None``.

        For a kernel that runs whole simulations with this filter's step (the closed loop,
        :mod:`overact_pin.kernels.closed_loop`), which hands its result back through
        :meth:`continue_from`. ``None`` unless the backend is numba and the robot a planar arm.
        """
        if self._compiled is None or self._compiled[2] is None:
            return None
        _, _, geom, qd, rd, kappa = self._compiled
        return self._v, self._P, qd, rd, kappa, geom

    def continue_from(self, v: FloatArray, P: FloatArray, *, covariances: FloatArray,
                      kappas: FloatArray) -> None:
        """Continue after K steps that a kernel ran with this filter's step.

        ``v`` (N,), ``P`` (N, N): the last posterior; ``covariances`` (K, N, N) and ``kappas``
        (K,): each step's posterior covariance and κ (for :meth:`monitor`). The filter is then
        as if :meth:`step` had been called K times.
        """
        rec = self._record
        for start in range(0, len(kappas), rec.FLUSH):  # as many steps as a flush keeps
            rec.P.extend(covariances[start:start + rec.FLUSH])
            rec.kappa.extend(np.asarray(kappas[start:start + rec.FLUSH], dtype=float).tolist())
            if len(rec.P) >= rec.FLUSH:
                rec.flush()
        self._k += len(kappas)
        self._v, self._P = np.asarray(v, dtype=float), np.asarray(P, dtype=float)

    @property
    def state(self) -> FloatArray:
        """Posterior state v = (v1 (n), v2 (n), v3 (m)) after the last step (a copy)."""
        out = self._v.copy()
        out.flags.writeable = False
        return out

    @property
    def covariance(self) -> FloatArray:
        """Posterior covariance P (2n+m, 2n+m) after the last step (a copy)."""
        out = self._P.copy()
        out.flags.writeable = False
        return out

    def monitor(self) -> dict[str, FloatArray]:
        """Stability record over the steps since reset (spec §2, Song & Grizzle check).

        Returns
        -------
        dict
            ``p_eig_min``, ``p_eig_max`` (K,): extreme eigenvalues of the posterior P at each
            step; ``finite`` (K,) bool: P finite; ``kappa`` (K,): the κ of eq 9 at each step
            (0 when disabled).
        """
        return self._record.result()

    batch_options: ClassVar[tuple[str, ...]] = ("eigenvalues_every_step",)

    def _make_batch(self, params: list[AllocatorParams], **options: Any) -> BatchEKF:
        return BatchEKF(self.robot, self.ts, params, **options)


def _kappa_row(p: EKFParams, robot: Robot) -> FloatArray:
    """``(g / d_ref, e, on)`` (3,) of the compiled kernels (the scale-free κ's gain)."""
    return np.array([p.kappa_gain / robot.kappa_reference, p.kappa_exponent,
                     1.0 if p.kappa else 0.0])


def _compiled_single(robot: Robot, p: EKFParams) -> tuple[Any, ...]:
    """Return the compiled step functions and arrays of one filter (imports the kernels)."""
    from ..kernels.ekf import ekf_step, ekf_step_planar_into
    from ..kernels.planar import planar_geometry_or_none

    return (ekf_step, ekf_step_planar_into, planar_geometry_or_none(robot),
            np.array(p.qd, dtype=float), np.array(p.rd, dtype=float), _kappa_row(p, robot))
