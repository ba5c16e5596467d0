"""The base of the tunable blocks: names, bounds, the Jacobian, the python-control system.

:class:`TunableBlock` is abstract: a member implements :meth:`TunableBlock.matrices`. The
helpers here check names and bounds for every member, and realise a SISO transfer function
(:func:`_canonical`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..._validation import as_array
from ...exceptions import InvalidInput

FloatArray = NDArray[np.float64]
Matrices = tuple[NDArray[Any], NDArray[Any], NDArray[Any], NDArray[Any]]

_COMPLEX_STEP = 1e-30
_CENTRAL_STEP = 1e-6


def _names(x: str | Sequence[str], what: str, size: int | None = None) -> tuple[str, ...]:
    names = (x,) if isinstance(x, str) else tuple(x)
    if not names or not all(isinstance(n, str) and n for n in names):
        raise InvalidInput(f"{what} = {x!r}, expected a non-empty signal name or list of names",
                           name=what, value=x)
    if len(set(names)) != len(names):
        raise InvalidInput(f"{what} = {list(names)} repeats a signal name", name=what, value=x)
    if size is not None and len(names) != size:
        raise InvalidInput(f"{what} has {len(names)} names, expected {size}", name=what,
                           value=x)
    return names


def _bounds(lower: ArrayLike, upper: ArrayLike, initial: FloatArray, names: Sequence[str],
            block: str) -> tuple[FloatArray, FloatArray]:
    p = initial.size
    lo = np.broadcast_to(as_array(lower, f"{block}.lower", finite=False), (p,)).astype(float)
    hi = np.broadcast_to(as_array(upper, f"{block}.upper", finite=False), (p,)).astype(float)
    for i, n in enumerate(names):
        if np.isnan(lo[i]) or np.isnan(hi[i]) or not lo[i] < hi[i]:
            raise InvalidInput(
                f"parameter {n}: bounds [{lo[i]:g}, {hi[i]:g}] are contradictory, expected "
                "lower < upper", name=n, value=(float(lo[i]), float(hi[i])))
        if not lo[i] <= initial[i] <= hi[i]:
            raise InvalidInput(
                f"parameter {n}: initial value {initial[i]:g} is outside its bounds "
                f"[{lo[i]:g}, {hi[i]:g}]", name=n, value=float(initial[i]))
    return lo.copy(), hi.copy()


@dataclass(frozen=True, eq=False)
class TunableBlock(ABC):
    """Base class: a named block with tunable parameters (not used directly).

    Attributes
    ----------
    name
        Readable name; parameter names are ``f"{name}.{local}"``.
    inputs, outputs
        Signal names (m,) and (l,).
    param_names
        (p,) full parameter names.
    initial, lower, upper
        (p,) initial value and bounds (``-inf`` / ``inf`` allowed).
    n_states
        Order n of the realisation.
    complex_step
        True when :meth:`matrices` is analytic and accepts complex parameters.
    """

    name: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    param_names: tuple[str, ...]
    initial: FloatArray
    lower: FloatArray
    upper: FloatArray
    n_states: int
    complex_step: bool = field(default=True)

    @property
    def n_params(self) -> int:
        """Number p of tunable parameters."""
        return len(self.param_names)

    @abstractmethod
    def matrices(self, x: NDArray[Any]) -> Matrices:
        """Return (A (n, n), B (n, m), C (l, n), D (l, m)) for the parameters ``x`` (p,)."""

    def jacobian(self, x: FloatArray) -> Matrices:
        """Return (dA (p, n, n), dB (p, n, m), dC (p, l, n), dD (p, l, m)) at ``x``."""
        p = self.n_params
        out: list[list[NDArray[Any]]] = [[], [], [], []]
        for k in range(p):
            if self.complex_step:
                xc = x.astype(complex)
                xc[k] += 1j * _COMPLEX_STEP
                mats = [np.imag(m) / _COMPLEX_STEP for m in self.matrices(xc)]
            else:
                h = _CENTRAL_STEP * max(1.0, abs(float(x[k])))
                xp, xm = x.copy(), x.copy()
                xp[k] += h
                xm[k] -= h
                mats = [(np.asarray(a, float) - np.asarray(b, float)) / (2 * h)
                        for a, b in zip(self.matrices(xp), self.matrices(xm), strict=True)]
            for i in range(4):
                out[i].append(mats[i])
        n, m, ll = self.n_states, len(self.inputs), len(self.outputs)
        shapes = [(n, n), (n, m), (ll, n), (ll, m)]
        res = tuple(np.array(o, dtype=float).reshape((p, *s)) for o, s in zip(out, shapes,
                                                                               strict=True))
        return res  # type: ignore[return-value]

    def system(self, x: ArrayLike | None = None) -> control.StateSpace:
        """Return the block at ``x`` (default: ``initial``) as a named python-control system."""
        xv = self.initial if x is None else as_array(x, f"{self.name} parameters",
                                                     (self.n_params,))
        a, b, c, d = (np.asarray(m, dtype=float) for m in self.matrices(xv))
        return control.ss(a, b, c, d, inputs=list(self.inputs), outputs=list(self.outputs),
                          name=self.name)

    def values(self, x: ArrayLike) -> dict[str, float]:
        """Map ``x`` (p,) to ``{parameter name: value}``."""
        xv = as_array(x, f"{self.name} parameters", (self.n_params,))
        return {n: float(v) for n, v in zip(self.param_names, xv, strict=True)}


def _check_name(name: str) -> str:
    if not isinstance(name, str) or not name:
        raise InvalidInput(f"block name = {name!r}, expected a non-empty string", name="name",
                           value=name)
    return name


def _no_params(name: str) -> InvalidInput:
    return InvalidInput(f"block {name!r} has no tunable parameter (every entry is fixed); use a "
                        "fixed python-control system instead", name=name, value=0)



def _canonical(num: FloatArray, den: FloatArray) -> Matrices:
    """Realise a proper SISO num / den (den monic) in controllable canonical form."""
    n = den.size - 1
    b = np.zeros(n + 1)
    b[n + 1 - num.size:] = num
    a = den[1:][::-1]  # a0 .. a_{n-1}
    bb = b[::-1]  # b0 .. bn
    A = np.zeros((n, n))
    if n:
        A[: n - 1, 1:] = np.eye(n - 1)
        A[n - 1, :] = -a
    B = np.zeros((n, 1))
    if n:
        B[n - 1, 0] = 1.0
    C = (bb[:n] - bb[n] * a)[None, :]
    return A, B, C, np.array([[bb[n]]])



__all__ = ["FloatArray", "Matrices", "TunableBlock"]
