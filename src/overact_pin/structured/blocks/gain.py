"""Static gain block: full, diagonal, or with fixed entries."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..._validation import as_array
from ...exceptions import InvalidInput
from .base import (
    FloatArray,
    Matrices,
    TunableBlock,
    _bounds,
    _check_name,
    _names,
    _no_params,
)


class Gain(TunableBlock):
    """Static gain D (l, m), full, diagonal, or with some entries fixed.

    Parameters
    ----------
    name
        Block name.
    inputs, outputs
        Signal names, m inputs and l outputs.
    initial
        (l, m) initial gain (default identity-like: ones on the diagonal, zeros elsewhere).
    structure
        ``"full"`` (every entry free) or ``"diagonal"`` (off-diagonal entries fixed at 0).
    fixed
        Optional (l, m) boolean mask of entries held at their ``initial`` value.
    lower, upper
        Bounds of the free entries (scalars or one value per free entry).

    Example
    -------
    >>> g = Gain("D", ["a", "b"], ["u1", "u2"], structure="diagonal")
    >>> g.param_names
    ('D[0,0]', 'D[1,1]')
    """

    def __init__(self, name: str, inputs: str | Sequence[str], outputs: str | Sequence[str], *,
                 initial: ArrayLike | None = None, structure: str = "full",
                 fixed: ArrayLike | None = None, lower: ArrayLike = -np.inf,
                 upper: ArrayLike = np.inf) -> None:
        name = _check_name(name)
        ins, outs = _names(inputs, f"{name}.inputs"), _names(outputs, f"{name}.outputs")
        shape = (len(outs), len(ins))
        d0 = (np.eye(*shape) if initial is None
              else as_array(initial, f"{name}.initial", shape))
        if structure not in ("full", "diagonal"):
            raise InvalidInput(f"{name}: structure = {structure!r}, expected 'full' or "
                               "'diagonal'", name="structure", value=structure)
        free = np.ones(shape, dtype=bool)
        if structure == "diagonal":
            free = np.eye(*shape, dtype=bool)
            if np.any(d0[~free] != 0.0):
                raise InvalidInput(f"{name}: a diagonal gain needs zero off-diagonal initial "
                                   "entries", name=name, value=d0)
        if fixed is not None:
            mask = np.asarray(fixed)
            if mask.shape != shape or mask.dtype != bool:
                raise InvalidInput(f"{name}.fixed has shape {mask.shape} and dtype "
                                   f"{mask.dtype}, expected a boolean mask of shape {shape}",
                                   name=f"{name}.fixed", value=mask.shape)
            free &= ~mask
        idx = np.argwhere(free)
        if idx.size == 0:
            raise _no_params(name)
        pn = tuple(f"{name}[{i},{j}]" for i, j in idx)
        x0 = d0[free].copy()
        lo, hi = _bounds(lower, upper, x0, pn, name)
        super().__init__(name, ins, outs, pn, x0, lo, hi, 0)
        object.__setattr__(self, "base", d0)
        object.__setattr__(self, "free", free)

    def matrices(self, x: NDArray[Any]) -> Matrices:  # noqa: D102 - documented on the base
        base: FloatArray = self.base  # type: ignore[attr-defined]
        d = base.astype(np.result_type(base, x))
        d[self.free] = x  # type: ignore[attr-defined]
        m, ll = len(self.inputs), len(self.outputs)
        return np.zeros((0, 0)), np.zeros((0, m)), np.zeros((ll, 0)), d


__all__ = ["Gain"]
