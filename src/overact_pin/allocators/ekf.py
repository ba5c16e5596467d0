"""The paper's allocator: an extended Kalman filter on (Δq, Δq∘Δq, Δy) (spec §2, paper eqs 7–9).

Why over 500 lines: the parameters (validated, with their tuning genes), the single filter and
the batch belong together; the filter's arithmetic (:mod:`.ekf_filter`) and the covariance
monitor (:mod:`.ekf_monitor`) are already in their own modules.

The filter estimates the joint increment over one sample that realises the commanded output
increment ``w = ẏ_d Ts`` under the second-order kinematics, the constraint ``v2 = v1∘v1`` and
the singularity-escape pseudo-measurement ``v1 = κ 1`` with ``κ = (1 + g det(J Jᵀ))^(−e)``
(g = 1000, e = 5, eq 9), which is ≈ 0 away from singularities and → 1 at one. It returns
``q̇_d = v1 / Ts``.

Layout: this module holds the parameters (:class:`EKFParams`), the single filter (:class:`EKF`)
and the batch (:class:`BatchEKF`). The filter's equations exist once, in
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

import dataclasses
import math
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from .._validation import FloatArray, as_array, positive
from ..exceptions import InvalidInput, SolverError
from ..robot import Robot
from .base import Allocator, AllocatorParams, BatchAllocator, Kinematics
from .ekf_filter import A_BLOCKS, SINGLE, STACK, Structure, ekf_update
from .ekf_monitor import (
    CERTIFY_SHIFT,
    CERTIFY_TRACE_MARGIN,
    StepRecord,
    certify_covariances,
    eig_extremes,
)
from .health import Health
from .tunable import TunableParameter

BoolArray = NDArray[np.bool_]

__all__ = ["A_BLOCKS", "CERTIFY_SHIFT", "CERTIFY_TRACE_MARGIN", "DEFAULT_KAPPA_EXPONENT",
           "DEFAULT_KAPPA_GAIN", "DEFAULT_QD_BLOCKS", "DEFAULT_RD_BLOCKS", "EKF", "BatchEKF",
           "EKFParams", "certify_covariances", "ekf_update"]

# Untuned default covariances, one value per block (spec §2 [resolved]).
DEFAULT_QD_BLOCKS = (1e-4, 1e-6, 1e-6)  # process: v1 = Δq [rad²], v2 = Δq∘Δq [rad⁴], v3 = Δy [m²]
DEFAULT_RD_BLOCKS = (1e-8, 1e-8, 2.5e-3)  # measurement: m1 (m), m2 (n), m3 (n)
# Singularity-escape term κ = (1 + gain·det(J Jᵀ))^(−exponent) (paper eq 9).
DEFAULT_KAPPA_GAIN = 1000.0  # [m⁻⁴ for the planar arm: det(J Jᵀ) has units m^(2m)]
DEFAULT_KAPPA_EXPONENT = 5.0


def _as_diagonal(x: Any, name: str) -> tuple[float, ...] | None:
    """Return a covariance diagonal as a tuple of floats > 0 (``None``: per-robot default)."""
    if x is None:
        return None
    arr = as_array(x, name, (None,))  # 1-D, numeric, finite
    if arr.size == 0:
        raise InvalidInput(f"{name} is empty, expected a covariance diagonal", name=name,
                           value=x)
    bad = np.flatnonzero(arr <= 0)
    if bad.size:
        i = int(bad[0])
        raise InvalidInput(
            f"{name}[{i}] = {float(arr[i])!r}, expected every entry > 0 (a covariance "
            f"diagonal); got {arr.tolist()}", name=name, value=arr)
    return tuple(float(v) for v in arr)


def _blocks(values: Sequence[float], sizes: Sequence[int]) -> tuple[float, ...]:
    """Repeat ``values[i]`` ``sizes[i]`` times (one scalar per block)."""
    return tuple(float(v) for v, k in zip(values, sizes, strict=True) for _ in range(k))


@dataclasses.dataclass(frozen=True)
class EKFParams(AllocatorParams):
    """Parameters of the EKF allocator (spec §2). Frozen and validated.

    The diagonals depend on the robot's sizes; ``None`` means "the spec §2 default for the
    robot the allocator is built for", resolved by :meth:`resolve` (the allocator's ``params``
    are always resolved). Explicit diagonals are checked against the robot's sizes then.

    Parameters
    ----------
    qd
        Diagonal of the process covariance Q (2n+m,), ordered [v1 (n) [rad²], v2 (n) [rad⁴],
        v3 (m) [m²]]; every entry > 0. Default (spec §2): [1e-4, 1e-6, 1e-6] per block.
    rd
        Diagonal of the measurement covariance R (m+2n,), ordered [m1 (m) [m²], m2 (n) [rad⁴],
        m3 (n) [rad²]]; every entry > 0. Default (spec §2): [1e-8, 1e-8, 2.5e-3] per block.
    p0
        Diagonal of the initial covariance P0 (2n+m,); ``None`` (default, spec §2): P0 = Q,
        i.e. ``qd`` — kept ``None`` by :meth:`resolve` so that a variant with another ``qd``
        keeps P0 = Q (see :attr:`p0_diagonal`).
    kappa_gain
        g in κ = (1 + g det(J Jᵀ)/d_ref)^(−e), ≥ 0 (paper eq 9: 1000), with d_ref the robot's
        :attr:`~overact_pin.robot.Robot.kappa_reference` (1 on the planar arm: scale-free
        elsewhere; :mod:`overact_pin.robot.characteristic`). Note that g = 0 makes
        κ ≡ 1 (always pushing); use ``kappa=False`` to remove the term.
    kappa_exponent
        e in κ, > 0 (paper eq 9: 5).
    kappa
        ``False`` replaces κ by 0: the same filter without the singularity-escape term (the
        comparison of spec §2).

    Examples
    --------
    >>> p = EKFParams.tied(1e-4, 1e-6, 1e-6, 1e-8, 1e-8, 2.5e-3, n=3, m=2)
    >>> len(p.qd), len(p.rd)
    (8, 8)
    >>> p == EKFParams.default(3, 2)
    True
    >>> EKFParams().resolve(__import__("overact_pin").Robot.planar_3r()) == p
    True
    """

    qd: tuple[float, ...] | None = None
    rd: tuple[float, ...] | None = None
    p0: tuple[float, ...] | None = None
    kappa_gain: float = DEFAULT_KAPPA_GAIN
    kappa_exponent: float = DEFAULT_KAPPA_EXPONENT
    kappa: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "qd", _as_diagonal(self.qd, "qd"))
        object.__setattr__(self, "rd", _as_diagonal(self.rd, "rd"))
        object.__setattr__(self, "p0", _as_diagonal(self.p0, "p0"))
        object.__setattr__(self, "kappa_gain",
                           positive(self.kappa_gain, "kappa_gain", strict=False))
        object.__setattr__(self, "kappa_exponent",
                           positive(self.kappa_exponent, "kappa_exponent"))
        if not isinstance(self.kappa, (bool, np.bool_)):
            raise InvalidInput(f"kappa = {self.kappa!r}, expected True or False",
                               name="kappa", value=self.kappa)
        object.__setattr__(self, "kappa", bool(self.kappa))

    @classmethod
    def tied(cls, q1: float, q2: float, q3: float, r1: float, r2: float, r3: float, *,
             n: int, m: int, **others: Any) -> EKFParams:
        """One scalar per block (the "tied" parametrisation of spec §2, 6 scalars).

        ``q1, q2, q3`` are the Q entries of v1 (n), v2 (n), v3 (m); ``r1, r2, r3`` the R entries
        of m1 (m), m2 (n), m3 (n). ``others`` are the remaining fields (``kappa=False`` ...).
        """
        blocks = {"q1": q1, "q2": q2, "q3": q3, "r1": r1, "r2": r2, "r3": r3}
        vals = {k: positive(v, k) for k, v in blocks.items()}
        qd = _blocks((vals["q1"], vals["q2"], vals["q3"]), (n, n, m))
        rd = _blocks((vals["r1"], vals["r2"], vals["r3"]), (m, n, n))
        return cls(qd=qd, rd=rd, **others)

    @classmethod
    def default(cls, n: int, m: int, **others: Any) -> EKFParams:
        """Return the untuned default of spec §2 with explicit diagonals (n joints, m outputs)."""
        return cls.tied(*DEFAULT_QD_BLOCKS, *DEFAULT_RD_BLOCKS, n=n, m=m, **others)

    def resolve(self, robot: Robot) -> EKFParams:
        """Return explicit ``qd`` and ``rd`` for ``robot`` (defaults filled in).

        Sizes are checked, also of ``p0``, which stays ``None`` ("P0 = Q") if it was.

        Raises
        ------
        InvalidInput
            A diagonal's length does not match the robot's n and m.
        """
        n, m = robot.n, robot.m
        qd = self.qd or _blocks(DEFAULT_QD_BLOCKS, (n, n, m))
        rd = self.rd or _blocks(DEFAULT_RD_BLOCKS, (m, n, n))
        p0 = self.p0 or qd
        for name, val, what in (("qd", qd, "[v1 (n), v2 (n), v3 (m)]"),
                                ("rd", rd, "[m1 (m), m2 (n), m3 (n)]"),
                                ("p0", p0, "[v1 (n), v2 (n), v3 (m)]")):
            if len(val) != 2 * n + m:
                raise InvalidInput(
                    f"{name} has {len(val)} entries, expected 2n+m = {2 * n + m} ordered {what} "
                    f"for robot {robot.name!r} (n = {n}, m = {m})",
                    name=name, value=len(val))
        return dataclasses.replace(self, qd=qd, rd=rd)

    def tunable(self, robot: Robot, *, form: str = "full") -> tuple[TunableParameter, ...]:
        """Return the EKF tuning's genes: each Qd, Rd entry (block if ``form="tied"``), log.

        ±2 decades around this instance's resolved diagonals (spec §2 defaults), named like
        the genes of :class:`overact_pin.tuning.SearchSpace` (``"Qd_v1[0]"`` or ``"Qd_v1"``),
        whose bounds these are; the tuner keeps using that space for the EKF.
        """
        Tunable = TunableParameter
        r = self.resolve(robot)
        n, m = robot.n, robot.m
        values = (*r.qd, *r.rd)  # type: ignore[misc]
        names = ("Qd_v1", "Qd_v2", "Qd_v3", "Rd_m1", "Rd_m2", "Rd_m3")
        sizes = (n, n, m, m, n, n)
        starts = np.cumsum((0, *sizes[:-1]))
        if form == "tied":
            return tuple(Tunable.decades(b, values[int(s)], doc=f"block {b} of the diagonal")
                         for b, s in zip(names, starts, strict=True))
        if form != "full":
            raise InvalidInput(f"form = {form!r}, expected 'full' or 'tied'", name="form",
                               value=form)
        return tuple(Tunable.decades(f"{b}[{i}]", values[int(s) + i], doc=f"entry of {b}")
                     for b, s, size in zip(names, starts, sizes, strict=True)
                     for i in range(size))

    def covariance_scale(self) -> float:
        """``max(Qd ∪ P0)`` [state units²]: the scale of the monitor's growth bound (spec §2)."""
        diag = [np.max(v) for v in (self.qd, self.p0) if v is not None]
        return float(max(diag)) if diag else math.nan

    @property
    def p0_diagonal(self) -> tuple[float, ...] | None:
        """The diagonal of P0 in use: ``p0``, or ``qd`` when ``p0`` is ``None`` (spec §2)."""
        return self.qd if self.p0 is None else self.p0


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
                                               "_compiled")

    def _setup(self) -> None:
        p = self.params
        self._compiled: tuple[Any, ...] | None = None
        if self.backend == "numba":  # kernels imported (and compiled or loaded) on first use
            compiled = _compiled_single(self.robot, p)
            # only the planar arm's fused step for now: on the Panda the compiled single step
            # drifted 5.8e-5 rad from the batch over one manoeuvre in a fresh process (under
            # investigation), so other robots keep the numpy single step
            self._compiled = compiled if compiled[2] is not None else None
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
        if self._compiled is not None:
            v, P, kap, info = self._step_compiled(q, ydot_d)
        else:  # the filter's one numpy implementation (ekf_filter.ekf_update) on one filter
            _, J, T = self._kin(q)
            v, P, kap, info = ekf_update(self._st, SINGLE, self._v, self._P, J, T,
                                         self._cw * ydot_d, self._work, self._kappa)
        if info is not None:
            raise SolverError(
                f"EKF covariance not positive definite at step {self._k + 1} (LAPACK info: "
                f"S {info[0]}, P⁻ {info[1]}): the filter has diverged",
                step=self._k + 1, info=info)
        qdot = v[:self._st.n] * self._inv_ts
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
        """Run the numba kernel's step (:mod:`overact_pin.kernels.ekf`): ``(v, P, κ, info)``."""
        step, planar, geom, qd, rd, kappa = self._compiled  # type: ignore[misc]
        w = ydot_d * self.ts
        if geom is not None:  # planar arm: closed-form kinematics in the same call
            v, P, kap, ok = planar(q, w, self._v, self._P, qd, rd, kappa, geom)
        else:
            _, J, T = self._kin(q)
            v, P, kap, ok = step(self._v, self._P, J, np.ascontiguousarray(T), w, qd, rd, kappa)
        return v, P, float(kap), (None if ok else (1, 1))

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
    from ..kernels.ekf import ekf_step, ekf_step_planar
    from ..kernels.planar import planar_geometry_or_none

    return (ekf_step, ekf_step_planar, planar_geometry_or_none(robot),
            np.array(p.qd, dtype=float), np.array(p.rd, dtype=float), _kappa_row(p, robot))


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
