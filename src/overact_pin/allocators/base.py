"""The allocator interface: desired output rate ẏ_d (m,) → desired joint rates q̇_d (n,).

Contract changes (Stage 2, additive only; every earlier call still works)
-------------------------------------------------------------------------
- :meth:`Allocator.batched` is implemented here once (it validates ``size`` and ``params`` and
  resolves per-robot defaults); subclasses implement :meth:`Allocator._make_batch` instead.
- A robot with more outputs than joints (m > n) is rejected at construction
  (:class:`~overact_pin.exceptions.InvalidInput`).
- :meth:`BatchAllocator.reset` also accepts one configuration ``(n,)`` for every row.
- The EKF's batch :meth:`BatchAllocator.monitor` adds, besides ``p_eig_min``, ``p_eig_max`` and
  ``finite`` at the last step, their worst values over every step since reset
  (``worst_p_eig_min``, ``worst_p_eig_max``, ``always_finite``).
- :attr:`Allocator.params` holds the *resolved* parameters (for the EKF: explicit diagonals of
  this robot's sizes, never ``None``).

An allocator is sampled every ``ts`` seconds. It comes in two forms that compute the same
numbers:

- :class:`Allocator`, one simulation: ``reset(q0)`` then ``step(q, ydot_d) -> qdot_d``.
- :class:`BatchAllocator`, B simulations advanced in lock-step as stacked numpy arrays (all the
  directions of a manoeuvre suite, and all the individuals of a genetic-algorithm generation,
  each row with its own parameters): ``reset(Q0)`` then ``step(Q, Ydot_d, kin) -> Qdot_d``.
  ``kin`` is the ``(Y, J, H)`` triple of :meth:`Robot.kinematics_batch` at ``Q``, computed once by
  the simulator and shared. ``keep(mask)`` drops finished rows so the batch shrinks as
  manoeuvres end.

Every allocator's parameters are a frozen dataclass validated in ``__post_init__``
(:class:`AllocatorParams`); variants are made with :func:`dataclasses.replace`.

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot
>>> from overact_pin.allocators import make_allocator
>>> robot = Robot.planar_3r()
>>> alloc = make_allocator("pinv", robot)
>>> q0 = np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3])
>>> alloc.reset(q0)
>>> qdot = alloc.step(q0, np.array([0.0, 0.1]))
>>> np.allclose(robot.jacobian(q0) @ qdot, [0.0, 0.1])
True
>>> batch = alloc.batched(4)
>>> batch.reset(np.tile(q0, (4, 1)))
>>> Q = np.tile(q0, (4, 1))
>>> batch.step(Q, np.tile([0.0, 0.1], (4, 1)), robot.kinematics_batch(Q)).shape
(4, 3)
"""

from __future__ import annotations

import abc
import dataclasses
import math
from collections.abc import Sequence
from typing import Any, ClassVar, cast

import numpy as np
from scipy.linalg import lapack

from .._validation import (
    FloatArray,
    as_array,
    as_vector,
    checked_vector,
    positive,
    positive_int,
)
from ..exceptions import InvalidInput, UnknownName
from ..kernels.backend import Backend, resolve_backend
from ..robot import Robot
from .health import Health
from .tunable import TunableParameter

#: The paper's allocator sampling period [s] (paper §3.1, spec §2: Ts = 0.01 s).
DEFAULT_TS = 0.01

Kinematics = tuple[FloatArray, FloatArray, FloatArray]

@dataclasses.dataclass(frozen=True)
class AllocatorParams:
    """Base class of allocator parameters (frozen; subclasses validate in ``__post_init__``)."""

    def replace(self, **changes: Any) -> AllocatorParams:
        """Return a copy with ``changes`` applied (and validated)."""
        return dataclasses.replace(self, **changes)

    def resolve(self, robot: Robot) -> AllocatorParams:
        """Return these parameters made explicit for ``robot`` (default: unchanged)."""
        return self

    def tunable(self, robot: Robot) -> tuple[TunableParameter, ...]:
        """Return the fields the genetic tuner may change, with their bounds (default: none).

        Each allocator declares its own (:mod:`overact_pin.allocators.tunable`); the defaults
        are this instance's values, the other fields stay as they are.
        """
        return ()

    def covariance_scale(self) -> float:
        """Scale [state units²] of the stability monitor's growth bound on the covariance.

        The monitor accepts λ_max(P) up to a multiple of this scale (spec §2); NaN (the default,
        allocators without a covariance) means no bound.
        """
        return math.nan

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (lists instead of arrays), for JSON."""
        from .._io import to_jsonable

        return {f.name: to_jsonable(getattr(self, f.name)) for f in dataclasses.fields(self)}


@dataclasses.dataclass(frozen=True)
class NoParams(AllocatorParams):
    """Parameters of an allocator that has none."""


def det_small(M: FloatArray) -> Any:
    """Return the determinants of (..., k, k) matrices, closed forms for k ≤ 3.

    Shared by the single and batched allocators, so both compute the same numbers.
    """
    k = M.shape[-1]
    if k == 1:
        return M[..., 0, 0]
    if k == 2:
        return M[..., 0, 0] * M[..., 1, 1] - M[..., 0, 1] * M[..., 1, 0]
    if k == 3:
        return (M[..., 0, 0] * (M[..., 1, 1] * M[..., 2, 2] - M[..., 1, 2] * M[..., 2, 1])
                - M[..., 0, 1] * (M[..., 1, 0] * M[..., 2, 2] - M[..., 1, 2] * M[..., 2, 0])
                + M[..., 0, 2] * (M[..., 1, 0] * M[..., 2, 1] - M[..., 1, 1] * M[..., 2, 0]))
    return np.linalg.det(M)


def det_rows(M: list[list[float]]) -> float:
    """Return the determinant of a small matrix given as nested lists (single-step paths).

    Python floats: the same closed forms, in the same order (hence the same numbers), as
    :func:`det_small` on arrays, at a fraction of the cost for one small matrix.
    """
    k = len(M)
    if k == 1:
        return M[0][0]
    if k == 2:
        return M[0][0] * M[1][1] - M[0][1] * M[1][0]
    if k == 3:
        return (M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1])
                - M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0])
                + M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]))
    return float(np.linalg.det(np.array(M)))


def solve_spd(M: FloatArray, b: FloatArray) -> FloatArray:
    """Solve ``M x = b`` for symmetric positive definite ``M`` (..., k, k), ``b`` (..., k).

    One system: Cholesky (LAPACK ``dposv``, ~1.5 µs); a stack: LU (``numpy.linalg.solve``,
    backward stable on SPD matrices; the two agree to round-off).
    """
    if M.ndim == 2:
        _, x, info = lapack.dposv(M, b)
        if info == 0:
            return cast(FloatArray, x)
        return cast(FloatArray, np.linalg.solve(M, b))  # not positive definite to round-off: LU
    return cast(FloatArray, np.linalg.solve(M, b[..., None])[..., 0])


class Allocator(abc.ABC):
    """One allocator instance for one simulation.

    Subclasses set :attr:`name`, :attr:`Params`, and implement :meth:`_step` (and, for state,
    :meth:`_reset`) and :meth:`_make_batch`.

    Parameters
    ----------
    robot
        The robot whose Jacobian/Hessian the allocator inverts (m ≤ n).
    ts
        Sampling period [s] (default 0.01 s, paper §3.1).
    params
        A parameter dataclass of the allocator's own type; ``None`` = defaults.
    backend
        ``"numba"`` (compiled kernels where this allocator has them: EKF, pseudo-inverse, DLS,
        gradient projection), ``"numpy"``, or ``None``: numba where it imports
        (:func:`overact_pin.kernels.backend.resolve_backend`).
    **overrides
        Parameter fields to override (``make_allocator("dls", robot, damping=0.05)``); an
        unknown name raises :class:`~overact_pin.exceptions.UnknownName`.

    Raises
    ------
    InvalidInput
        ``ts`` not positive, ``params`` of another allocator, parameters whose sizes do not
        match the robot, or a robot with more outputs than joints.
    UnknownName
        An override is not a parameter of this allocator (the message lists the valid ones).
    """

    #: Registry name, e.g. ``"ekf"``.
    name: ClassVar[str] = ""
    #: The parameter dataclass type.
    Params: ClassVar[type[AllocatorParams]] = NoParams
    #: Attributes :meth:`_setup` derives (bound methods, buffers and their views, modules): not
    #: pickled, rebuilt by :meth:`_setup` on unpickling. Each subclass lists its own.
    _derived: ClassVar[tuple[str, ...]] = ()

    def __init__(
        self,
        robot: Robot,
        ts: float = DEFAULT_TS,
        params: AllocatorParams | None = None,
        *,
        backend: str | None = None,
        **overrides: Any,
    ) -> None:
        if not isinstance(robot, Robot):
            raise InvalidInput(f"robot is a {type(robot).__name__}, expected an overact_pin Robot",
                               name="robot", value=robot)
        if robot.m > robot.n:
            raise InvalidInput(
                f"robot {robot.name!r} has m = {robot.m} outputs and n = {robot.n} joints; "
                f"the {self.name!r} allocator needs m <= n (a redundant or square system)",
                name="robot", value=(robot.m, robot.n),
            )
        self.robot = robot
        self._n, self._m = robot.n, robot.m
        self.ts = positive(ts, "ts")
        self.params = make_params(type(self), params, overrides).resolve(robot)
        #: ``"numba"`` (compiled kernels where the allocator has them) or ``"numpy"``.
        self.backend: Backend = resolve_backend(backend)
        self._q0: FloatArray | None = None
        self._setup()
        self.reset(robot.neutral)

    def __getstate__(self) -> dict[str, Any]:
        """Return the pickled state: all but the attributes listed in :attr:`_derived`.

        Views into buffers, bound methods and modules are rebuilt on unpickling; the state
        (e.g. the EKF's v, P) survives.
        """
        state = self.__dict__.copy()
        for key in self._derived:
            state.pop(key, None)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._setup()

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.robot.n

    @property
    def m(self) -> int:
        """Number of outputs."""
        return self.robot.m

    def reset(self, q0: Any) -> None:
        """Restart at configuration ``q0`` (n,): clear any internal state."""
        self._q0 = as_vector(q0, "q0", self.n)
        self._reset(self._q0)

    def step(self, q: Any, ydot_d: Any) -> FloatArray:
        """One sample: measured joints ``q`` (n,) [rad], desired ``ydot_d`` (m,) [m/s] → q̇_d (n,).

        Raises
        ------
        InvalidInput
            ``q`` or ``ydot_d`` of the wrong shape or not finite.
        """
        q = checked_vector(q, "q", self._n)
        ydot_d = checked_vector(ydot_d, "ydot_d", self._m)
        return self._step(q, ydot_d)

    def _setup(self) -> None:  # noqa: B027 - allocators without constants keep this
        """Precompute constants from ``self.params`` (called once, before the first reset)."""

    def _reset(self, q0: FloatArray) -> None:  # noqa: B027 - stateless allocators keep this
        """Clear internal state (stateless allocators do nothing)."""

    @abc.abstractmethod
    def _step(self, q: FloatArray, ydot_d: FloatArray) -> FloatArray:
        """Compute one validated step: (n,), (m,) → (n,)."""

    #: Keyword options of :meth:`batched` this allocator's batch accepts (e.g. the EKF's
    #: ``eigenvalues_every_step``).
    batch_options: ClassVar[tuple[str, ...]] = ()

    def batched(
        self, size: int, params: Sequence[AllocatorParams] | None = None, **options: Any
    ) -> BatchAllocator:
        """Return a :class:`BatchAllocator` of ``size`` rows.

        Every row has this allocator's ``params``, or row ``b`` has ``params[b]`` (a sequence of
        length ``size`` of this allocator's parameter type; per-robot defaults are resolved).
        ``options`` are the batch's own keyword options (:attr:`batch_options`). The batch
        starts at the robot's neutral configuration; call its ``reset(Q0)``.

        Raises
        ------
        InvalidInput
            ``size`` not a positive integer, ``params`` of the wrong length or type.
        UnknownName
            An option this allocator's batch does not take.
        """
        size = positive_int(size, "size")
        unknown = sorted(set(options) - set(self.batch_options))
        if unknown:
            raise UnknownName(
                f"unknown batch option(s) {unknown} for the {self.name!r} allocator; valid: "
                f"{', '.join(self.batch_options) or '(none)'}",
                name=unknown[0], valid=list(self.batch_options))
        if params is None:
            rows = [self.params] * size
        else:
            rows = list(params)
            if len(rows) != size:
                raise InvalidInput(f"params has {len(rows)} entries, expected size = {size}",
                                   name="params", value=len(rows))
            for i, p in enumerate(rows):
                if not isinstance(p, self.Params):
                    raise InvalidInput(
                        f"params[{i}] is a {type(p).__name__}, expected {self.Params.__name__} "
                        f"for the {self.name!r} allocator", name="params", value=p)
            rows = [p.resolve(self.robot) for p in rows]
        batch = self._make_batch(rows, **options)
        batch.backend = self.backend
        batch.reset(np.broadcast_to(self.robot.neutral, (size, self.n)))
        return batch

    @abc.abstractmethod
    def _make_batch(self, params: list[AllocatorParams], **options: Any) -> BatchAllocator:
        """Build the vectorised batch of this allocator for resolved, validated ``params``."""

    def loop_batch(self, size: int, params: Sequence[AllocatorParams] | None = None) -> LoopBatch:
        """Return the reference :class:`LoopBatch` with the rows of :meth:`batched` (tests)."""
        rows = [self.params] * size if params is None else [p.resolve(self.robot) for p in params]
        batch = LoopBatch(type(self), self.robot, self.ts, rows)
        batch.reset(np.broadcast_to(self.robot.neutral, (len(rows), self.n)))
        return batch

    def health(self) -> Health:
        """Return the :class:`Health` of the last step (B = 1), read from :meth:`monitor`."""
        mon = self.monitor()
        return Health.from_record({k: np.asarray(v).reshape(-1)[-1:] for k, v in mon.items()
                                   if np.size(v)})

    def monitor(self) -> dict[str, Any]:
        """Per-step health record (the EKF's covariance eigenvalues); empty if none."""
        return {}

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(name={self.name!r}, robot={self.robot.name!r}, "
                f"ts={self.ts}, params={self.params})")


class BatchAllocator(abc.ABC):
    """B simulations of one allocator type in lock-step (rows may have their own parameters).

    Attributes
    ----------
    size
        Current number of rows B (shrinks with :meth:`keep`).
    params
        The rows' parameters (resolved), in row order.
    """

    #: Attributes :meth:`_build` derives (buffers and their views, modules): not pickled, rebuilt.
    _derived: ClassVar[tuple[str, ...]] = ()

    #: ``"numba"`` or ``"numpy"``: set by :meth:`Allocator.batched` to the allocator's backend.
    backend: Backend = "numpy"

    def __init__(self, robot: Robot, ts: float, params: Sequence[AllocatorParams]) -> None:
        self.robot = robot
        self.ts = ts
        self.params = list(params)
        self.size = len(self.params)

    def _build(self) -> None:  # noqa: B027 - batches without derived buffers keep this
        """(Re)build the attributes listed in :attr:`_derived`."""

    def __getstate__(self) -> dict[str, Any]:
        """Pickle without the derived buffers (views would not survive); see :attr:`_derived`."""
        state = self.__dict__.copy()
        for key in self._derived:
            state.pop(key, None)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._build()

    def reset(self, Q0: Any) -> None:
        """Restart every row at ``Q0`` (B, n) (or one configuration (n,) for every row)."""
        Q0 = np.asarray(Q0, dtype=float)
        if Q0.shape == (self.robot.n,):
            Q0 = np.broadcast_to(Q0, (self.size, self.robot.n))
        Q0 = as_array(Q0, "Q0", (self.size, self.robot.n))
        self._reset(Q0)

    def _reset(self, Q0: FloatArray) -> None:  # noqa: B027 - stateless batches keep this
        """Clear the batch state."""

    @abc.abstractmethod
    def step(self, Q: FloatArray, Ydot_d: FloatArray, kin: Kinematics) -> FloatArray:
        """Compute one sample for every row → Q̇_d (B, n) [rad/s].

        ``Q`` (B, n), ``Ydot_d`` (B, m), ``kin`` = (Y, J, H) at ``Q`` from
        :meth:`Robot.kinematics_batch`. Inputs are trusted (no validation: this is the hot
        loop).
        """

    def keep(self, mask: Any) -> None:
        """Keep only the rows where ``mask`` (B,) is true (finished manoeuvres are dropped)."""
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != (self.size,):
            raise InvalidInput(f"mask has shape {mask.shape}, expected ({self.size},)",
                               name="mask", value=mask.shape)
        self.params = [p for p, k in zip(self.params, mask, strict=True) if k]
        self.size = int(mask.sum())
        self._keep(mask)

    def _keep(self, mask: FloatArray) -> None:  # noqa: B027 - stateless batches keep this
        """Slice the internal state arrays with ``mask``."""

    def monitor(self) -> dict[str, FloatArray]:
        """Per-row health at the last step (e.g. ``{"p_eig_min": (B,), "p_eig_max": (B,)}``)."""
        return {}

    def health(self, *, bound: FloatArray | None = None,
               cond_limit: float | None = None) -> Health:
        """Return the :class:`Health` of every row at the last step.

        Parameters
        ----------
        bound, cond_limit
            When given, the caller needs only the verdict of
            :meth:`Health.verdict(bound, cond_limit) <Health.verdict>`: a batch may then skip
            work for rows it can certify (``certified``; their eigenvalues are NaN). The
            default reads :meth:`monitor` and ignores them.

        Returns
        -------
        Health
        """
        return Health.from_record(self.monitor())


class LoopBatch(BatchAllocator):
    """Reference :class:`BatchAllocator`: B independent single allocators in a Python loop.

    Slow by design: it is what the vectorised batches are tested against. It ignores ``kin``
    (each single allocator asks the robot itself) and its :meth:`monitor` stacks the last step
    of each row's single :meth:`Allocator.monitor`.
    """

    def __init__(self, allocator_type: type[Allocator], robot: Robot, ts: float,
                 params: Sequence[AllocatorParams]) -> None:
        super().__init__(robot, ts, params)
        self._allocs = [allocator_type(robot, ts, p) for p in self.params]

    def _reset(self, Q0: FloatArray) -> None:
        for a, q in zip(self._allocs, Q0, strict=True):
            a.reset(q)

    def step(self, Q: FloatArray, Ydot_d: FloatArray, kin: Kinematics) -> FloatArray:
        """Step each row's single allocator (``kin`` is ignored)."""
        return np.stack([a.step(q, u) for a, q, u in zip(self._allocs, Q, Ydot_d, strict=True)])

    def _keep(self, mask: FloatArray) -> None:
        self._allocs = [a for a, k in zip(self._allocs, mask, strict=True) if k]

    def monitor(self) -> dict[str, FloatArray]:
        """Stack the last step of each row's single monitor (B,)."""
        records = [a.monitor() for a in self._allocs]
        if not records or not records[0]:
            return {}
        return {key: np.array([r[key][-1] if len(r[key]) else np.nan for r in records])
                for key in records[0]}


def make_params(
    cls: type[Allocator], params: AllocatorParams | None, overrides: dict[str, Any]
) -> AllocatorParams:
    """Build validated parameters of ``cls.Params`` from ``params`` and keyword overrides."""
    ptype = cls.Params
    if params is None:
        params = ptype()
    elif not isinstance(params, ptype):
        raise InvalidInput(
            f"params is a {type(params).__name__}, expected {ptype.__name__} for the "
            f"{cls.name!r} allocator",
            name="params", value=params,
        )
    if overrides:
        valid = [f.name for f in dataclasses.fields(ptype)]
        unknown = sorted(set(overrides) - set(valid))
        if unknown:
            raise UnknownName(
                f"unknown parameter(s) {unknown} for the {cls.name!r} allocator; valid: "
                f"{', '.join(valid) or '(none)'}",
                name=unknown[0], valid=valid,
            )
        params = dataclasses.replace(params, **overrides)
    return params
