"""Fixed components of a structured design: plants that vary over a set of models, and delays.

A fixed component is any python-control LTI system with named signals (a plant, a sensor, a
``control.summing_junction``), a :class:`ModelSet` (the same plant at several models: a list,
or a grid over named parameters, with a denser grid for the final certification), or a
:class:`Delay` (e^{-s tau}, exact on the frequency axis, Padé in the state-space checks).

Example
-------
>>> import control
>>> plants = ModelSet.grid(lambda t1, t2: control.tf([t1], [1.0, t2, 0.0], inputs="u",
...                        outputs="y"), {"t1": (8.0, 12.0), "t2": (8.0, 12.0)}, points=3)
>>> len(plants), len(plants.certify), plants.labels[0]
(9, 49, {'t1': 8.0, 't2': 8.0})
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
from numpy.typing import NDArray

from .._validation import as_array, positive, positive_int
from ..exceptions import InvalidInput

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class FixedMatrices:
    """A fixed component normalised for the interconnection (internal representation).

    Attributes
    ----------
    name
        Component name (for messages).
    inputs, outputs
        Signal names.
    A, B, C, D
        Per-model matrices, shapes (M, n, n), (M, n, m), (M, l, n), (M, l, m); M = 1 for a
        component that does not vary.
    tau
        Output delay [s] (0: none); A..D then hold its Padé approximation for state-space use.
    """

    name: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    A: FloatArray
    B: FloatArray
    C: FloatArray
    D: FloatArray
    tau: float = 0.0

    @property
    def n_models(self) -> int:
        """Number of models (1 for a constant component)."""
        return int(self.A.shape[0])


def _labels(sys: control.LTI, what: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    ins, outs = tuple(sys.input_labels), tuple(sys.output_labels)
    if len(set(ins)) != len(ins) or len(set(outs)) != len(outs):
        raise InvalidInput(f"{what}: repeated signal names in inputs {list(ins)} or outputs "
                           f"{list(outs)}", name=what, value=(ins, outs))
    return ins, outs


def _ss_matrices(sys: Any, what: str) -> tuple[FloatArray, ...]:
    if not isinstance(sys, control.LTI):
        raise InvalidInput(f"{what} = {sys!r} is not a python-control LTI system, a ModelSet, "
                           "a Delay or a tunable block", name=what, value=sys)
    if isinstance(sys, control.TransferFunction) and not all(
            np.all(np.isfinite(np.asarray(c, dtype=float)))
            for row in (*sys.num, *sys.den) for c in row):
        # checked before the conversion: slycot's td04ad does not return on NaN coefficients
        raise InvalidInput(f"{what}: the transfer function has non-finite coefficients (NaN "
                           "or inf)", name=what, value=sys)
    if isinstance(sys, control.TransferFunction) and not all(
            len(np.trim_zeros(d[j], "f")) >= len(np.trim_zeros(n[j], "f"))
            for n, d in zip(sys.num, sys.den, strict=True) for j in range(len(d))):
        raise InvalidInput(f"{what}: improper transfer function, expected a proper system",
                           name=what, value=sys)
    try:
        ss = control.ss(sys)
    except (ValueError, TypeError, ArithmeticError) as e:
        raise InvalidInput(f"{what}: cannot realise {sys!r} as a state space: {e}", name=what,
                           value=sys) from e
    if not ss.isctime():
        raise InvalidInput(f"{what} is a discrete-time system, expected continuous time",
                           name=what, value=sys)
    mats = tuple(np.asarray(m, dtype=float) for m in (ss.A, ss.B, ss.C, ss.D))
    for key, m in zip("ABCD", mats, strict=True):
        if not np.all(np.isfinite(m)):
            raise InvalidInput(f"{what}: the {key} matrix contains non-finite values (NaN or "
                               "inf)", name=what, value=m)
    return mats


class ModelSet:
    """The same fixed component at several models (an uncertainty list or grid).

    Parameters
    ----------
    systems
        (M,) python-control systems with the same signal names and sizes (the number of states
        may differ only if every model has the same order; it must here).
    labels
        Optional (M,) mappings describing each model (e.g. ``{"t1": 8.0}``).
    certify
        Optional denser :class:`ModelSet` used for the final certification (default: this one).
    name
        Name used in messages.

    Example
    -------
    >>> import control
    >>> ms = ModelSet([control.tf([k], [1.0, 1.0], inputs="u", outputs="y") for k in (1, 2)])
    >>> len(ms), ms.inputs
    (2, ('u',))
    """

    def __init__(self, systems: Sequence[control.LTI], *,
                 labels: Sequence[Mapping[str, float]] | None = None,
                 certify: ModelSet | None = None, name: str = "plant") -> None:
        systems = list(systems)
        if not systems:
            raise InvalidInput(f"ModelSet {name!r} is empty, expected at least one system",
                               name=name, value=systems)
        mats = [_ss_matrices(s, f"{name}[{i}]") for i, s in enumerate(systems)]
        ins, outs = _labels(systems[0], name)
        for i, (s, m) in enumerate(zip(systems, mats, strict=True)):
            if _labels(s, f"{name}[{i}]") != (ins, outs):
                raise InvalidInput(f"{name}[{i}] has signals {list(s.input_labels)} -> "
                                   f"{list(s.output_labels)}, expected {list(ins)} -> "
                                   f"{list(outs)} like {name}[0]", name=f"{name}[{i}]",
                                   value=i)
            if m[0].shape != mats[0][0].shape:
                raise InvalidInput(f"{name}[{i}] has {m[0].shape[0]} states, expected "
                                   f"{mats[0][0].shape[0]} like {name}[0] (dimension mismatch)",
                                   name=f"{name}[{i}]", value=m[0].shape)
        self.systems = systems
        self.name = name
        self.inputs, self.outputs = ins, outs
        self.labels: list[dict[str, float]] = ([dict(lab) for lab in labels] if labels is not None
                                               else [{"index": float(i)} for i in
                                                     range(len(systems))])
        if len(self.labels) != len(systems):
            raise InvalidInput(f"{name}: {len(self.labels)} labels for {len(systems)} systems",
                               name=name, value=len(self.labels))
        self.matrices = tuple(np.stack([m[k] for m in mats]) for k in range(4))
        self.certify: ModelSet = self if certify is None else certify
        if certify is not None and (certify.inputs, certify.outputs) != (ins, outs):
            raise InvalidInput(f"{name}: the certification set has other signals",
                               name=name, value=(certify.inputs, certify.outputs))

    def __len__(self) -> int:
        return len(self.systems)

    @classmethod
    def grid(cls, fn: Callable[..., control.LTI], axes: Mapping[str, Sequence[float]], *,
             points: int | None = None, certify_points: int | None = 7,
             name: str = "plant") -> ModelSet:
        """Build ``fn(**values)`` on the Cartesian grid of ``axes``.

        Parameters
        ----------
        fn
            Maps keyword values (one per axis) to a python-control system.
        axes
            ``{name: values}``; with ``points`` each is ``(lo, hi)`` and gets ``points`` evenly
            spaced values (vertices included).
        points
            Points per axis (>= 2), or ``None`` to use the given values as they are.
        certify_points
            Points per axis of the denser certification grid (``None``: no denser grid).
        name
            Name used in messages.
        """
        if not axes:
            raise InvalidInput(f"{name}: axes is empty, expected at least one parameter",
                               name=name, value=axes)

        def values(k: str, v: Sequence[float], n: int | None) -> FloatArray:
            arr = as_array(v, f"{name}.axes[{k!r}]", (None,))
            if n is None:
                return arr
            if arr.size != 2 or arr[0] > arr[1]:
                raise InvalidInput(f"{name}.axes[{k!r}] = {arr.tolist()}, expected (lo, hi) with "
                                   "lo <= hi", name=k, value=arr)
            return np.unique(np.linspace(arr[0], arr[1], positive_int(n, "points", minimum=2)))

        def build(n: int | None) -> tuple[list[control.LTI], list[dict[str, float]]]:
            vals = {k: values(k, v, n) for k, v in axes.items()}
            labs = [dict(zip(vals, combo, strict=True)) for combo in
                    itertools.product(*[vals[k].tolist() for k in vals])]
            return [fn(**lab) for lab in labs], labs

        sys, labs = build(points)
        dense = None
        if certify_points is not None:
            base = {k: (float(np.min(v)), float(np.max(v))) for k, v in axes.items()}
            dsys, dlabs = [], []
            vals = {k: np.unique(np.r_[np.linspace(lo, hi, certify_points),
                                       values(k, axes[k], points)])
                    for k, (lo, hi) in base.items()}
            for combo in itertools.product(*[vals[k].tolist() for k in vals]):
                lab = dict(zip(vals, combo, strict=True))
                dsys.append(fn(**lab))
                dlabs.append(lab)
            dense = cls(dsys, labels=dlabs, name=f"{name} (certification)")
        return cls(sys, labels=labs, certify=dense, name=name)

    def fixed(self, certify: bool = False) -> FixedMatrices:
        """Return the :class:`FixedMatrices` of this set (or of its certification set)."""
        src = self.certify if certify else self
        A, B, C, D = src.matrices
        return FixedMatrices(src.name, src.inputs, src.outputs, A, B, C, D)


class Delay:
    """A pure delay e^{-s tau} on each of its channels (input i -> output i).

    Exact (e^{-j omega tau}) in every frequency evaluation and in the final frequency check;
    the closed-loop stability test and the Hamiltonian cross-check use a Padé approximation of
    order ``pade_order``.

    Parameters
    ----------
    tau
        Delay [s], > 0.
    inputs, outputs
        Signal names (same count).
    pade_order
        Order of the Padé approximation per channel (default 6).

    Example
    -------
    >>> Delay(0.1, "u", "ud").tau
    0.1
    """

    def __init__(self, tau: float, inputs: str | Sequence[str], outputs: str | Sequence[str], *,
                 pade_order: int = 6, name: str = "delay") -> None:
        self.tau = positive(tau, "tau")
        self.inputs = (inputs,) if isinstance(inputs, str) else tuple(inputs)
        self.outputs = (outputs,) if isinstance(outputs, str) else tuple(outputs)
        if len(self.inputs) != len(self.outputs) or not self.inputs:
            raise InvalidInput(f"Delay {name!r}: {len(self.inputs)} inputs and "
                               f"{len(self.outputs)} outputs, expected the same non-zero count",
                               name=name, value=(self.inputs, self.outputs))
        self.pade_order = positive_int(pade_order, "pade_order")
        self.name = name

    def fixed(self, certify: bool = False) -> FixedMatrices:
        """Padé realisation on every channel, with ``tau`` recorded for exact evaluation."""
        num, den = control.pade(self.tau, self.pade_order)
        a, b, c, d = _ss_matrices(control.tf(num, den), self.name)
        k = len(self.inputs)
        eye = np.eye(k)
        mats = [np.asarray(np.kron(eye, m), dtype=np.float64) for m in (a, b, c, d)]
        return FixedMatrices(self.name, self.inputs, self.outputs, mats[0][None],
                             mats[1][None], mats[2][None], mats[3][None], tau=self.tau)


def fixed_component(obj: Any, index: int, certify: bool = False) -> FixedMatrices:
    """Normalise one fixed component (LTI, :class:`ModelSet` or :class:`Delay`)."""
    if isinstance(obj, (ModelSet, Delay)):
        return obj.fixed(certify)
    what = f"systems[{index}]" + (f" ({obj.name})" if getattr(obj, "name", None) else "")
    mats = _ss_matrices(obj, what)
    ins, outs = _labels(obj, what)
    return FixedMatrices(str(getattr(obj, "name", what)), ins, outs, mats[0][None],
                         mats[1][None], mats[2][None], mats[3][None])


__all__ = ["Delay", "FixedMatrices", "ModelSet", "fixed_component"]
