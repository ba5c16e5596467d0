"""Fixed-order state-space block (n states, any input / output size)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..._validation import as_array
from ...exceptions import InvalidInput
from .base import (
    Matrices,
    TunableBlock,
    _bounds,
    _check_name,
    _names,
)


class StateSpaceBlock(TunableBlock):
    """Fixed-order state space with every entry of A, B, C (and D) free.

    Parameters
    ----------
    name
        Block name; parameters ``name.A[i,j]``, ``name.B[i,j]``, ...
    inputs, outputs
        Signal names (m inputs, l outputs).
    n_states
        Order n >= 1.
    feedthrough
        Tune D as well (otherwise D = 0).
    initial
        Optional python-control system (n states, l x m) or (A, B, C, D) to start from;
        default a stable A = -I, B, C zero-free small values.
    lower, upper
        Bounds (scalars or one per parameter).
    rng
        Seed of the default initial B and C (small random entries).

    Example
    -------
    >>> k = StateSpaceBlock("K", ["y1"], ["u1"], n_states=2)
    >>> k.n_params, k.system().nstates
    (9, 2)
    """

    def __init__(self, name: str, inputs: str | Sequence[str], outputs: str | Sequence[str], *,
                 n_states: int, feedthrough: bool = True, initial: Any = None,
                 lower: ArrayLike = -np.inf, upper: ArrayLike = np.inf,
                 rng: int | np.random.Generator | None = 0) -> None:
        name = _check_name(name)
        ins, outs = _names(inputs, f"{name}.inputs"), _names(outputs, f"{name}.outputs")
        if isinstance(n_states, bool) or not isinstance(n_states, (int, np.integer)) \
                or n_states < 1:
            raise InvalidInput(f"{name}: n_states = {n_states!r}, expected an integer >= 1",
                               name="n_states", value=n_states)
        n, m, ll = int(n_states), len(ins), len(outs)
        if initial is None:
            gen = np.random.default_rng(rng)
            mats = [-np.eye(n), 0.1 * gen.standard_normal((n, m)),
                    0.1 * gen.standard_normal((ll, n)), np.zeros((ll, m))]
        else:
            if isinstance(initial, control.LTI):
                sys = control.ss(initial)
                mats = [sys.A, sys.B, sys.C, sys.D]
            else:
                mats = list(initial)
            mats = [as_array(v, f"{name}.initial[{i}]", s) for i, (v, s) in enumerate(
                zip(mats, [(n, n), (n, m), (ll, n), (ll, m)], strict=True))]
        pn = ([f"{name}.A[{i},{j}]" for i in range(n) for j in range(n)]
              + [f"{name}.B[{i},{j}]" for i in range(n) for j in range(m)]
              + [f"{name}.C[{i},{j}]" for i in range(ll) for j in range(n)]
              + ([f"{name}.D[{i},{j}]" for i in range(ll) for j in range(m)]
                 if feedthrough else []))
        x0 = np.concatenate([v.ravel() for v in mats[: 4 if feedthrough else 3]])
        lo, hi = _bounds(lower, upper, x0, pn, name)
        super().__init__(name, ins, outs, tuple(pn), x0, lo, hi, n)
        object.__setattr__(self, "feedthrough", bool(feedthrough))

    def matrices(self, x: NDArray[Any]) -> Matrices:  # noqa: D102
        n, m, ll = self.n_states, len(self.inputs), len(self.outputs)
        i1, i2, i3 = n * n, n * n + n * m, n * n + n * m + ll * n
        A = x[:i1].reshape(n, n)
        B = x[i1:i2].reshape(n, m)
        C = x[i2:i3].reshape(ll, n)
        D = (x[i3:].reshape(ll, m) if self.feedthrough  # type: ignore[attr-defined]
             else np.zeros((ll, m), dtype=x.dtype))
        return A, B, C, D


__all__ = ["StateSpaceBlock"]
