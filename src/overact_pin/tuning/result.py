"""The outcome of the genetic tuning: evaluated individuals, Pareto front, chosen point (Fig 5).

The Pareto front is the set of non-dominated feasible individuals among *all* the evaluated
ones; the chosen design point is the feasible individual of minimum deviation (the paper's
choice, ties broken by time), :meth:`TuningResult.pick` picks another point of the front.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array
from ..allocators import AllocatorParams
from ..exceptions import InfeasibleSpecification, InvalidInput
from ..maneuvers import ManeuverSuite
from .parameters import ParameterSpace, TuningSpace
from .space import SearchSpace

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def pareto_front(criteria: ArrayLike, feasible: ArrayLike) -> np.ndarray:
    """Return the non-dominated feasible rows of ``criteria`` (I, 2), both minimised.

    The indices are sorted by the first criterion, then the second.

    Example
    -------
    >>> pareto_front([[1.0, 5.0], [2.0, 2.0], [3.0, 3.0], [0.5, 9.0]], [True] * 4).tolist()
    [3, 0, 1]
    """
    F = as_array(criteria, "criteria", (None, None))
    ok = np.asarray(feasible, dtype=bool)
    cand = np.flatnonzero(ok)
    Fc = F[cand]
    le = np.all(Fc[:, None, :] <= Fc[None, :, :], axis=2)  # le[j, i]: j <= i everywhere
    lt = np.any(Fc[:, None, :] < Fc[None, :, :], axis=2)
    dominated = np.any(le & lt, axis=0)
    front = cand[~dominated]
    order = np.lexsort((F[front, 1], F[front, 0]))
    return front[order]


@dataclasses.dataclass(frozen=True, eq=False)
class Individuals:
    """A set of evaluated settings of the genetic tuning.

    Attributes
    ----------
    genes
        log10 gene values (I, G).
    criteria
        ``(max deviation [deg], mean time to saturation [s])`` (I, 2).
    feasible
        Stability monitor passed and all values finite (I,) (bool).
    generation
        Generation in which each was evaluated, from 1 (I,) (int).
    index
        Position of each in the archive of every evaluated individual (I,) (int).
    """

    genes: FloatArray
    criteria: FloatArray
    feasible: np.ndarray
    generation: np.ndarray
    index: np.ndarray

    def __len__(self) -> int:
        return int(self.genes.shape[0])

    def subset(self, rows: ArrayLike) -> Individuals:
        """Return the individuals at positions ``rows``."""
        r = np.asarray(rows, dtype=np.intp)
        return Individuals(self.genes[r], self.criteria[r], self.feasible[r],
                           self.generation[r], self.index[r])


@dataclasses.dataclass(frozen=True, eq=False)
class TuningResult:
    """The outcome of :func:`tune_allocator` (paper §3.2, Fig 5).

    Attributes
    ----------
    individuals
        Every evaluated individual, in evaluation order.
    front_index
        Positions in ``individuals`` of the Pareto front (non-dominated feasible individuals),
        sorted by deviation then time (F,) (int).
    chosen_index
        Position in ``individuals`` of the chosen design point (feasible, minimum deviation);
        −1 if no individual is feasible.
    space
        The search space (:class:`SearchSpace` for the EKF, else a :class:`ParameterSpace`).
    suite
        The manoeuvre suite.
    robot
        The robot's name.
    generations, population, seed
        The budget and the seed of NSGA-II.
    """

    individuals: Individuals
    front_index: np.ndarray
    chosen_index: int
    space: TuningSpace
    suite: ManeuverSuite
    robot: str
    generations: int
    population: int
    seed: int

    @property
    def front(self) -> Individuals:
        """The Pareto front, sorted by deviation (``front[0]`` is the chosen point)."""
        return self.individuals.subset(self.front_index)

    @property
    def allocator(self) -> str:
        """Registry name of the tuned allocator (``make_allocator`` name)."""
        return self.space.allocator

    @property
    def chosen(self) -> AllocatorParams:
        """The chosen parameters (accepted as they are by ``evaluate_open_loop``).

        Raises
        ------
        InfeasibleSpecification
            No evaluated individual is feasible.
        """
        return self.space.to_params(self.individuals.genes[self._chosen()])

    @property
    def chosen_overrides(self) -> dict[str, Any]:
        """The chosen parameters as keyword arguments of ``make_allocator(name, robot, ...)``.

        Every field of :attr:`chosen` (tuned or fixed), so that
        ``make_allocator(result.allocator, robot, **result.chosen_overrides)`` replays it.
        """
        chosen = self.chosen
        return {f.name: getattr(chosen, f.name) for f in dataclasses.fields(chosen)}

    @property
    def chosen_criteria(self) -> FloatArray:
        """``(max deviation [deg], mean time to saturation [s])`` of the chosen point (2,)."""
        return self.individuals.criteria[self._chosen()].copy()

    def _chosen(self) -> int:
        if self.chosen_index < 0:
            raise InfeasibleSpecification(
                f"no feasible individual among the {len(self.individuals)} evaluated (the "
                "stability monitor failed for every setting); widen the search space or "
                "increase the budget", evaluated=len(self.individuals),
            )
        return int(self.chosen_index)

    def pick_index(self, index: int | None = None,
                   weights: Sequence[float] | None = None) -> int:
        """Position in ``individuals`` of a point of the front: see :meth:`pick`."""
        self._chosen()
        front = self.front_index
        if (index is None) == (weights is None):
            raise InvalidInput("give exactly one of index (a position on the front) or weights "
                               "(w_deviation, w_time)", name="index", value=(index, weights))
        if index is not None:
            if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not (
                    -len(front) <= index < len(front)):
                raise InvalidInput(f"index = {index!r}, expected an integer in "
                                   f"[0, {len(front) - 1}] (the front has {len(front)} points)",
                                   name="index", value=index)
            return int(front[index])
        w = as_array(np.asarray(weights, dtype=object), "weights", (2,))
        if np.any(w < 0) or not np.any(w > 0):
            raise InvalidInput(f"weights = {w.tolist()}, expected two values >= 0, not both 0",
                               name="weights", value=w)
        F = self.individuals.criteria[front]
        span = F.max(axis=0) - F.min(axis=0)
        norm = (F - F.min(axis=0)) / np.where(span > 0, span, 1.0)
        return int(front[int(np.argmin(norm @ w))])

    def pick(self, index: int | None = None,
             weights: Sequence[float] | None = None) -> AllocatorParams:
        """Another design point of the Pareto front.

        Parameters
        ----------
        index
            Position on the front (sorted by deviation: 0 is the chosen point, −1 the fastest).
        weights
            ``(w_deviation, w_time)`` ≥ 0: the front point minimising the weighted sum of the
            criteria, each normalised to [0, 1] over the front.

        Example
        -------
        >>> from overact_pin import Robot
        >>> from overact_pin.maneuvers import ManeuverSuite
        >>> robot = Robot.planar_3r()
        >>> from overact_pin.tuning import tune_allocator
        >>> res = tune_allocator(robot, ManeuverSuite(n_directions=4), generations=1,
        ...                      population=6)
        >>> res.pick(index=0) == res.chosen
        True
        """
        return self.space.to_params(self.individuals.genes[self.pick_index(index, weights)])

    def plot(self, fig: Figure | None = None) -> Figure:
        """Paper Fig 5: every individual, the Pareto front and the chosen point."""
        from ..plots import plot_pareto

        return plot_pareto(self, fig=fig)

    def save(self, path: str | os.PathLike[str]) -> os.PathLike[str]:
        """Save as ``path.json`` + ``path.npz``; return the JSON path."""
        from .._io import save_dataclass

        return save_dataclass(self, path, kind="TuningResult")

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> TuningResult:
        """Load what :meth:`save` wrote (raises CheckpointError if missing or corrupted)."""
        from .._io import load_dataclass
        from ..allocators import allocator_class, available_allocators
        from ..allocators.sr_dither import SRDitherParams
        from ..allocators.tunable import TunableParameter

        factories: dict[str, Any] = {
            "TuningResult": cls, "Individuals": Individuals, "SearchSpace": SearchSpace,
            "ParameterSpace": ParameterSpace, "TunableParameter": TunableParameter,
            "ManeuverSuite": ManeuverSuite, "SRDitherParams": SRDitherParams}
        for name in available_allocators():
            ptype = allocator_class(name).Params
            factories[ptype.__name__] = ptype
        res = load_dataclass(path, factories, kind="TuningResult")
        return dataclasses.replace(res, chosen_index=int(res.chosen_index))

