"""Reference trajectories of the closed-loop simulation: ``reference(t) -> (y_d (m,), ẏ_d (m,))``.

A reference gives, at each time ``t`` [s], the desired output position ``y_d`` [m] and its rate
``ẏ_d`` [m/s] (the feed-forward term; the paper's outer loop does not use it, see
:func:`overact_pin.closed_loop.simulate_closed_loop`). Three kinds are provided, all small frozen
dataclasses:

- :class:`Ramp`: ``y_d = origin + slope·d·(t − t_start)⁺``, the paper's closed-loop test (paper §5,
  Fig 12: slope 1 m/s along the direction of maximal open-loop deviation, from the initial output);
- :class:`Step`: ``y_d = origin + amplitude`` from ``t_step`` on (``ẏ_d = 0``);
- :class:`Trajectory`: any position function of time, with its rate given or differentiated
  numerically.

Any callable ``f(t) -> (y_d, ẏ_d)`` is accepted by the simulator as well (:func:`as_reference`).
A reference whose ``origin`` is ``None`` starts from the robot's initial output: the simulator
calls :meth:`Reference.anchored` with ``y(q0)`` before the run.

Each reference also knows its *path* (the curve ``y_d`` follows, irrespective of timing), which the
closed-loop result measures the deviation from: the perpendicular distance to the path
(:meth:`Reference.path_distance`) and the angle between the output's motion and the path's
direction (:meth:`Reference.path_direction`).

Example
-------
>>> import numpy as np
>>> from overact_pin.references import Ramp
>>> ramp = Ramp.from_angle(np.pi / 2, slope=1.0, origin=(0.0, 0.0))
>>> y_d, ydot_d = ramp(0.5)
>>> np.round(y_d, 12).tolist(), np.round(ydot_d, 12).tolist()
([0.0, 0.5], [0.0, 1.0])
>>> ramp.path_distance(np.array([[0.1, 0.3]])).round(12).tolist()
[0.1]
"""

from __future__ import annotations

import abc
import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._validation import FloatArray, as_array, positive
from .exceptions import InvalidInput

#: A reference rate below this [m/s] gives the path no direction at that time.
_MIN_RATE = 1e-9


class Reference(abc.ABC):
    """Base class of the reference trajectories (subclasses are frozen dataclasses).

    Subclasses implement :meth:`__call__`; they may override :meth:`anchored` (to take the
    initial output as their origin), :meth:`path_distance` and :meth:`path_direction` (the
    defaults sample the reference).
    """

    @abc.abstractmethod
    def __call__(self, t: float) -> tuple[FloatArray, FloatArray]:
        """Desired output ``y_d`` (m,) [m] and rate ``ẏ_d`` (m,) [m/s] at time ``t`` [s]."""

    def anchored(self, y0: ArrayLike) -> Reference:
        """Return this reference with its origin set to the initial output ``y0`` (m,) if unset."""
        return self

    def sample(self, t: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``(Y_d (N, m), Ẏ_d (N, m))`` at the times ``t`` (N,), checked to be finite.

        Raises
        ------
        InvalidInput
            The reference returns something that is not a pair of equal-length finite vectors.
        """
        times = as_array(t, "t", (None,))
        rows_y, rows_v = [], []
        for tk in times:
            out = self(float(tk))
            if not (isinstance(out, (tuple, list)) and len(out) == 2):
                raise InvalidInput(
                    f"reference({tk:g}) returned {out!r}, expected a pair (y_d, ydot_d)",
                    name="reference", value=out,
                )
            y_d, v_d = out
            y_d = as_array(y_d, f"reference y_d at t = {tk:g} s", (None,))
            v_d = as_array(v_d, f"reference ydot_d at t = {tk:g} s", (y_d.size,))
            rows_y.append(y_d)
            rows_v.append(v_d)
        if len({r.size for r in rows_y}) > 1:
            raise InvalidInput(
                "reference y_d changes length over time: sizes "
                f"{sorted({r.size for r in rows_y})}", name="reference", value=None,
            )
        return np.array(rows_y), np.array(rows_v)

    def path_distance(self, y: ArrayLike, t: ArrayLike | None = None) -> FloatArray:
        """Distance [m] from each output ``y`` (N, m) to the reference path (N,).

        The default is the distance to the polyline through the reference sampled at the times
        ``t`` (N,) (required here); :class:`Ramp` and :class:`Step` use their straight line.
        """
        Y = as_array(y, "y", (None, None))
        if t is None:
            raise InvalidInput(f"{type(self).__name__}.path_distance needs the sample times t",
                               name="t", value=None)
        P, _ = self.sample(t)
        if P.shape[1] != Y.shape[1]:
            raise InvalidInput(f"y has shape {Y.shape}, expected (N, {P.shape[1]})",
                               name="y", value=Y.shape)
        return polyline_distance(Y, P)

    def path_direction(self, t: ArrayLike) -> FloatArray:
        """Return the unit direction (N, m) of the reference path at the times ``t`` (N,).

        The default is ``ẏ_d / |ẏ_d|``; rows where the reference does not move are NaN.
        """
        _, V = self.sample(t)
        return _unit_rows(V)


def _unit_rows(V: FloatArray) -> FloatArray:
    norm = np.linalg.norm(V, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(norm > _MIN_RATE, V / norm, np.nan)


def polyline_distance(Y: FloatArray, P: FloatArray) -> FloatArray:
    """Distance from each point ``Y`` (N, m) to the polyline through the points ``P`` (S, m)."""
    if len(P) == 1:
        return np.linalg.norm(Y - P[0], axis=1)
    A, B = P[:-1], P[1:]  # (S-1, m) segments
    AB = B - A
    L2 = np.einsum("sm,sm->s", AB, AB)
    AY = Y[:, None, :] - A[None]  # (N, S-1, m)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(L2 > 0, np.einsum("nsm,sm->ns", AY, AB) / L2, 0.0)
    s = np.clip(s, 0.0, 1.0)
    d = np.linalg.norm(AY - s[..., None] * AB[None], axis=2)
    return d.min(axis=1)


def _line_distance(Y: FloatArray, origin: FloatArray, d: FloatArray) -> FloatArray:
    rel = Y - origin
    return np.linalg.norm(rel - np.outer(rel @ d, d), axis=1)


def _origin(origin: Any, name: str, size: int) -> tuple[float, ...] | None:
    if origin is None:
        return None
    return tuple(float(x) for x in as_array(origin, name, (size,)))


def _time(x: Any, name: str) -> float:
    try:
        val = float(x)
    except (TypeError, ValueError) as e:
        raise InvalidInput(f"{name} = {x!r} is not a number", name=name, value=x) from e
    if not math.isfinite(val):
        raise InvalidInput(f"{name} = {x!r}, expected a finite time [s]", name=name, value=x)
    return val


def _unanchored(ref: Reference) -> InvalidInput:
    return InvalidInput(
        f"{type(ref).__name__} has no origin: give origin=... or call .anchored(y0) (the "
        "simulator anchors it at the initial output)", name="origin", value=None,
    )


class _StraightPath(Reference):
    """A reference moving along the straight line through ``origin`` along :meth:`_unit`.

    Subclasses (:class:`Ramp`, :class:`Step`) are frozen dataclasses with an ``origin`` field
    (``None`` until anchored) and an ``m`` property.
    """

    origin: tuple[float, ...] | None

    @property
    @abc.abstractmethod
    def m(self) -> int:
        """Output dimension."""

    @abc.abstractmethod
    def _unit(self) -> FloatArray:
        """Return the unit direction (m,) of the line."""

    def _start(self) -> FloatArray:
        if self.origin is None:
            raise _unanchored(self)
        return np.asarray(self.origin, dtype=np.float64)

    def anchored(self, y0: ArrayLike) -> Reference:
        """Return this reference starting from ``y0`` (m,) if it has no origin yet."""
        if self.origin is not None:
            return self
        return dataclasses.replace(self, origin=_origin(y0, "y0", self.m))  # type: ignore[type-var]

    def path_distance(self, y: ArrayLike, t: ArrayLike | None = None) -> FloatArray:
        """Perpendicular distance [m] from each ``y`` (N, m) to the line (N,)."""
        start = self._start()
        Y = as_array(y, "y", (None, self.m))
        return _line_distance(Y, start, self._unit())

    def path_direction(self, t: ArrayLike) -> FloatArray:
        """Return the line's unit direction, repeated at the times ``t`` (N, m)."""
        times = as_array(t, "t", (None,))
        return np.tile(self._unit(), (times.size, 1))


@dataclasses.dataclass(frozen=True)
class Ramp(_StraightPath):
    """A ramp along a direction: ``y_d(t) = origin + slope·d·max(t − t_start, 0)``.

    The paper's closed-loop test (paper §5, Fig 12): slope 1 m/s along the direction of maximal
    open-loop deviation, starting from the initial output.

    Parameters
    ----------
    direction
        Direction of motion (m,), normalised to a unit vector ``d`` (must not be zero).
    slope
        Speed along the ramp [m/s], ≥ 0 (paper §5: 1 m/s, as the open-loop manoeuvres).
    origin
        Start point (m,) [m]; ``None`` = the robot's initial output (set by the simulator).
    t_start
        Time [s] the ramp starts; before it ``y_d = origin``, ``ẏ_d = 0``.

    Example
    -------
    >>> Ramp(direction=(3.0, 4.0), origin=(0.0, 0.0)).direction
    (0.6, 0.8)
    """

    direction: tuple[float, ...]
    slope: float = 1.0  # paper §5: a ramp of slope 1 m/s
    origin: tuple[float, ...] | None = None  # paper §5: from the initial output
    t_start: float = 0.0

    def __post_init__(self) -> None:
        d = as_array(self.direction, "direction", (None,))
        norm = float(np.linalg.norm(d))
        if d.size == 0 or norm == 0.0:
            raise InvalidInput(f"direction = {d!r}, expected a non-zero vector",
                               name="direction", value=d)
        object.__setattr__(self, "direction", tuple(float(x) for x in d / norm))
        object.__setattr__(self, "slope", positive(self.slope, "slope", strict=False))
        object.__setattr__(self, "origin", _origin(self.origin, "origin", d.size))
        object.__setattr__(self, "t_start", _time(self.t_start, "t_start"))

    @classmethod
    def from_angle(cls, theta: float, slope: float = 1.0, *, origin: ArrayLike | None = None,
                   t_start: float = 0.0) -> Ramp:
        """Build a planar ramp along ``(cos θ, sin θ)``; ``theta`` [rad]."""
        th = _time(theta, "theta")
        return cls((math.cos(th), math.sin(th)), slope, origin, t_start)  # type: ignore[arg-type]

    @property
    def m(self) -> int:
        """Output dimension."""
        return len(self.direction)

    def _unit(self) -> FloatArray:
        return np.asarray(self.direction)

    def __call__(self, t: float) -> tuple[FloatArray, FloatArray]:
        """``y_d`` (m,) [m] and ``ẏ_d`` (m,) [m/s] at time ``t`` [s]."""
        start = self._start()
        tau = t - self.t_start
        if tau < 0.0:
            return start, np.zeros(self.m)
        d = self._unit()
        return start + self.slope * tau * d, self.slope * d

    def sample(self, t: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``(Y_d (N, m), Ẏ_d (N, m))`` at the times ``t`` (N,): :meth:`__call__` vectorised.

        The same operations sample by sample (the same numbers, bit for bit), without the
        Python call per sample (the closed loop samples every Ts).

        Raises
        ------
        InvalidInput
            A non-finite sample (an overflowing ramp).
        """
        times = as_array(t, "t", (None,))
        start, d = self._start(), self._unit()
        tau = times - self.t_start
        before = (tau < 0.0)[:, None]
        Y = np.where(before, start, start + (self.slope * tau)[:, None] * d)
        V = np.where(before, 0.0, np.broadcast_to(self.slope * d, Y.shape))
        if not (np.isfinite(Y).all() and np.isfinite(V).all()):
            raise InvalidInput(f"reference {self!r} is not finite over t = [{times.min():g}, "
                               f"{times.max():g}] s", name="reference", value=None)
        return Y, V


@dataclasses.dataclass(frozen=True)
class Step(_StraightPath):
    """A position step: ``y_d(t) = origin + amplitude`` for ``t ≥ t_step``, ``origin`` before.

    The rate ``ẏ_d`` is zero (the step's derivative is an impulse: no feed-forward).

    Parameters
    ----------
    amplitude
        Step size (m,) [m], not zero.
    t_step
        Time [s] of the step.
    origin
        Start point (m,) [m]; ``None`` = the robot's initial output (set by the simulator).

    Example
    -------
    >>> Step(amplitude=(0.1, 0.0), origin=(0.0, 0.0))(0.0)[0].tolist()
    [0.1, 0.0]
    """

    amplitude: tuple[float, ...]
    t_step: float = 0.0
    origin: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        a = as_array(self.amplitude, "amplitude", (None,))
        if a.size == 0 or not np.any(a != 0.0):
            raise InvalidInput(f"amplitude = {a!r}, expected a non-zero vector",
                               name="amplitude", value=a)
        object.__setattr__(self, "amplitude", tuple(float(x) for x in a))
        object.__setattr__(self, "t_step", _time(self.t_step, "t_step"))
        object.__setattr__(self, "origin", _origin(self.origin, "origin", a.size))

    @property
    def m(self) -> int:
        """Output dimension."""
        return len(self.amplitude)

    def _unit(self) -> FloatArray:
        a = np.asarray(self.amplitude)
        return a / np.linalg.norm(a)

    def __call__(self, t: float) -> tuple[FloatArray, FloatArray]:
        """``y_d`` (m,) [m] and ``ẏ_d = 0`` (m,) at time ``t`` [s]."""
        y = self._start()
        if t >= self.t_step:
            y = y + np.asarray(self.amplitude)
        return y, np.zeros(self.m)


@dataclasses.dataclass(frozen=True)
class Trajectory(Reference):
    """Any trajectory given by its position ``y_d(t)``, and optionally its rate ``ẏ_d(t)``.

    Parameters
    ----------
    position
        ``position(t) -> (m,)`` [m].
    velocity
        ``velocity(t) -> (m,)`` [m/s]; ``None`` = central finite difference of ``position``.
    fd_step
        Time step [s] of the finite difference.

    Example
    -------
    >>> circle = Trajectory(lambda t: 0.2 * np.array([np.cos(t), np.sin(t)]))
    >>> np.round(circle(0.0)[1], 6).tolist()
    [0.0, 0.2]
    """

    position: Callable[[float], ArrayLike]
    velocity: Callable[[float], ArrayLike] | None = None
    fd_step: float = 1e-6

    def __post_init__(self) -> None:
        if not callable(self.position):
            raise InvalidInput(f"position = {self.position!r}, expected a function of t",
                               name="position", value=self.position)
        if self.velocity is not None and not callable(self.velocity):
            raise InvalidInput(f"velocity = {self.velocity!r}, expected a function of t or None",
                               name="velocity", value=self.velocity)
        object.__setattr__(self, "fd_step", positive(self.fd_step, "fd_step"))

    def __call__(self, t: float) -> tuple[FloatArray, FloatArray]:
        """``y_d`` (m,) [m] and ``ẏ_d`` (m,) [m/s] at time ``t`` [s]."""
        y = np.asarray(self.position(t), dtype=np.float64)
        if self.velocity is not None:
            return y, np.asarray(self.velocity(t), dtype=np.float64)
        h = self.fd_step
        ahead = np.asarray(self.position(t + h), dtype=np.float64)
        behind = np.asarray(self.position(t - h), dtype=np.float64)
        return y, (ahead - behind) / (2.0 * h)


@dataclasses.dataclass(frozen=True)
class _Function(Reference):
    """A plain callable ``f(t) -> (y_d, ẏ_d)`` seen as a :class:`Reference`."""

    fun: Callable[[float], tuple[ArrayLike, ArrayLike]]

    def __call__(self, t: float) -> tuple[FloatArray, FloatArray]:
        return self.fun(t)  # type: ignore[return-value]  # checked by Reference.sample


def as_reference(reference: Reference | Callable[[float], Any]) -> Reference:
    """Return ``reference`` as a :class:`Reference`.

    A plain callable ``f(t) -> (y_d, ẏ_d)`` is wrapped; a :class:`Reference` is returned as is.

    Raises
    ------
    InvalidInput
        ``reference`` is not callable.

    Example
    -------
    >>> ref = as_reference(lambda t: (np.array([t, 0.0]), np.array([1.0, 0.0])))
    >>> ref.sample([0.0, 0.5])[0].tolist()
    [[0.0, 0.0], [0.5, 0.0]]
    """
    if isinstance(reference, Reference):
        return reference
    if not callable(reference):
        raise InvalidInput(
            f"reference = {reference!r}, expected a Ramp, Step, Trajectory or a function "
            "t -> (y_d, ydot_d)", name="reference", value=reference,
        )
    return _Function(reference)


__all__ = ["Ramp", "Reference", "Step", "Trajectory", "as_reference", "polyline_distance"]
