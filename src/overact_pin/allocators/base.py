"""The allocator interface: desired output rate ẏ_d (m,) → desired joint rates q̇_d (n,).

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
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from .._validation import FloatArray, as_array, as_vector, positive
from ..exceptions import InvalidInput
from ..robot import Robot

#: The paper's allocator sampling period [s] (paper §3.1: Ts = 0.01 s).
DEFAULT_TS = 0.01


@dataclasses.dataclass(frozen=True)
class AllocatorParams:
    """Base class of allocator parameters (frozen; subclasses validate in ``__post_init__``)."""

    def replace(self, **changes: Any) -> AllocatorParams:
        """A copy with ``changes`` applied (and validated)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (lists instead of arrays), for JSON."""
        from .._io import to_jsonable

        return {f.name: to_jsonable(getattr(self, f.name)) for f in dataclasses.fields(self)}


@dataclasses.dataclass(frozen=True)
class NoParams(AllocatorParams):
    """Parameters of an allocator that has none (the pseudo-inverse)."""


class Allocator(abc.ABC):
    """One allocator instance for one simulation.

    Subclasses set :attr:`name`, :attr:`Params`, and implement :meth:`_step` (and, for state,
    :meth:`_reset`) and :meth:`batched`.

    Parameters
    ----------
    robot
        The robot whose Jacobian/Hessian the allocator inverts.
    ts
        Sampling period [s] (default 0.01 s, paper §3.1).
    params
        A parameter dataclass of the allocator's own type; ``None`` = defaults.
    **overrides
        Parameter fields to override (``make_allocator("dls", robot, damping=0.05)``); an
        unknown name raises :class:`~overact_pin.exceptions.UnknownName`.
    """

    #: Registry name, e.g. ``"ekf"``.
    name: ClassVar[str] = ""
    #: The parameter dataclass type.
    Params: ClassVar[type[AllocatorParams]] = NoParams

    def __init__(
        self,
        robot: Robot,
        ts: float = DEFAULT_TS,
        params: AllocatorParams | None = None,
        **overrides: Any,
    ) -> None:
        self.robot = robot
        self.ts = positive(ts, "ts")
        self.params = make_params(type(self), params, overrides)
        self._q0: FloatArray | None = None
        self.reset(robot.neutral)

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
        """One sample: measured joints ``q`` (n,) [rad], desired ``ydot_d`` (m,) [m/s] → q̇_d (n,)."""
        q = as_vector(q, "q", self.n)
        ydot_d = as_vector(ydot_d, "ydot_d", self.m)
        return self._step(q, ydot_d)

    def _reset(self, q0: FloatArray) -> None:  # noqa: B027 - stateless allocators keep this
        """Clear internal state (stateless allocators do nothing)."""

    @abc.abstractmethod
    def _step(self, q: FloatArray, ydot_d: FloatArray) -> FloatArray:
        """Validated step: (n,), (m,) → (n,)."""

    @abc.abstractmethod
    def batched(
        self, size: int, params: Sequence[AllocatorParams] | None = None
    ) -> BatchAllocator:
        """A :class:`BatchAllocator` of ``size`` rows, with this allocator's ``params`` on every
        row, or ``params[b]`` on row ``b`` (a sequence of length ``size``)."""

    def monitor(self) -> dict[str, Any]:
        """Per-step health record (the EKF's covariance eigenvalues); empty if none."""
        return {}

    def __repr__(self) -> str:
        return f"{type(self).__name__}(robot={self.robot.name!r}, ts={self.ts}, params={self.params})"


class BatchAllocator(abc.ABC):
    """B simulations of one allocator type in lock-step (rows may have their own parameters).

    Attributes
    ----------
    size
        Current number of rows B (shrinks with :meth:`keep`).
    """

    def __init__(self, robot: Robot, ts: float, params: Sequence[AllocatorParams]) -> None:
        self.robot = robot
        self.ts = ts
        self.params = list(params)
        self.size = len(self.params)

    def reset(self, Q0: Any) -> None:
        """Restart every row at ``Q0`` (B, n)."""
        Q0 = as_array(Q0, "Q0", (self.size, self.robot.n))
        self._reset(Q0)

    def _reset(self, Q0: FloatArray) -> None:  # noqa: B027 - stateless batches keep this
        """Clear the batch state."""

    @abc.abstractmethod
    def step(
        self, Q: FloatArray, Ydot_d: FloatArray, kin: tuple[FloatArray, FloatArray, FloatArray]
    ) -> FloatArray:
        """One sample for every row: ``Q`` (B, n), ``Ydot_d`` (B, m), ``kin`` = (Y, J, H) at Q
        from :meth:`Robot.kinematics_batch` → Q̇_d (B, n). Inputs are trusted (no validation:
        this is the hot loop)."""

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


class LoopBatch(BatchAllocator):
    """Reference :class:`BatchAllocator`: B independent single allocators in a Python loop.

    Slow by design: it is what the vectorised batches are tested against.
    """

    def __init__(self, allocator_type: type[Allocator], robot: Robot, ts: float,
                 params: Sequence[AllocatorParams]) -> None:
        super().__init__(robot, ts, params)
        self._allocs = [allocator_type(robot, ts, p) for p in self.params]

    def _reset(self, Q0: FloatArray) -> None:
        for a, q in zip(self._allocs, Q0, strict=True):
            a.reset(q)

    def step(self, Q: FloatArray, Ydot_d: FloatArray,
             kin: tuple[FloatArray, FloatArray, FloatArray]) -> FloatArray:
        return np.stack([a.step(q, u) for a, q, u in zip(self._allocs, Q, Ydot_d, strict=True)])

    def _keep(self, mask: FloatArray) -> None:
        self._allocs = [a for a, k in zip(self._allocs, mask, strict=True) if k]


def make_params(
    cls: type[Allocator], params: AllocatorParams | None, overrides: dict[str, Any]
) -> AllocatorParams:
    """Build validated parameters of ``cls.Params`` from ``params`` and keyword overrides."""
    from ..exceptions import UnknownName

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
