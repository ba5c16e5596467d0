"""Allocator parameters: the frozen, validated dataclass every allocator's parameters derive from.

:class:`AllocatorParams` is the base (``replace``, ``resolve`` for per-robot defaults, the tuner's
``tunable`` fields, ``to_dict``); :func:`make_params` builds an allocator's parameters from a
dataclass and keyword overrides, naming unknown fields.

Example
-------
>>> from overact_pin.allocators import DLS, make_params
>>> make_params(DLS, None, {"damping": 0.05}).damping
0.05
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any

from ..exceptions import InvalidInput, UnknownName
from ..robot import Robot
from .tunable import TunableParameter

if TYPE_CHECKING:
    from .base import Allocator

__all__ = ["AllocatorParams", "NoParams", "make_params"]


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
