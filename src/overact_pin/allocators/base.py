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

Files: this module holds :class:`Allocator`; the parameters' base and :func:`make_params` are in
:mod:`.params`, :class:`BatchAllocator` and the reference :class:`LoopBatch` in :mod:`.batch`,
the small determinants and SPD solve shared by single and batched steps in :mod:`.linalg` (all
importable from here as before).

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
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from .._validation import (
    FloatArray,
    as_vector,
    checked_vector,
    positive,
    positive_int,
)
from ..exceptions import InvalidInput, UnknownName
from ..kernels.backend import Backend, resolve_backend
from ..robot import Robot
from .batch import BatchAllocator, Kinematics, LoopBatch
from .derived import DerivedState
from .health import Health
from .linalg import det_rows, det_small, solve_spd
from .params import AllocatorParams, NoParams, make_params

# The names below moved to their own modules (params, batch, linalg) and stay importable here.
__all__ = ["DEFAULT_TS", "Allocator", "AllocatorParams", "BatchAllocator", "Kinematics",
           "LoopBatch", "NoParams", "checked_vector", "det_rows", "det_small", "make_params",
           "solve_spd"]

#: The paper's allocator sampling period [s] (paper §3.1, spec §2: Ts = 0.01 s).
DEFAULT_TS = 0.01


class Allocator(DerivedState):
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
        gradient projection, SR inverse with dither), ``"numpy"``, or ``None``: numba where it
        imports (:func:`overact_pin.kernels.backend.resolve_backend`).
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

    def _rebuild(self) -> None:
        """Rebuild the :attr:`_derived` attributes on unpickling: :meth:`_setup`.

        The state (e.g. the EKF's v, P) survives (:class:`.derived.DerivedState`).
        """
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
        batch = LoopBatch(type(self), self.robot, ts=self.ts, params=rows)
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
