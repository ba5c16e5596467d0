"""Which allocator did the caller mean: the one resolver of every simulation entry point.

:func:`~overact_pin.open_loop.evaluate_open_loop`,
:func:`~overact_pin.closed_loop.simulate_closed_loop` and
:func:`~overact_pin.kinematic.simulate_kinematic` all accept the same three forms, with the same
rules and messages:

- an :class:`~overact_pin.allocators.base.Allocator` built for the robot (same n and m; and the
  caller's sampling period, when the caller fixes one);
- a registry name (``"ekf"``, ``"pinv"``...), built with its default parameters;
- a parameter dataclass (``EKFParams(...)``, ``DLSParams(...)``), built as the allocator that
  takes it.

A simulation that only calls ``reset``/``step`` (the closed loop) may also accept any object with
``reset``, ``step`` and ``ts`` (``protocol=True``), e.g. a test double.

Example
-------
>>> from overact_pin import Robot
>>> from overact_pin.allocators import EKFParams
>>> resolve_allocator(Robot.planar_3r(), EKFParams(kappa=False)).name
'ekf'
"""

from __future__ import annotations

from typing import Any

from ..exceptions import InvalidInput, UnknownName
from ..robot import Robot
from .base import DEFAULT_TS, Allocator, AllocatorParams

__all__ = ["allocator_name_for", "resolve_allocator"]


def allocator_name_for(params: AllocatorParams) -> str:
    """Return the registry name of the allocator that takes parameters of ``type(params)``.

    Raises
    ------
    UnknownName
        No registered allocator takes this parameter type.

    Examples
    --------
    >>> from overact_pin.allocators import DLSParams
    >>> allocator_name_for(DLSParams())
    'dls'
    """
    from . import allocator_class, available_allocators

    names = available_allocators()
    for name in names:
        if allocator_class(name).Params is type(params):
            return name
    raise UnknownName(
        f"no allocator takes parameters of type {type(params).__name__}; allocators: "
        f"{', '.join(names)}", name=type(params).__name__, valid=names,
    )


def resolve_allocator(robot: Robot, spec: Any, *, ts: float | None = None,
                      name: str = "allocator", protocol: bool = False,
                      backend: str | None = None) -> Allocator:
    """Return the allocator that ``spec`` names for ``robot``.

    Parameters
    ----------
    robot
        The robot the allocator must be built for.
    spec
        An :class:`Allocator`, a registry name or a parameter dataclass (see the module
        docstring).
    ts
        The sampling period [s] the caller runs at: an allocator instance must have it, a name
        or parameters are built with it; ``None`` = the allocator's own (``DEFAULT_TS`` when
        built here).
    name
        The caller's parameter name, used in error messages.
    protocol
        Also accept an object with ``reset``, ``step`` and ``ts`` that is not an
        :class:`Allocator` (returned as is, after the n/m check when it has ``n``/``m``).
    backend
        Backend of an allocator built here (``"numba"``, ``"numpy"``, ``None``: numba where
        it imports); an allocator instance keeps its own.

    Returns
    -------
    Allocator
        ``spec`` itself when it is an allocator, otherwise a new one.

    Raises
    ------
    InvalidInput
        ``spec`` has none of the accepted forms, or is an allocator for other dimensions or
        another sampling period.
    UnknownName
        An unknown registry name or parameter type (the message lists the valid ones).

    Examples
    --------
    >>> from overact_pin import Robot
    >>> robot = Robot.planar_3r()
    >>> resolve_allocator(robot, "pinv", ts=0.02).ts
    0.02
    """
    from . import make_allocator

    if isinstance(spec, str):
        return make_allocator(spec, robot, ts=DEFAULT_TS if ts is None else ts,
                              backend=backend)
    if isinstance(spec, AllocatorParams):
        return make_allocator(allocator_name_for(spec), robot,
                              ts=DEFAULT_TS if ts is None else ts, params=spec, backend=backend)
    duck = protocol and all(hasattr(spec, a) for a in ("reset", "step", "ts"))
    if not (isinstance(spec, Allocator) or duck):
        raise InvalidInput(
            f"{name} = {spec!r}, expected an Allocator, an allocator name (e.g. 'ekf') or a "
            f"parameter dataclass (e.g. EKFParams); got a {type(spec).__name__}",
            name=name, value=spec,
        )
    a_n, a_m = getattr(spec, "n", robot.n), getattr(spec, "m", robot.m)
    if (a_n, a_m) != (robot.n, robot.m):
        raise InvalidInput(
            f"{name} is built for a robot with n = {a_n}, m = {a_m}; robot {robot.name!r} has "
            f"n = {robot.n}, m = {robot.m}", name=name, value=(a_n, a_m),
        )
    if ts is not None and spec.ts != ts:
        raise InvalidInput(f"allocator ts = {spec.ts} s differs from the suite's ts = {ts} s",
                           name="ts", value=spec.ts)
    return spec
