"""PI and PID blocks (the PID with its derivative filter fixed or tuned)."""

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


class PI(TunableBlock):
    """PI controller K(s) = kp + ki / s (SISO, realised as x' = e, u = ki x + kp e).

    Parameters
    ----------
    name
        Block name; parameters ``name.kp``, ``name.ki``.
    input, output
        Signal names.
    kp, ki
        Initial gains.
    lower, upper
        Bounds of (kp, ki) (default (0, inf): a positive PI).

    Example
    -------
    >>> PI("K", "e", "u", kp=1.0, ki=3.0).system().D.item()
    1.0
    """

    def __init__(self, name: str, input: str, output: str, *, kp: float = 1.0,
                 ki: float = 1.0, lower: ArrayLike = (0.0, 0.0),
                 upper: ArrayLike = (np.inf, np.inf)) -> None:
        name = _check_name(name)
        pn = (f"{name}.kp", f"{name}.ki")
        x0 = as_array([kp, ki], f"{name} initial gains", (2,))
        lo, hi = _bounds(lower, upper, x0, pn, name)
        super().__init__(name, _names(input, f"{name}.input", 1),
                         _names(output, f"{name}.output", 1), pn, x0, lo, hi, 1)

    def matrices(self, x: NDArray[Any]) -> Matrices:  # noqa: D102
        kp, ki = x[0], x[1]
        z = np.zeros((1, 1), dtype=np.result_type(x, float))
        return z, z + 1.0, z + ki, z + kp


class PID(TunableBlock):
    """Filtered PID K(s) = kp + ki / s + kd s / (tf s + 1) (SISO).

    Realised with an integrator state and a filter state x2' = (e - x2) / tf:
    A = diag(0, -1/tf), B = (1, 1/tf), C = (ki, -kd/tf), D = kp + kd/tf.

    Parameters
    ----------
    name
        Block name; parameters ``kp, ki, kd`` (and ``tf`` when ``tune_filter``).
    input, output
        Signal names.
    kp, ki, kd
        Initial gains.
    tf
        Derivative filter time constant [s] (> 0): fixed, or the initial value when tuned.
    tune_filter
        Also tune ``tf``.
    lower, upper
        Bounds of the parameters in order (default: gains >= 0, tf >= tf / 100).

    Notes
    -----
    A tuned filter always runs to its lower bound: the filter only costs phase, so the
    optimum is the improper ideal PID. With the former default bound tf >= 1e-6 s the paper's
    problem ended at tf = 1e-6 (a closed-loop pole at -1e6 rad/s, kd / tf ~ 1e6), where the
    exact H-infinity norms of slycot and of the Bruinsma–Steinbuch iteration disagreed by 1e-6
    and the certification refused the design. The default is now two decades below the
    initial value; give ``lower`` for another (the achievable gamma keeps improving as it is
    lowered).

    Example
    -------
    >>> k = PID("K", "e", "u", kp=1.0, ki=2.0, kd=0.5, tf=0.01)
    >>> complex(k.system()(2j)).imag.round(4)
    -0.0002
    """

    def __init__(self, name: str, input: str, output: str, *, kp: float = 1.0,
                 ki: float = 1.0, kd: float = 0.0, tf: float = 0.01,
                 tune_filter: bool = False, lower: ArrayLike | None = None,
                 upper: ArrayLike | None = None) -> None:
        name = _check_name(name)
        tf0 = float(tf)
        if not (np.isfinite(tf0) and tf0 > 0.0):
            raise InvalidInput(f"{name}: tf = {tf!r}, expected a finite filter time constant "
                               "> 0 [s] (a PID without filter is improper)", name="tf",
                               value=tf)
        pn = tuple(f"{name}.{k}" for k in ("kp", "ki", "kd", "tf")[: 4 if tune_filter else 3])
        x0 = as_array([kp, ki, kd, tf0][: len(pn)], f"{name} initial gains", (len(pn),))
        dlo = [0.0, 0.0, 0.0, tf0 / 100.0][: len(pn)]
        lo, hi = _bounds(dlo if lower is None else lower,
                         np.inf if upper is None else upper, x0, pn, name)
        super().__init__(name, _names(input, f"{name}.input", 1),
                         _names(output, f"{name}.output", 1), pn, x0, lo, hi, 2)
        object.__setattr__(self, "tf_fixed", tf0)

    def matrices(self, x: NDArray[Any]) -> Matrices:  # noqa: D102
        kp, ki, kd = x[0], x[1], x[2]
        tf = x[3] if self.n_params == 4 else self.tf_fixed  # type: ignore[attr-defined]
        dt = np.result_type(x, float)
        a = np.array([[0.0, 0.0], [0.0, -1.0 / tf]], dtype=dt)
        b = np.array([[1.0], [1.0 / tf]], dtype=dt)
        c = np.array([[ki, -kd / tf]], dtype=dt)
        d = np.array([[kp + kd / tf]], dtype=dt)
        return a, b, c, d


__all__ = ["PI", "PID"]
