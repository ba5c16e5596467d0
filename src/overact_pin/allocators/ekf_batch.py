"""B EKF allocators in lock-step (:class:`BatchEKF`), one :class:`EKFParams` per row.

The same filter as :class:`~overact_pin.allocators.ekf.EKF` (both call
:func:`.ekf_filter.ekf_update`, or the compiled kernels of :mod:`overact_pin.kernels.ekf`), on a
stack of B filters, with the per-row stability monitor of :mod:`.ekf_monitor`.

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot
>>> from overact_pin.allocators import make_allocator
>>> robot = Robot.planar_3r()
>>> batch = make_allocator("ekf", robot).batched(2, eigenvalues_every_step=False)
>>> Q = np.full((2, 3), 0.5)
>>> _ = batch.step(Q, np.tile([0.0, 0.1], (2, 1)), robot.kinematics_batch(Q))
>>> rec = batch.monitor()
>>> sorted(rec), bool(rec["finite"].all() and (rec["p_eig_min"] > 0).all())
(['always_finite', 'finite', 'kappa', 'p_eig_max', 'p_eig_min'], True)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from .._validation import FloatArray
from ..robot import Robot
from .batch import BatchAllocator, Kinematics
from .ekf_filter import STACK, Structure, ekf_update
from .ekf_monitor import certify_covariances, eig_extremes
from .ekf_params import EKFParams
from .health import Health
from .params import AllocatorParams

BoolArray = NDArray[np.bool_]

__all__ = ["BatchEKF"]


class BatchEKF(BatchAllocator):
    """B EKF allocators in lock-step, one :class:`EKFParams` per row (e.g. per individual).

    Same numbers as B single :class:`EKF` (tested to 1e-12). A row whose filter breaks down
    (S not positive definite, non-finite values) returns NaN rates and is flagged by
    :meth:`monitor` instead of failing the batch.

    Parameters
    ----------
    robot, ts
        As for :class:`EKF`.
    params
        One resolved :class:`EKFParams` per row.
    eigenvalues_every_step
        Compute λ_min/λ_max of every row's P at every step (≈ 2.5 µs per row for the planar
        arm) so that :meth:`monitor` reports their worst values since reset; ``False``
        computes them only when :meth:`monitor` is called (last step only).
    """

    _derived: ClassVar[tuple[str, ...]] = ("_work",)

    def __init__(self, robot: Robot, ts: float, params: Sequence[AllocatorParams], *,
                 eigenvalues_every_step: bool = True) -> None:
        super().__init__(robot, ts, params)
        self._st = Structure(robot.n, robot.m)
        self._every = bool(eigenvalues_every_step)
        ps: list[EKFParams] = self.params  # type: ignore[assignment]
        self._qd = np.array([p.qd for p in ps], dtype=float).reshape(self.size, self._st.N)
        self._rd = np.array([p.rd for p in ps], dtype=float).reshape(self.size, self._st.N)
        self._p0 = np.array([p.p0_diagonal for p in ps], dtype=float).reshape(self.size,
                                                                              self._st.N)
        # κ's parameters (B, 1), as ekf_update takes them for a stack
        # the scale-free κ: the effective gain g / d_ref (overact_pin.robot.characteristic)
        self._gain = (np.array([[p.kappa_gain] for p in ps], dtype=float).reshape(self.size, 1)
                      / robot.kappa_reference)
        self._expo = np.array([[p.kappa_exponent] for p in ps],
                              dtype=float).reshape(self.size, 1)
        self._on = np.array([[1.0 if p.kappa else 0.0] for p in ps]).reshape(self.size, 1)
        self._build()

    def _build(self) -> None:
        self._work = self._st.work((self.size,), self._qd, self._rd)

    def _reset(self, Q0: FloatArray) -> None:
        B, N = self.size, self._st.N
        self._v = np.zeros((B, N))
        self._P = self._p0[:, :, None] * np.eye(N)
        self._kap = np.zeros(B)
        self._worst_lo = np.full(B, np.inf)
        self._worst_hi = np.full(B, -np.inf)
        self._always = np.ones(B, dtype=bool)
        self._last: tuple[FloatArray, FloatArray, BoolArray] | None = None

    def step(self, Q: FloatArray, Ydot_d: FloatArray, kin: Kinematics) -> FloatArray:
        """Compute one sample for every row (see :meth:`BatchAllocator.step`)."""
        _, J, T = kin
        if self.backend == "numba":
            from ..kernels.ekf import ekf_batch

            kappa = np.concatenate([self._gain, self._expo, self._on], axis=1)
            v, P, kap, _ = ekf_batch(self._v, self._P, np.ascontiguousarray(J),
                                     np.ascontiguousarray(T), Ydot_d * self.ts, self._qd,
                                     self._rd, kappa)
            return self._after_step(v, P, kap)
        with np.errstate(all="ignore"):  # broken rows become NaN and are flagged
            v, P, kap, _ = ekf_update(self._st, STACK, self._v, self._P, J, T,
                                      0.5 * (Ydot_d * self.ts), self._work,
                                      (self._gain, self._expo, self._on))
        return self._after_step(v, P, kap[:, 0])

    def _after_step(self, v: FloatArray, P: FloatArray, kap: FloatArray) -> FloatArray:
        """Keep the posterior, update the monitor, return the rates (B, n)."""
        self._v, self._P, self._kap = v, P, kap
        self._last = None
        if self._every:
            lo, hi, fin = self._extremes()
            fin = fin & np.isfinite(v).all(axis=1)
            self._worst_lo = np.fmin(self._worst_lo, np.where(fin, lo, -np.inf))
            self._worst_hi = np.fmax(self._worst_hi, np.where(fin, hi, np.inf))
            self._always &= fin
        else:
            self._always &= np.isfinite(v).all(axis=1) & np.isfinite(P).all(axis=(1, 2))
        return v[:, :self._st.n] / self.ts

    def _extremes(self) -> tuple[FloatArray, FloatArray, BoolArray]:
        if self._last is None:
            self._last = eig_extremes(self._P)
        return self._last

    def _keep(self, mask: FloatArray) -> None:
        for name in ("_qd", "_rd", "_p0", "_gain", "_expo", "_on", "_v", "_P", "_kap",
                     "_worst_lo", "_worst_hi", "_always"):
            setattr(self, name, getattr(self, name)[mask])
        if self._last is not None:
            lo, hi, fin = self._last
            self._last = (lo[mask], hi[mask], fin[mask])
        self._build()

    @property
    def state(self) -> FloatArray:
        """Posterior states (B, 2n+m) after the last step (a copy)."""
        return self._v.copy()

    @property
    def covariance(self) -> FloatArray:
        """Posterior covariances (B, 2n+m, 2n+m) after the last step (a copy)."""
        return self._P.copy()

    def monitor(self) -> dict[str, FloatArray]:
        """Per-row stability record.

        Returns
        -------
        dict
            At the last step: ``p_eig_min``, ``p_eig_max`` (B,) (NaN where not finite),
            ``finite`` (B,) bool (state and P finite), ``kappa`` (B,). Over every step since
            reset: ``always_finite`` (B,) bool and, if eigenvalues are computed every step,
            ``worst_p_eig_min`` (B,) (−inf for a row that was ever non-finite) and
            ``worst_p_eig_max`` (B,) (+inf likewise); before any step they are ±inf.
        """
        lo, hi, fin = self._extremes()
        fin = fin & np.isfinite(self._v).all(axis=1)
        out = {"p_eig_min": lo.copy(), "p_eig_max": hi.copy(), "finite": fin,
               "kappa": self._kap.copy(), "always_finite": self._always.copy()}
        if self._every:
            out["worst_p_eig_min"] = self._worst_lo.copy()
            out["worst_p_eig_max"] = self._worst_hi.copy()
        return out

    def health(self, *, bound: FloatArray | None = None,
               cond_limit: float | None = None) -> Health:
        """Return the rows' :class:`Health`; screened when ``bound`` and ``cond_limit`` are given.

        With both given, :meth:`screened_monitor` (eigenvalues only for the rows
        :func:`certify_covariances` does not clear, same verdict); otherwise :meth:`monitor`.
        """
        if bound is None or cond_limit is None:
            return Health.from_record(self.monitor())
        return Health.from_record(self.screened_monitor(bound, cond_limit))

    def screened_monitor(self, bound: FloatArray, cond_limit: float) -> dict[str, FloatArray]:
        """:meth:`monitor` at the last step, with eigenvalues only where a verdict needs them.

        For a caller that needs only the verdict of the eigenvalue rule (λ_min > λ_max /
        ``cond_limit``, λ_max ≤ ``bound``; the tuner's feasibility, spec §2): the rows that
        :func:`certify_covariances` clears get ``certified`` True and NaN eigenvalues; the
        others get their exact ``p_eig_min``/``p_eig_max`` (bit for bit those of
        :meth:`monitor`). With ``eigenvalues_every_step`` the step has computed every row's
        eigenvalues already: they are returned and no row is marked certified.

        Parameters
        ----------
        bound
            Upper bound on λ_max(P) per row (B,).
        cond_limit
            Largest accepted condition number of P.

        Returns
        -------
        dict
            ``p_eig_min``, ``p_eig_max`` (B,) (NaN where certified or not finite),
            ``finite`` (B,) bool (state and P finite), ``certified`` (B,) bool, ``kappa`` (B,)
            and ``always_finite`` (B,) bool.
        """
        if self._last is not None or self._every:
            certified = np.zeros(self.size, dtype=bool)
            lo, hi, fin = self._extremes()
            lo, hi = lo.copy(), hi.copy()
        else:
            certified = certify_covariances(self._P, bound, cond_limit)
            rest = ~certified
            if rest.all():
                lo, hi, fin = eig_extremes(self._P)
            else:
                lo, hi = np.full(self.size, np.nan), np.full(self.size, np.nan)
                fin = certified.copy()  # certified rows are finite
                if rest.any():
                    lo[rest], hi[rest], fin[rest] = eig_extremes(self._P[rest])
        fin = fin & np.isfinite(self._v).all(axis=1)
        return {"p_eig_min": lo, "p_eig_max": hi, "finite": fin, "certified": certified,
                "kappa": self._kap.copy(), "always_finite": self._always.copy()}
