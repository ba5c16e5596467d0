"""Scalar real parameters inside a fixed expression (e.g. a filter a / (s + a))."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..._validation import as_array
from ...exceptions import InvalidInput
from .base import (
    Matrices,
    TunableBlock,
    _bounds,
    _canonical,
    _check_name,
    _names,
    _no_params,
)


@dataclass(frozen=True)
class RealParameter:
    """A scalar real tunable parameter for use in an :class:`ExpressionBlock`.

    Parameters
    ----------
    name
        Readable name.
    initial
        Initial value.
    lower, upper
        Bounds (lower < upper, initial inside).

    Example
    -------
    >>> RealParameter("a", 2.0, lower=0.1).upper
    inf
    """

    name: str
    initial: float
    lower: float = -np.inf
    upper: float = np.inf

    def __post_init__(self) -> None:
        _check_name(self.name)
        x0 = as_array([self.initial], f"{self.name}.initial")
        _bounds(self.lower, self.upper, x0, (self.name,), self.name)


class ExpressionBlock(TunableBlock):
    """A fixed expression of scalar parameters, e.g. the filter a / (s + a).

    Parameters
    ----------
    name
        Block name.
    inputs, outputs
        Signal names.
    parameters
        The :class:`RealParameter` s, in the order ``builder`` takes them.
    builder
        ``builder(*values)`` returns ``(num, den)`` (SISO polynomial coefficients, descending,
        proper) or ``(A, B, C, D)``. Its derivatives are taken by central differences.

    Example
    -------
    >>> a = RealParameter("a", 2.0, lower=0.1)
    >>> f = ExpressionBlock("F", "u", "uf", [a], lambda a: ([a], [1.0, a]))
    >>> round(float(f.system()(0).real), 6), f.param_names
    (1.0, ('F.a',))
    """

    def __init__(self, name: str, inputs: str | Sequence[str], outputs: str | Sequence[str],
                 parameters: Sequence[RealParameter],
                 builder: Callable[..., tuple[Any, ...]]) -> None:
        name = _check_name(name)
        ins, outs = _names(inputs, f"{name}.inputs"), _names(outputs, f"{name}.outputs")
        params = list(parameters)
        if not params:
            raise _no_params(name)
        if not callable(builder):
            raise InvalidInput(f"{name}: builder = {builder!r} is not callable",
                               name="builder", value=builder)
        object.__setattr__(self, "builder", builder)
        x0 = np.array([p.initial for p in params], dtype=float)
        object.__setattr__(self, "_shape", (len(outs), len(ins)))
        a, b, c, d = self._build(x0)
        if d.shape != (len(outs), len(ins)):
            raise InvalidInput(f"{name}: builder gives a {d.shape[0]}x{d.shape[1]} system, "
                               f"expected {len(outs)}x{len(ins)} (outputs x inputs)",
                               name=name, value=d.shape)
        super().__init__(name, ins, outs, tuple(f"{name}.{p.name}" for p in params), x0,
                         np.array([p.lower for p in params], dtype=float),
                         np.array([p.upper for p in params], dtype=float), a.shape[0],
                         complex_step=False)

    def _build(self, x: NDArray[Any]) -> Matrices:
        out = self.builder(*[float(v) for v in np.real(x)])  # type: ignore[attr-defined]
        if len(out) == 2:
            num, den = (np.atleast_1d(np.asarray(v, dtype=float)) for v in out)
            if den.size < num.size or den[0] == 0.0:
                raise InvalidInput(f"{self.name}: builder gives num = {num.tolist()}, den = "
                                   f"{den.tolist()}, expected a proper transfer function",
                                   name=self.name, value=(num, den))
            return _canonical(num / den[0], den / den[0])
        if len(out) == 4:
            a, b, c, d = (np.atleast_2d(np.asarray(v, dtype=float)) for v in out)
            n = 0 if a.size == 0 else a.shape[0]
            return (a.reshape(n, n), b.reshape(n, -1), c.reshape(-1, n), d)
        raise InvalidInput(f"{self.name}: builder must return (num, den) or (A, B, C, D), got "
                           f"{len(out)} items", name=self.name, value=len(out))

    def matrices(self, x: NDArray[Any]) -> Matrices:  # noqa: D102
        return self._build(x)


__all__ = ["ExpressionBlock", "RealParameter"]
