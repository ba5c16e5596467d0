"""Joint-rate-limited allocator (actuator saturation) as a small quadratic program.

    min_q̇ ‖J q̇ − ẏ_d‖² + ρ ‖q̇‖²   s.t.  q̇_lo(q) ≤ q̇ ≤ q̇_hi(q)

with the box of the joint limits: ``|q̇| ≤ q̇_max`` (the rate limits) and, over one Ts, the
position limits ``(lower − q)/Ts ≤ q̇ ≤ (upper − q)/Ts``
(:func:`overact_pin.robot.limits.rate_bounds`); ``P = JᵀJ + ρ I``, ``c = −Jᵀ ẏ_d``
(positive definite for ρ > 0, so the problem always
has a unique solution, also at singularities). When the limits are inactive it equals the
damped least squares ``Jᵀ(J Jᵀ + ρ I)⁻¹ ẏ_d``; when ẏ_d is out of reach it returns the closest
achievable output rate with the saturated joints at their limits (graceful degradation). It is
solved with qpsolvers' DAQP backend (optional extra: ``pip install overact_pin[qp]``); the
solution is clipped to the box to remove the solver's round-off outside it.

The batch (:class:`BatchQP`, what the tuning and the open-loop suite run) solves all its rows
at once with this package's batched active-set box-QP solver (:mod:`.box_qp`, ``solver="box"``,
the default), which states the QP's optimality conditions exactly (the bounds it holds are met
exactly, the free gradient vanishes to round-off); ``solver="daqp"`` is the reference beside
it, one DAQP call per row (the single step's solver). The two agree to DAQP's tolerance
(within 1e-7 rad/s in the tests, rows with active bounds included). A row the box solver
cannot prove optimal within its iteration limit (a safeguard: not seen in the tests) or whose
problem is not finite is solved by DAQP.

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot
>>> from overact_pin.allocators import make_allocator
>>> robot = Robot.planar_3r()                       # velocity limits 10 rad/s
>>> qp = make_allocator("qp", robot, qdot_max=(1.0, 1.0, 1.0))
>>> q0 = np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3])
>>> qdot = qp.step(q0, np.array([5.0, 0.0]))        # far beyond reach: saturates
>>> bool(np.all(np.abs(qdot) <= 1.0))
True
"""

from __future__ import annotations

import dataclasses
import importlib.util
from typing import Any, ClassVar, Literal

import numpy as np

from .._validation import FloatArray, positive
from ..exceptions import InvalidInput, SolverError, UnknownName
from ..robot import Robot
from ..robot.limits import rate_bounds
from .base import DEFAULT_TS, Allocator, AllocatorParams, BatchAllocator, Kinematics
from .box_qp import solve_box_qp
from .tunable import TunableParameter

INSTALL_HINT = "pip install overact_pin[qp]"
#: Solvers of :class:`BatchQP`: this package's batched box-QP solver, or DAQP row by row.
BATCH_SOLVERS = ("box", "daqp")
# Not in the paper: ρ [m²/rad²] = λ² of the "dls" default (λ = 0.01 m).
DEFAULT_QP_DAMPING = 1e-4


def qp_available() -> bool:
    """Whether the optional QP dependencies (qpsolvers and daqp) are importable."""
    return all(importlib.util.find_spec(mod) is not None for mod in ("qpsolvers", "daqp"))


def _require_qp() -> Any:
    missing = [mod for mod in ("qpsolvers", "daqp") if importlib.util.find_spec(mod) is None]
    if missing:
        raise SolverError(
            f"the 'qp' allocator needs {' and '.join(missing)}, which "
            f"{'is' if len(missing) == 1 else 'are'} not installed: {INSTALL_HINT}",
            missing=missing)
    import qpsolvers

    return qpsolvers


@dataclasses.dataclass(frozen=True)
class QPParams(AllocatorParams):
    """Parameters of the rate-limited QP allocator.

    Parameters
    ----------
    damping
        ρ > 0 [m²/rad²], weight of ‖q̇‖² (default 1e-4 = the ``"dls"`` λ²).
    qdot_max
        Joint rate limits (n,) [rad/s] (> 0, ``inf`` allowed); ``None`` = the robot's
        :attr:`~overact_pin.robot.Robot.velocity_limits` (resolved at construction). The
        robot's position limits always bound the rates too, over one Ts.
    """

    damping: float = DEFAULT_QP_DAMPING
    qdot_max: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "damping", positive(self.damping, "damping"))
        if self.qdot_max is not None:
            try:
                arr = np.ravel(np.asarray(self.qdot_max, dtype=float))
            except (TypeError, ValueError) as e:
                raise InvalidInput(f"qdot_max = {self.qdot_max!r} is not numeric",
                                   name="qdot_max", value=self.qdot_max) from e
            bad = np.flatnonzero(~(arr > 0))  # NaN or <= 0
            if bad.size:
                i = int(bad[0])
                raise InvalidInput(f"qdot_max[{i}] = {float(arr[i])!r}, expected every entry > 0 "
                                   f"(inf allowed); got {arr.tolist()}", name="qdot_max",
                                   value=arr)
            object.__setattr__(self, "qdot_max", tuple(float(x) for x in arr))

    def tunable(self, robot: Robot) -> tuple[TunableParameter, ...]:
        """Return the damping ρ (log, ±2 decades around this instance's, default 1e-4).

        The rate limits are fixed: the robot's (or this instance's explicit ones).

        Example
        -------
        >>> from overact_pin import Robot
        >>> [(p.name, p.gene_bounds) for p in QPParams().tunable(Robot.planar_3r())]
        [('damping', (-6.0, -2.0))]
        """
        return (TunableParameter.decades("damping", self.damping, unit="m²/rad²",
                                         doc="weight of the joint rates"),)

    def resolve(self, robot: Robot) -> QPParams:
        """Explicit limits for ``robot`` (sizes checked)."""
        qmax = tuple(float(x) for x in robot.velocity_limits) if self.qdot_max is None \
            else self.qdot_max
        if len(qmax) != robot.n:
            raise InvalidInput(f"qdot_max has {len(qmax)} entries, expected n = {robot.n} for "
                               f"robot {robot.name!r}", name="qdot_max", value=len(qmax))
        return dataclasses.replace(self, qdot_max=qmax)


def qp_rates(qpsolvers: Any, J: FloatArray, ydot: FloatArray, damping: float,
             lower: FloatArray, upper: FloatArray) -> FloatArray:
    """Solve the rate-limited least squares for one J (m, n), ẏ (m,) → q̇ (n,) in the box."""
    n = J.shape[1]
    P = J.T @ J + damping * np.eye(n)
    c = -(J.T @ ydot)
    try:
        x = qpsolvers.solve_qp(P, c, lb=lower, ub=upper, solver="daqp")
    except Exception as e:  # noqa: BLE001 - backend errors of any type
        raise SolverError(f"qpsolvers/daqp failed on the rate-limited QP: {e}") from e
    if x is None or not np.all(np.isfinite(x)):
        raise SolverError(f"qpsolvers/daqp found no solution of the rate-limited QP "
                          f"(ẏ_d = {ydot!r}, q̇ in [{lower!r}, {upper!r}])", value=ydot)
    return np.minimum(np.maximum(x, lower), upper)


def qp_rates_batch(J: FloatArray, ydot: FloatArray, damping: FloatArray, lower: FloatArray,
                   upper: FloatArray) -> tuple[FloatArray, np.ndarray]:
    """Solve the rate-limited least squares of B rows at once with :func:`.solve_box_qp`.

    Parameters
    ----------
    J
        (B, m, n) Jacobians.
    ydot
        (B, m) commanded output rates.
    damping
        (B,) ρ > 0 [m²/rad²].
    lower, upper
        (B, n) the rate boxes [rad/s].

    Returns
    -------
    tuple
        ``(qdot (B, n), converged (B,) bool)``; ``qdot`` lies in the box exactly, a row with
        ``converged`` False was not proven optimal (the caller solves it otherwise).

    Example
    -------
    >>> import numpy as np
    >>> J = np.array([[[1.0, 1.0]]])                  # one output, two joints
    >>> qdot, ok = qp_rates_batch(J, np.array([[3.0]]), np.array([1e-6]),
    ...                           np.full((1, 2), -1.0), np.full((1, 2), 1.0))
    >>> qdot.tolist(), ok.tolist()                    # both joints at their limit
    ([[1.0, 1.0]], [True])
    """
    n = J.shape[-1]
    P = np.einsum("bki,bkj->bij", J, J) + damping[:, None, None] * np.eye(n)  # (B, n, n)
    c = -np.einsum("bki,bk->bi", J, ydot)  # (B, n)
    res = solve_box_qp(P, c, lower, upper)
    return res.x, res.converged


class QPAllocator(Allocator):
    """Rate-limited damped least squares, one QP per step (qpsolvers + DAQP).

    Parameters
    ----------
    robot, ts
        The robot (m ≤ n) and sampling period [s].
    params
        :class:`QPParams` (``damping``, ``qdot_max``).

    Raises
    ------
    SolverError
        qpsolvers or daqp is not installed (the message says ``pip install overact_pin[qp]``),
        or the solver fails.

    Examples
    --------
    >>> import numpy as np
    >>> from overact_pin import Robot
    >>> robot = Robot.planar_3r()
    >>> q = np.array([0.3, 0.5, 0.7])
    >>> qdot = QPAllocator(robot).step(q, np.array([0.1, 0.0]))
    >>> bool(np.linalg.norm(robot.jacobian(q) @ qdot - [0.1, 0.0]) < 1e-3)
    True
    """

    name: ClassVar[str] = "qp"
    Params: ClassVar[type[AllocatorParams]] = QPParams
    params: QPParams

    def __init__(self, robot: Robot, ts: float = DEFAULT_TS,
                 params: AllocatorParams | None = None, **overrides: Any) -> None:
        _require_qp()  # fail before validating anything else
        super().__init__(robot, ts, params, **overrides)

    _derived: ClassVar[tuple[str, ...]] = ("_qpsolvers", "_jac", "_qmax", "_qlim")

    def _setup(self) -> None:
        self._qpsolvers = _require_qp()
        self._jac = self.robot.jacobian
        self._qmax = np.array(self.params.qdot_max)
        self._qlim = self.robot.q_limits

    def _step(self, q: FloatArray, ydot_d: FloatArray) -> FloatArray:
        lo, hi = rate_bounds(self._qlim, self._qmax, q, self.ts)
        return qp_rates(self._qpsolvers, self._jac(q), ydot_d, self.params.damping, lo, hi)

    batch_options: ClassVar[tuple[str, ...]] = ("solver",)

    def _make_batch(self, params: list[AllocatorParams], **options: Any) -> BatchAllocator:
        return BatchQP(self.robot, self.ts, params, **options)


class BatchQP(BatchAllocator):
    """B rate-limited QP allocators, solved together (or one DAQP call per row).

    Parameters
    ----------
    robot, ts, params
        As :class:`~overact_pin.allocators.base.BatchAllocator`.
    solver
        ``"box"`` (default): all rows in one batched active-set solve (:mod:`.box_qp`);
        ``"daqp"``: the reference, one qpsolvers/DAQP call per row per step.

    Raises
    ------
    UnknownName
        ``solver`` is not one of :data:`BATCH_SOLVERS`.

    Examples
    --------
    >>> import numpy as np
    >>> from overact_pin import Robot
    >>> robot = Robot.planar_3r()
    >>> qp = QPAllocator(robot, qdot_max=(1.0, 1.0, 1.0))
    >>> Q = np.tile([0.3, 0.5, 0.7], (2, 1))
    >>> U = np.array([[0.1, 0.0], [5.0, 0.0]])       # within reach, far beyond it
    >>> fast, ref = qp.batched(2), qp.batched(2, solver="daqp")
    >>> kin = robot.kinematics_batch(Q)
    >>> bool(np.allclose(fast.step(Q, U, kin), ref.step(Q, U, kin), atol=1e-8))
    True
    """

    _derived: ClassVar[tuple[str, ...]] = ("_qpsolvers", "_qlim")

    def __init__(self, robot: Robot, ts: float, params: list[AllocatorParams], *,
                 solver: Literal["box", "daqp"] = "box") -> None:
        if solver not in BATCH_SOLVERS:
            raise UnknownName(f"solver = {solver!r}, expected one of {list(BATCH_SOLVERS)}",
                              name=solver, valid=list(BATCH_SOLVERS))
        super().__init__(robot, ts, params)
        self.solver = solver
        self._build()

    def _build(self) -> None:
        self._qpsolvers = _require_qp()
        self._qlim = self.robot.q_limits

    def _arrays(self) -> None:
        ps: list[QPParams] = self.params  # type: ignore[assignment]
        self._damping = np.array([p.damping for p in ps])  # (B,)
        self._qmax = np.array([p.qdot_max for p in ps], dtype=float).reshape(  # (B, n)
            len(ps), self.robot.n)

    def step(self, Q: FloatArray, Ydot_d: FloatArray, kin: Kinematics) -> FloatArray:
        """Compute one sample for every row (see :meth:`BatchAllocator.step`)."""
        J = kin[1]
        lo, hi = rate_bounds(self._qlim, self._qmax, Q, self.ts)  # (B, n) each
        if self.solver == "box":
            out, ok = qp_rates_batch(J, Ydot_d, self._damping, lo, hi)
            rows = np.flatnonzero(~ok)
        else:
            out, rows = np.empty((self.size, self.robot.n)), np.arange(self.size)
        for b in rows:  # the reference solver (and the box solver's safeguard)
            out[b] = qp_rates(self._qpsolvers, J[b], Ydot_d[b], float(self._damping[b]),
                              lo[b], hi[b])
        return out

