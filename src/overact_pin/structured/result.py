"""The result of :func:`~overact_pin.structured.tune.tune_structured`.

Example
-------
>>> import control
>>> from overact_pin.structured import PI, Sensitivity, tune_structured
>>> G = control.tf([10.0], [1.0, 10.0, 0.0], inputs="u", outputs="y")
>>> res = tune_structured([G, control.summing_junction(["r", "-y"], "e"), PI("K", "e", "u")],
...                       [Sensitivity("y")], inputs=["r"], points=["y"], n_starts=1)
>>> res.feasible, sorted(res.blocks)
(True, ['K'])

A result saves as ``NAME.json`` + ``NAME.npz`` (atomic, no pickle) and loads back without
its problem (``frequency_response`` and ``plot`` need the problem, so they refuse):

>>> import tempfile, pathlib
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> back = StructuredResult.load(res.save(folder / "design"))
>>> back.parameters == res.parameters, back.problem is None
(True, True)
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import control
import numpy as np
from numpy.typing import NDArray

from .._io import (
    FORMAT_VERSION,
    atomic_write_json,
    atomic_write_npz,
    read_json,
    read_npz,
    to_jsonable,
)
from ..exceptions import CheckpointError, InvalidInput

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .problem import StructuredProblem

FloatArray = NDArray[np.float64]

_KIND = "StructuredResult"
_ARRAYS = ("x", "values", "peak_omega", "cross_check", "spectral_abscissa", "optimised_values",
           "start_values")


def _num(v: Any) -> float:
    """Read back a float saved by ``to_jsonable`` (``None``: nan; ``"inf"``: infinity)."""
    return math.nan if v is None else float(v)


@dataclass(frozen=True)
class StructuredResult:
    """Tuned blocks and the certified value of every requirement on every model.

    Values are normalised: <= 1 means met (a soft requirement's value is what was minimised).

    Attributes
    ----------
    blocks
        ``{block name: tuned python-control StateSpace}`` with the blocks' signal names.
    parameters
        ``{parameter name: value}``.
    x
        (p,) parameter vector.
    labels
        (R,) requirement labels; ``hard`` (R,) flags.
    values
        (R, Mc) certified values on the certification models (exact H-infinity norms).
    peak_omega
        (R, Mc) peak frequency of each value [rad/s].
    cross_check
        (R, Mc) independent cross-check of each value (slycot ab13dd, or the Padé loop with
        delays; nan where none applies).
    worst_model
        (R,) index of each requirement's worst certification model.
    model_labels
        (Mc,) descriptions of the certification models.
    soft_value, hard_value
        Worst certified soft and hard values (0 / -inf when there is none).
    feasible
        Every closed loop stable (spectral abscissa <= -eps) and hard_value <= 1.
    spectral_abscissa
        (Mc,) largest closed-loop pole real part per certification model [rad/s].
    optimised_values
        (R, M) values on the optimisation models (sampled + refined, as the solver saw them).
    history
        Per start, the objective after every iteration.
    start_values
        (S, 3) per start: worst soft, worst hard, stable (1/0), as the solver saw them.
    best_start
        Index of the start kept.
    rounds
        Certification rounds (1 when the first certification passed).
    """

    blocks: dict[str, control.StateSpace]
    parameters: dict[str, float]
    x: FloatArray
    labels: tuple[str, ...]
    hard: tuple[bool, ...]
    values: FloatArray
    peak_omega: FloatArray
    cross_check: FloatArray
    worst_model: tuple[int, ...]
    model_labels: tuple[dict[str, float], ...]
    soft_value: float
    hard_value: float
    feasible: bool
    spectral_abscissa: FloatArray
    optimised_values: FloatArray
    history: tuple[tuple[float, ...], ...]
    start_values: FloatArray
    best_start: int
    rounds: int
    problem: StructuredProblem | None = field(default=None, repr=False, compare=False)

    def value(self, label: str) -> float:
        """Worst certified value of the requirement ``label``."""
        return float(self.values[self.labels.index(label)].max())

    def frequency_response(self, index: int, omega: Any = None) -> tuple[FloatArray, FloatArray]:
        """sigma_max of requirement ``index``'s weighted transfer per certification model.

        Returns ``(omega (F,), sigma (Mc, F))`` (normalised: the bound is 1).
        """
        from .engine import Engine

        if self.problem is None:
            raise InvalidInput("this result has no problem attached (loaded or copied)",
                               name="problem", value=None)
        prob = self.problem
        w = prob.omega if omega is None else np.asarray(omega, dtype=float)
        eng = Engine(prob.cert_net, [prob.specs[index]], w, eps=prob.eps)
        T = eng.transfer(self.x, 0)
        return w, np.asarray(np.linalg.svd(T, compute_uv=False)[..., 0], dtype=float)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Save as ``path.json`` + ``path.npz`` (atomic, no pickle); return the JSON path.

        The blocks are stored as their state-space matrices and signal names; the problem is
        not saved.
        """
        base = Path(path)
        if base.suffix in (".json", ".npz"):
            base = base.with_suffix("")
        arrays = {k: np.asarray(getattr(self, k), dtype=float) for k in _ARRAYS}
        blocks = []
        for i, (name, sys) in enumerate(self.blocks.items()):
            for m in "ABCD":
                arrays[f"block{i}.{m}"] = np.asarray(getattr(sys, m), dtype=float)
            blocks.append({"name": name, "inputs": list(sys.input_labels),
                           "outputs": list(sys.output_labels)})
        fields = {"parameters": self.parameters, "labels": self.labels, "hard": self.hard,
                  "worst_model": self.worst_model, "model_labels": self.model_labels,
                  "soft_value": self.soft_value, "hard_value": self.hard_value,
                  "feasible": self.feasible, "history": self.history,
                  "best_start": self.best_start, "rounds": self.rounds, "blocks": blocks}
        meta = {"format": FORMAT_VERSION, "kind": _KIND, "fields": to_jsonable(fields)}
        atomic_write_npz(base.with_suffix(".npz"), arrays)
        return atomic_write_json(base.with_suffix(".json"), meta)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> StructuredResult:
        """Load what :meth:`save` wrote (without the problem).

        Raises
        ------
        CheckpointError
            The files are missing, corrupted, or hold another kind of result.
        """
        base = Path(path)
        if base.suffix in (".json", ".npz"):
            base = base.with_suffix("")
        jpath = base.with_suffix(".json")
        meta = read_json(jpath, what="saved result")
        if meta.get("format") != FORMAT_VERSION or meta.get("kind") != _KIND:
            raise CheckpointError(
                f"saved result {str(jpath)!r} is a {meta.get('kind')!r} of format "
                f"{meta.get('format')!r}, expected a {_KIND!r} of format {FORMAT_VERSION}",
                path=jpath)
        arrays = read_npz(base.with_suffix(".npz"), what="saved result")
        try:
            f = meta["fields"]
            arr = {k: np.asarray(arrays[k], dtype=float) for k in _ARRAYS}
            blocks = {}
            for i, b in enumerate(f["blocks"]):
                A, B, C, D = (arrays[f"block{i}.{m}"] for m in "ABCD")
                blocks[str(b["name"])] = control.ss(A, B, C, D, inputs=list(b["inputs"]),
                                                    outputs=list(b["outputs"]),
                                                    name=str(b["name"]))
            out = cls(
                blocks=blocks,
                parameters={str(k): _num(v) for k, v in f["parameters"].items()},
                labels=tuple(str(v) for v in f["labels"]),
                hard=tuple(bool(v) for v in f["hard"]),
                worst_model=tuple(int(v) for v in f["worst_model"]),
                model_labels=tuple({str(k): _num(v) for k, v in d.items()}
                                   for d in f["model_labels"]),
                soft_value=_num(f["soft_value"]),
                hard_value=_num(f["hard_value"]),
                feasible=bool(f["feasible"]),
                history=tuple(tuple(_num(v) for v in h) for h in f["history"]),
                best_start=int(f["best_start"]),
                rounds=int(f["rounds"]),
                x=arr["x"], values=arr["values"], peak_omega=arr["peak_omega"],
                cross_check=arr["cross_check"], spectral_abscissa=arr["spectral_abscissa"],
                optimised_values=arr["optimised_values"], start_values=arr["start_values"],
            )
        except (KeyError, TypeError, ValueError, AttributeError) as e:
            raise CheckpointError(f"saved result {str(base)!r} is corrupted: "
                                  f"{type(e).__name__}: {e}", path=base) from e
        R = len(out.labels)
        if out.values.shape[0] != R or len(out.hard) != R or out.x.shape != (
                len(out.parameters),):
            raise CheckpointError(f"saved result {str(base)!r} is corrupted: {R} labels, "
                                  f"values {out.values.shape}, x {out.x.shape} for "
                                  f"{len(out.parameters)} parameters", path=base)
        return out

    def plot(self, **kwargs: Any) -> Figure:
        """Every requirement against its bound (see :func:`.plot.plot_requirements`)."""
        from .plot import plot_requirements

        return plot_requirements(self, **kwargs)


__all__ = ["StructuredResult"]
