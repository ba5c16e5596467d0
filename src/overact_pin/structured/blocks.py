"""Tunable blocks: fixed-structure controllers that map a parameter vector to a state space.

Every block has named input and output signals, ``p`` real parameters with readable names,
bounds and an initial value, and maps a parameter vector ``x`` (p,) to state-space matrices
``(A, B, C, D)`` with plain numpy (:meth:`TunableBlock.matrices`, used in the tuner's hot loop)
or to a python-control ``StateSpace`` with named signals (:meth:`TunableBlock.system`).

The members: :class:`Gain` (static, any shape, full / diagonal / fixed entries), :class:`PI`,
:class:`PID` (derivative filter fixed or tuned), :class:`TransferFunctionBlock` (fixed order,
SISO), :class:`StateSpaceBlock` (n states, any I/O size) and :class:`ExpressionBlock`
(a fixed expression of scalar :class:`RealParameter` s, e.g. a filter a / (s + a)).

Derivatives of the matrices with respect to the parameters (:meth:`TunableBlock.jacobian`) come
from the complex step for the built-in blocks (exact to rounding: their matrices are analytic
in x) and from central differences for :class:`ExpressionBlock`, whose user function may not
accept complex numbers.

Example
-------
>>> k = PI("K", "e", "u", kp=2.0, ki=1.0)
>>> k.param_names, round(float(k.system(k.initial)(1j).real), 6)
(('K.kp', 'K.ki'), 2.0)
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import as_array
from ..exceptions import InvalidInput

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
class TunableBlock:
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

    def matrices(self, x: NDArray[Any]) -> Matrices:
        """Return (A (n, n), B (n, m), C (l, n), D (l, m)) for the parameters ``x`` (p,)."""
        raise NotImplementedError  # pragma: no cover - every member overrides it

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
        Bounds of the parameters in order (default: gains >= 0, tf in (1e-6, inf)).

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
        dlo = [0.0, 0.0, 0.0, 1e-6][: len(pn)]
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


__all__ = [
    "PI",
    "PID",
    "ExpressionBlock",
    "Gain",
    "RealParameter",
    "StateSpaceBlock",
    "TransferFunctionBlock",
    "TunableBlock",
]
