"""Fixed-order SISO transfer-function block."""

from __future__ import annotations

from typing import Any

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


class TransferFunctionBlock(TunableBlock):
    """Fixed-order SISO transfer function (b_m s^m + ... + b_0) / (s^n + ... + a_1 s + a_0).

    Realised in controllable canonical form. Parameters ``a0 .. a{n-1}`` then ``b0 .. b{m}``.

    Parameters
    ----------
    name
        Block name.
    input, output
        Signal names.
    order
        Denominator degree n >= 1.
    n_zeros
        Numerator degree m, 0 <= m <= n (default n: biproper).
    num, den
        Optional initial coefficients in descending powers (den monic, length n + 1; num
        length m + 1). Default: den = (s + 1)^n, num = 1.
    lower, upper
        Bounds of the parameters (default unbounded).

    Example
    -------
    >>> k = TransferFunctionBlock("F", "e", "u", order=1, n_zeros=0, num=[2.0], den=[1.0, 3.0])
    >>> k.param_names, round(float(k.system()(0).real), 6)
    (('F.a0', 'F.b0'), 0.666667)
    """

    def __init__(self, name: str, input: str, output: str, *, order: int,
                 n_zeros: int | None = None, num: ArrayLike | None = None,
                 den: ArrayLike | None = None, lower: ArrayLike = -np.inf,
                 upper: ArrayLike = np.inf) -> None:
        name = _check_name(name)
        if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 1:
            raise InvalidInput(f"{name}: order = {order!r}, expected an integer >= 1",
                               name="order", value=order)
        n = int(order)
        m = n if n_zeros is None else int(n_zeros)
        if not 0 <= m <= n:
            raise InvalidInput(f"{name}: n_zeros = {n_zeros!r}, expected 0 <= n_zeros <= "
                               f"order = {n} (a proper transfer function)", name="n_zeros",
                               value=n_zeros)
        d0 = (np.poly(-np.ones(n)) if den is None else as_array(den, f"{name}.den", (n + 1,)))
        if d0[0] != 1.0:
            raise InvalidInput(f"{name}.den = {d0.tolist()}, expected a monic denominator "
                               "(leading coefficient 1)", name=f"{name}.den", value=d0)
        n0 = (np.r_[np.zeros(m), 1.0] if num is None
              else as_array(num, f"{name}.num", (m + 1,)))
        pn = tuple([f"{name}.a{i}" for i in range(n)] + [f"{name}.b{i}" for i in range(m + 1)])
        x0 = np.r_[d0[::-1][:n], n0[::-1]]
        lo, hi = _bounds(lower, upper, x0, pn, name)
        super().__init__(name, _names(input, f"{name}.input", 1),
                         _names(output, f"{name}.output", 1), pn, x0, lo, hi, n)
        object.__setattr__(self, "n_zeros", m)

    def matrices(self, x: NDArray[Any]) -> Matrices:  # noqa: D102
        n, m = self.n_states, self.n_zeros  # type: ignore[attr-defined]
        dt = np.result_type(x, float)
        a = x[:n]
        b = np.zeros(n + 1, dtype=dt)
        b[: m + 1] = x[n:]
        A = np.zeros((n, n), dtype=dt)
        A[: n - 1, 1:] = np.eye(n - 1)
        A[n - 1, :] = -a
        B = np.zeros((n, 1), dtype=dt)
        B[n - 1, 0] = 1.0
        C = (b[:n] - b[n] * a)[None, :]
        D = np.array([[b[n]]], dtype=dt)
        return A, B, C, D


__all__ = ["TransferFunctionBlock"]
