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
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import control
import numpy as np
from numpy.typing import NDArray

from ..exceptions import InvalidInput

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .problem import StructuredProblem

FloatArray = NDArray[np.float64]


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
        eng = Engine(prob.cert_net, [prob.specs[index]], w, prob.eps)
        K = prob.cert_net.k_frequency(self.x, w)
        Zw, Zu, Yw = eng._grid[0]
        Eu = eng._Eu
        T = Zw + Zu @ (K @ np.linalg.solve(np.eye(Eu.shape[-2]) - Eu @ K, Yw))
        return w, np.asarray(np.linalg.svd(T, compute_uv=False)[..., 0], dtype=float)

    def plot(self, **kwargs: Any) -> Figure:
        """Every requirement against its bound (see :func:`.plot.plot_requirements`)."""
        from .plot import plot_requirements

        return plot_requirements(self, **kwargs)


__all__ = ["StructuredResult"]
