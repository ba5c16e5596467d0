"""The paper's allocator: an extended Kalman filter on (Δq, Δq∘Δq, Δy) (spec §2, paper eqs 7–9).

The filter estimates the joint increment over one sample that realises the commanded output
increment ``w = ẏ_d Ts`` under the second-order kinematics, the constraint ``v2 = v1∘v1`` and
the singularity-escape pseudo-measurement ``v1 = κ 1`` with ``κ = (1 + g det(J Jᵀ))^(−e)``
(g = 1000, e = 5, eq 9), which is ≈ 0 away from singularities and → 1 at one. It returns
``q̇_d = v1 / Ts``.

Implementation notes (the numbers are spec §2's, the arrangement exploits its structure):

- A and Q are diagonal: ``P⁻ = (a aᵀ)∘P + diag(Qd)`` and ``v⁻ = a∘v + B w``.
- C is written into a preallocated array whose constant identity blocks are set once.
- ``h(v⁻) = C v⁻ + [0; v1⁻∘v1⁻; 0]``, so the innovation costs one product with C.
- ``Kᵀ`` solves ``S Kᵀ = C P⁻`` (S symmetric positive definite; never inverted): a Cholesky
  solve (LAPACK ``dposv``) for one filter, an LU solve (``numpy.linalg.solve``) over a batch.
- The Joseph form ``(I − K C) P⁻ (I − K C)ᵀ + K R Kᵀ`` (valid for any gain) is evaluated in
  factored form: with the Cholesky factor P⁻ = F Fᵀ it equals X Xᵀ for
  X = [(I − K C) F, K R^½], which numpy computes with a symmetric rank-k product, so P is
  exactly symmetric and positive semi-definite by construction.
- :func:`ekf_update` works on arrays with leading batch dimensions: it is the implementation of
  :class:`BatchEKF` (B filters, one set of parameters per row). :meth:`EKF._step` performs the
  same operations for one filter with the fewest numpy calls (the hot path); the two are tested
  against each other and against a dense re-implementation of spec §2 (to 1e-12).
- The per-step monitor (λ_min, λ_max of P) keeps each step's P and computes the eigenvalues in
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
from typing import Any, ClassVar, NamedTuple, cast

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import lapack

from .._validation import FloatArray, as_array, positive
from ..exceptions import InvalidInput, SolverError
from ..robot import Robot
from .base import (
    Allocator,
    AllocatorParams,
    BatchAllocator,
    Kinematics,
    det_rows,
    det_small,
)
from .health import Health
from .linalg import cholesky_flags
from .tunable import TunableParameter

BoolArray = NDArray[np.bool_]

# Untuned default covariances, one value per block (spec §2 [resolved]).
DEFAULT_QD_BLOCKS = (1e-4, 1e-6, 1e-6)  # process: v1 = Δq [rad²], v2 = Δq∘Δq [rad⁴], v3 = Δy [m²]
DEFAULT_RD_BLOCKS = (1e-8, 1e-8, 2.5e-3)  # measurement: m1 (m), m2 (n), m3 (n)
# Singularity-escape term κ = (1 + gain·det(J Jᵀ))^(−exponent) (paper eq 9).
DEFAULT_KAPPA_GAIN = 1000.0  # [m⁻⁴ for the planar arm: det(J Jᵀ) has units m^(2m)]
DEFAULT_KAPPA_EXPONENT = 5.0
# Diagonal of the state transition A = blockdiag(2/3 I_n, 4/9 I_n, 1/2 I_m) (spec §2, eq 7).
A_BLOCKS = (2.0 / 3.0, 4.0 / 9.0, 0.5)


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
        g in κ = (1 + g det(J Jᵀ))^(−e) [m^(−2m)], ≥ 0 (paper eq 9: 1000). Note that g = 0 makes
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


class _Structure:
    """Constant arrays of the filter for n joints, m outputs (shared by single and batch)."""

    def __init__(self, n: int, m: int) -> None:
        self.n, self.m, self.N = n, m, 2 * n + m
        self.a = np.repeat(A_BLOCKS, [n, n, m])  # (N,) diagonal of A
        self.aa = np.outer(self.a, self.a)  # (N, N): A P Aᵀ = (a aᵀ)∘P
        self.eye = np.eye(self.N)

    def new_c(self, lead: tuple[int, ...]) -> tuple[FloatArray, FloatArray, FloatArray,
                                                    FloatArray]:
        """Return a preallocated C (lead + (N, N)) and views of its variable blocks.

        The identity blocks are set; the views are −J (m, n), −½H (m, n) and the diagonal of
        −2 diag(v1⁻) (n,).
        """
        n, m, N = self.n, self.m, self.N
        C = np.zeros((*lead, N, N))
        C[..., :m, 2 * n:] = np.eye(m)  # m1 row: + I_m on v3
        C[..., m:m + n, n:2 * n] = np.eye(n)  # m2 row: + I_n on v2
        C[..., m + n:, :n] = np.eye(n)  # m3 row: + I_n on v1
        diag = np.einsum("...ii->...i", C[..., m:m + n, :n])  # writable view
        return C, C[..., :m, :n], C[..., :m, n:2 * n], diag


def _solve_batch(S: FloatArray, U: FloatArray) -> FloatArray:
    """Solve S X = U for a stack of symmetric positive definite S (LU, ``numpy.linalg.solve``).

    Rows that cannot be solved come back NaN (flagged by the monitor) instead of failing the
    batch.
    """
    try:
        return cast(FloatArray, np.linalg.solve(S, U))
    except np.linalg.LinAlgError:
        X = np.full_like(U, np.nan)
        for b in range(S.shape[0]):
            try:
                X[b] = np.linalg.solve(S[b], U[b])
            except np.linalg.LinAlgError:
                continue
        return X


def _cholesky_batch(P: FloatArray) -> FloatArray:
    """Lower Cholesky factors of a stack of matrices; NaN where not positive definite."""
    try:
        return cast(FloatArray, np.linalg.cholesky(P))
    except np.linalg.LinAlgError:
        F = np.full_like(P, np.nan)
        for b in range(P.shape[0]):
            try:
                F[b] = np.linalg.cholesky(P[b])
            except np.linalg.LinAlgError:
                continue
        return F


def _swap(X: FloatArray) -> FloatArray:
    return np.swapaxes(X, -1, -2)


def ekf_update(
    st: _Structure,
    v: FloatArray,
    P: FloatArray,
    J: FloatArray,
    T: FloatArray,
    w: FloatArray,
    Qm: FloatArray,
    Rm: FloatArray,
    sqrt_rd: FloatArray,
    kappa: tuple[Any, Any, Any],
    cbuf: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
    X: FloatArray,
) -> tuple[FloatArray, FloatArray, Any]:
    """One EKF step of spec §2 on arrays with leading batch dimensions ``...`` (here (B,)).

    The batched filter's implementation, and the readable statement of the single filter's
    hot path (:meth:`EKF._step` performs the same operations; tested against each other).

    Parameters
    ----------
    st
        The filter's constant structure (n, m, A).
    v, P
        Posterior state (..., N) and covariance (..., N, N) of the previous step.
    J, T
        Jacobian (..., m, n) and Hessian (..., m, n, n) at the measured configuration.
    w
        Reference increment ẏ_d Ts (..., m) [m].
    Qm, Rm, sqrt_rd
        diag(Qd) (..., N, N), diag(Rd) (..., N, N) and √Rd (..., N).
    kappa
        ``(gain, exponent, on)``, scalars or (...,) arrays; ``on`` is 1.0 or 0.0.
    cbuf
        Preallocated C and its variable-block views (:meth:`_Structure.new_c`).
    X
        Preallocated (..., N, 2N) work array of the factored Joseph form.

    Returns
    -------
    v, P, kappa
        Posterior state, covariance and the κ value(s) of this step.
    """
    n, m, N = st.n, st.m, st.N
    C, C_J, C_H, C_diag = cbuf
    # prediction: A diagonal, B w enters the v3 block
    vm = st.a * v
    vm[..., 2 * n:] += 0.5 * w
    Pm = st.aa * P + Qm
    v1 = vm[..., :n]
    Hd = np.diagonal(T, axis1=-2, axis2=-1)  # (..., m, n): column i = T[:, i, i]
    # κ = (1 + g det(J Jᵀ))^(−e) (eq 9); times 0 when disabled
    gain, expo, on = kappa
    kap = on * (1.0 + gain * det_small(J @ _swap(J))) ** (-expo)
    # C = [[-J, -H/2, I], [-2 diag(v1), I, 0], [I, 0, 0]]
    np.negative(J, out=C_J)
    np.multiply(Hd, -0.5, out=C_H)
    np.multiply(v1, -2.0, out=C_diag)
    # innovation e = z − h(v⁻), h = C v⁻ + [0; v1∘v1; 0], z = [½ Σ_j v1_j H'_j v1; 0; κ 1]
    v1sq = v1 * v1
    quad = ((T @ v1[..., None, :, None])[..., 0] @ v1[..., :, None])[..., 0]  # v1ᵀ T_i v1
    e = -(C @ vm[..., :, None])[..., 0]
    e[..., :m] += 0.5 * (quad - (Hd @ v1sq[..., :, None])[..., 0])  # cross terms j ≠ k only
    e[..., m:m + n] -= v1sq
    e[..., m + n:] += np.asarray(kap)[..., None]
    # gain: S Kᵀ = C P⁻ with S = C P⁻ Cᵀ + R
    U = C @ Pm
    S = U @ _swap(C) + Rm
    Kt = _solve_batch(S, U)  # (..., N, N) = Kᵀ
    K = _swap(Kt)
    v_new = vm + (e[..., None, :] @ Kt)[..., 0, :]
    # Joseph form (I − K C) P⁻ (I − K C)ᵀ + K R Kᵀ = X Xᵀ, X = [(I − K C) F, K R^½], P⁻ = F Fᵀ
    X[..., :N] = (st.eye - K @ C) @ _cholesky_batch(Pm)
    X[..., N:] = K * sqrt_rd[..., None, :]
    P_new = X @ _swap(X)
    return v_new, P_new, kap


class _StepRecord:
    """Per-step monitor of one filter.

    The step only keeps a reference to its (fresh, never mutated) posterior P and κ; the
    eigenvalues are computed in one vectorised call when :meth:`result` is asked for, or every
    :attr:`FLUSH` steps to bound the memory (long simulations then pay ~2.5 µs per step for
    them in the step itself).
    """

    FLUSH = 4096

    def __init__(self) -> None:
        self.P: list[FloatArray] = []
        self.kappa: list[float] = []
        self._done: list[tuple[FloatArray, FloatArray, BoolArray, FloatArray]] = []

    def flush(self) -> None:
        if self.P:
            lo, hi, fin = _eig_extremes(np.stack(self.P))
            self._done.append((lo, hi, fin, np.array(self.kappa, dtype=float)))
            self.P.clear()
            self.kappa.clear()

    def result(self) -> dict[str, FloatArray]:
        self.flush()
        if not self._done:
            return {"p_eig_min": np.empty(0), "p_eig_max": np.empty(0),
                    "finite": np.empty(0, dtype=bool), "kappa": np.empty(0)}
        lo, hi, fin, kap = (np.concatenate(x) for x in zip(*self._done, strict=True))
        self._done = [(lo, hi, fin, kap)]
        return {"p_eig_min": lo.copy(), "p_eig_max": hi.copy(), "finite": fin.copy(),
                "kappa": kap.copy()}


def _eig_extremes(P: FloatArray) -> tuple[FloatArray, FloatArray, BoolArray]:
    """λ_min, λ_max (B,) of symmetric (B, N, N) and the finiteness (B,); NaN where not finite."""
    finite: BoolArray = np.asarray(np.isfinite(P).all(axis=(-2, -1)))
    lo: FloatArray = np.full(P.shape[0], np.nan)
    hi: FloatArray = np.full(P.shape[0], np.nan)
    if finite.any():
        eig = np.linalg.eigvalsh(P[finite])
        lo[finite] = eig[:, 0]
        hi[finite] = eig[:, -1]
    return lo, hi, finite


#: Shift of the certification test relative to ``trace(P) / cond_limit``
#: (:func:`certify_covariances`): 4 leaves a margin of 3·10⁻¹² trace(P) at the default
#: condition limit 10¹², ~75 times the worst-case round-off of the Cholesky factorisation and
#: of the eigenvalue solver (≲ 4·10⁻¹⁴ trace(P) for N ≤ 17, the Panda's N).
CERTIFY_SHIFT = 4.0
#: Relative margin of the trace test against the growth bound (covers the round-off of the
#: computed trace and eigenvalues, ≲ N·10⁻¹⁶).
CERTIFY_TRACE_MARGIN = 1e-6
# The certification is trusted only when its shift stays ≥ 10⁻¹² trace(P) (a larger condition
# limit certifies nothing) and trace(P) is far from underflow.
_CERTIFY_MIN_SHIFT = 1e-12
_CERTIFY_MIN_TRACE = 1e-200


def certify_covariances(P: FloatArray, bound: FloatArray, cond_limit: float) -> BoolArray:
    """Rows of P that certainly pass the stability monitor's eigenvalue rule (a sufficient test).

    The rule (``open_loop``, spec §2) computes ``lo, hi`` = λ_min, λ_max of each P with
    ``numpy.linalg.eigvalsh`` and accepts ``lo > hi / cond_limit``, ``0 < hi ≤ bound``, both
    finite. This test clears a row without eigenvalues when P is finite and

    - the Cholesky factorisation of ``P − s I`` succeeds, ``s = CERTIFY_SHIFT · trace(P) /
      cond_limit``: then λ_min(P) ≥ s − ε₁ ≥ 10 λ_max(P) / cond_limit − ε₁, and
    - ``trace(P) (1 + CERTIFY_TRACE_MARGIN) ≤ bound``: then λ_max(P) ≤ trace(P) ≤ bound
      (P is positive definite),

    where the round-off ε₁ of the factorisation and that of the computed eigenvalues are
    ≲ 10⁻¹³ trace(P) (backward stability of Cholesky and of the symmetric eigensolver), far
    inside the margins: a cleared row gets the same verdict as from its eigenvalues. A row
    that is not cleared is undecided (it may still pass): evaluate the rule on it.

    The factorisation runs on the whole batch at once
    (:func:`~overact_pin.allocators.linalg.cholesky_flags`).
    Like ``eigvalsh``, it reads only the lower triangle of P.

    Parameters
    ----------
    P
        Symmetric matrices (B, N, N).
    bound
        Upper bound on λ_max per row (B,) (NaN: the row is not cleared).
    cond_limit
        Largest accepted condition number λ_max/λ_min, > 0.

    Returns
    -------
    numpy.ndarray
        (B,) bool: True where the row certainly passes.

    Examples
    --------
    >>> import numpy as np
    >>> P = np.stack([np.diag([1.0, 2.0]), np.diag([1.0, 1e-13]), np.diag([1.0, 2e3])])
    >>> certify_covariances(P, np.full(3, 1e3), 1e12).tolist()
    [True, False, False]
    """
    B = P.shape[0]
    out = np.zeros(B, dtype=bool)
    rel = CERTIFY_SHIFT / cond_limit
    if not rel >= _CERTIFY_MIN_SHIFT or B == 0:
        return out
    with np.errstate(all="ignore"):
        tr = np.einsum("bii->b", P)
        cand = (np.isfinite(P).all(axis=(-2, -1)) & (tr > _CERTIFY_MIN_TRACE)
                & (tr * (1.0 + CERTIFY_TRACE_MARGIN) <= bound))
        if not cand.any():
            return out
        every = bool(cand.all())
        M = P.copy() if every else P[cand]
        np.einsum("bii->bi", M)[...] -= (rel * tr if every else rel * tr[cand])[:, None]
        out[cand] = cholesky_flags(M)
    return out


class _HotPath(NamedTuple):
    """Constants, buffers and views of the single filter's step (a tuple: unpacks at C speed).

    Names and order are those :meth:`EKF._step` unpacks; built once by :meth:`EKF._setup`.
    """

    n: int
    a: FloatArray  # (N,) diagonal of A
    aa: FloatArray  # (N, N) a aᵀ
    Qm: FloatArray  # (N, N) diag(Qd)
    Rm: FloatArray  # (N, N) diag(Rd)
    sqrt_rd: FloatArray  # (N,) √Rd
    vm: FloatArray  # (N,) prior state buffer
    vm3: FloatArray  # view: its v3 block (m,)
    cw: float  # ½ Ts: B w = [0; 0; ½ Ts ẏ_d]
    inv_ts: float  # 1 / Ts
    gain: float  # κ gain g
    expo: float  # κ exponent e
    on: float  # 1.0 with κ, 0.0 without
    C: FloatArray  # (N, N) preallocated C
    Ct: FloatArray  # view Cᵀ
    C_J: FloatArray  # view: −J block (m, n)
    C_H: FloatArray  # view: −½H block (m, n)
    C_diag: FloatArray  # view: diagonal of −2 diag(v1⁻) (n,)
    zbuf: FloatArray  # (N,) z − [0; v1∘v1; 0]
    z1: FloatArray  # its m1 block view (m,)
    z2: FloatArray  # m2 block (n,)
    z3: FloatArray  # m3 block (n,)
    eye: FloatArray  # (N, N) identity
    X: FloatArray  # (N, 2N) factored Joseph form
    X_L: FloatArray  # view X[:, :N]
    X_K: FloatArray  # view X[:, N:]
    Xt: FloatArray  # view Xᵀ
    kinematics: Any  # the robot's bound kinematics method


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

    _derived: ClassVar[tuple[str, ...]] = ("_st", "_hot")

    def _setup(self) -> None:
        p = self.params
        st = self._st = _Structure(self.n, self.m)
        n, m, N = st.n, st.m, st.N
        C, C_J, C_H, C_diag = st.new_c(())
        # Joseph form in factored form: with P⁻ = F Fᵀ (Cholesky),
        # (I − K C) P⁻ (I − K C)ᵀ + K R Kᵀ = X Xᵀ, X = [(I − K C) F, K R^½] (N, 2N).
        X = np.zeros((N, 2 * N))
        zbuf = np.zeros(N)  # z − [0; v1∘v1; 0]
        vm = np.zeros(N)  # prior state (rewritten every step)
        qd, rd = np.array(p.qd, dtype=float), np.array(p.rd, dtype=float)  # resolved: sized
        self._hot = _HotPath(
            n, st.a, st.aa, np.diag(qd), np.diag(rd), np.sqrt(rd), vm, vm[2 * n:],
            0.5 * self.ts, 1.0 / self.ts, p.kappa_gain, p.kappa_exponent,
            1.0 if p.kappa else 0.0, C, C.T, C_J, C_H, C_diag, zbuf, zbuf[:m], zbuf[m:m + n],
            zbuf[m + n:], st.eye, X, X[:, :N], X[:, N:], X.T, self.robot.kinematics,
        )

    def _reset(self, q0: FloatArray) -> None:
        self._v = np.zeros(self._st.N)
        self._P: FloatArray = np.diag(np.array(self.params.p0_diagonal, dtype=float))
        self._k = 0
        self._record = _StepRecord()

    def _step(self, q: FloatArray, ydot_d: FloatArray) -> FloatArray:
        # The single-filter hot path: the same equations as ekf_update (spec §2), arranged for
        # the fewest numpy calls on small arrays (tested against ekf_update and against a dense
        # re-implementation to 1e-12).
        (n, a, aa, Qm, Rm, sqrt_rd, vm, vm3, cw, inv_ts, gain, expo, on, C, Ct, C_J, C_H, C_diag,
         zbuf, z1, z2, z3, eye, X, X_L, X_K, Xt, kinematics) = self._hot
        # local names: fewer lookups; np.dot has less call overhead than @ on small 2-D arrays
        dot, multiply, negative, subtract = np.dot, np.multiply, np.negative, np.subtract
        _, J, T = kinematics(q)
        # prediction (A, Q diagonal; B w = [0; 0; ½ Ts ẏ_d])
        multiply(a, self._v, out=vm)
        vm3 += cw * ydot_d
        Pm = aa * self._P
        Pm += Qm
        v1 = vm[:n]
        Hd = T.diagonal(0, 1, 2)  # (m, n): column i = T[:, i, i]
        # κ (eq 9)
        kap = on * (1.0 + gain * det_rows(dot(J, J.T).tolist())) ** (-expo)
        # C
        negative(J, out=C_J)
        multiply(Hd, -0.5, out=C_H)
        multiply(v1, -2.0, out=C_diag)
        # innovation e = z − h(v⁻) = [½ Σ_j v1_j H'_j v1; −v1∘v1; κ 1] − C v⁻
        v1sq = v1 * v1
        subtract(dot(dot(T, v1), v1), dot(Hd, v1sq), out=z1)
        z1 *= 0.5
        negative(v1sq, out=z2)
        z3.fill(kap)
        e = zbuf - dot(C, vm)
        # gain Kᵀ = S⁻¹ C P⁻ (Cholesky)
        U = dot(C, Pm)
        S = dot(U, Ct)
        S += Rm
        _, Kt, info = lapack.dposv(S, U)
        F, info_f = lapack.dpotrf(Pm, 1)  # lower
        if info or info_f:
            raise SolverError(
                f"EKF covariance not positive definite at step {self._k + 1} (LAPACK info: "
                f"S {info}, P⁻ {info_f}): the filter has diverged",
                step=self._k + 1, info=(info, info_f))
        v = vm + dot(e, Kt)
        # Joseph form X Xᵀ (exactly symmetric: numpy computes X Xᵀ with syrk)
        K = Kt.T
        L = dot(K, C)
        subtract(eye, L, out=L)
        np.matmul(L, F, out=X_L)
        multiply(K, sqrt_rd, out=X_K)
        P = dot(X, Xt)
        qdot = v[:n] * inv_ts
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

    _derived: ClassVar[tuple[str, ...]] = ("_Qm", "_Rm", "_sqrt_rd", "_c", "_X")

    def __init__(self, robot: Robot, ts: float, params: Sequence[AllocatorParams], *,
                 eigenvalues_every_step: bool = True) -> None:
        super().__init__(robot, ts, params)
        self._st = _Structure(robot.n, robot.m)
        self._every = bool(eigenvalues_every_step)
        ps: list[EKFParams] = self.params  # type: ignore[assignment]
        self._qd = np.array([p.qd for p in ps], dtype=float).reshape(self.size, self._st.N)
        self._rd = np.array([p.rd for p in ps], dtype=float).reshape(self.size, self._st.N)
        self._p0 = np.array([p.p0_diagonal for p in ps], dtype=float).reshape(self.size,
                                                                              self._st.N)
        self._gain = np.array([p.kappa_gain for p in ps], dtype=float)
        self._expo = np.array([p.kappa_exponent for p in ps], dtype=float)
        self._on = np.array([1.0 if p.kappa else 0.0 for p in ps])
        self._build()

    def _build(self) -> None:
        B, N = self.size, self._st.N
        eye = np.eye(N)
        self._Qm = self._qd[:, :, None] * eye
        self._Rm = self._rd[:, :, None] * eye
        self._sqrt_rd = np.sqrt(self._rd)
        self._c = self._st.new_c((B,))
        self._X = np.zeros((B, N, 2 * N))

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
        with np.errstate(all="ignore"):  # broken rows become NaN and are flagged
            v, P, kap = ekf_update(self._st, self._v, self._P, J, T, Ydot_d * self.ts,
                                   self._Qm, self._Rm, self._sqrt_rd,
                                   (self._gain, self._expo, self._on), self._c, self._X)
        self._v, self._P, self._kap = v, P, np.asarray(kap)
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
            self._last = _eig_extremes(self._P)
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
                lo, hi, fin = _eig_extremes(self._P)
            else:
                lo, hi = np.full(self.size, np.nan), np.full(self.size, np.nan)
                fin = certified.copy()  # certified rows are finite
                if rest.any():
                    lo[rest], hi[rest], fin[rest] = _eig_extremes(self._P[rest])
        fin = fin & np.isfinite(self._v).all(axis=1)
        return {"p_eig_min": lo, "p_eig_max": hi, "finite": fin, "certified": certified,
                "kappa": self._kap.copy(), "always_finite": self._always.copy()}
