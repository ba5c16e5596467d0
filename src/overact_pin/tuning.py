"""Multi-objective genetic tuning of the EKF allocator's covariances (paper §3, spec §4).

The two objectives of the manoeuvre suite (:mod:`overact_pin.open_loop`) — the largest
direction deviation [deg] and the mean time to saturation [s] — are minimised over the log10 of
the diagonals Qd and Rd of the EKF allocator (spec §2) with NSGA-II (pymoo; the open
counterpart of the paper's MOGA-II), 10 generations of 40 individuals by default (paper §3.2).

- The search space (:class:`SearchSpace`) is "full" (one gene per diagonal entry, 2(2n + m)
  genes: 16 for the planar arm, named ``"Qd_v1[0]"`` …) or "tied" (one gene per block, 6 genes:
  ``"Qd_v1"``, ``"Qd_v2"``, ``"Qd_v3"``, ``"Rd_m1"``, ``"Rd_m2"``, ``"Rd_m3"``), with log10
  bounds; the default is ±2 decades around the untuned default of spec §2.
- Infeasible settings (stability monitor failure or non-finite values, spec §2) are handled
  with a pymoo inequality constraint ``g = 0`` (feasible) / ``g = 1`` (infeasible): NSGA-II's
  constraint domination ranks every feasible individual before every infeasible one. Their
  criteria are still recorded.
- The algorithm is driven generation by generation with pymoo's ask/tell interface; each
  generation's individuals are evaluated in one lock-step batch
  (:func:`~overact_pin.open_loop.evaluate_batch`), serially, on local processes
  (``workers=N``) or on a dask.distributed cluster (``dask=...``), split into contiguous
  chunks. A row's numbers never depend on its batch neighbours, so the result is identical,
  bit for bit, whatever the evaluator.
- After every generation the state (pymoo's algorithm object, with its random generator, and
  every evaluated individual) is pickled into a checkpoint file, written atomically, with a
  SHA-256 checksum of the payload and a hash of the run's settings; ``resume=True`` continues
  from it and ends with exactly the result of an uninterrupted run.
- The Pareto front is the set of non-dominated feasible individuals among *all* the evaluated
  ones; the chosen design point is the feasible individual of minimum deviation (the paper's
  choice, ties broken by time), :meth:`TuningResult.pick` picks another point of the front.

Example
-------
>>> from overact_pin import Robot
>>> from overact_pin.maneuvers import ManeuverSuite
>>> from overact_pin.tuning import SearchSpace, tune_allocator
>>> robot = Robot.planar_3r()
>>> res = tune_allocator(robot, ManeuverSuite(n_directions=6), SearchSpace.default(robot,
...                      form="tied"), generations=2, population=6, rng=0)
>>> res.individuals.genes.shape, res.chosen.qd is not None
((12, 6), True)
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import json
import multiprocessing
import os
import pickle
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from ._io import atomic_write_bytes
from ._validation import FloatArray, as_array, positive, positive_int
from .allocators.ekf import DEFAULT_QD_BLOCKS, DEFAULT_RD_BLOCKS, EKFParams
from .exceptions import (
    CheckpointError,
    InfeasibleSpecification,
    InvalidInput,
    SolverError,
    UnknownName,
)
from .maneuvers import ManeuverSuite
from .open_loop import evaluate_batch
from .robot import Robot

if TYPE_CHECKING:
    from matplotlib.figure import Figure

Form = Literal["full", "tied"]
#: ``progress(generation, generations, info)`` after each generation (and its checkpoint).
ProgressCallback = Callable[[int, int, dict[str, Any]], Any]

#: Blocks of the EKF diagonals, in the order of ``EKFParams.qd`` then ``EKFParams.rd`` (spec §2).
BLOCKS: tuple[str, ...] = ("Qd_v1", "Qd_v2", "Qd_v3", "Rd_m1", "Rd_m2", "Rd_m3")

#: Half-width [decades] of the default search space around the untuned default (Stage 3 issue).
DEFAULT_DECADES = 2.0

_CHECKPOINT_MAGIC = b"overact_pin tuning checkpoint v1\n"


def _block_sizes(n: int, m: int) -> tuple[int, ...]:
    """Return the sizes of :data:`BLOCKS`: qd = [v1 (n), v2 (n), v3 (m)], rd = [m1, m2, m3]."""
    return (n, n, m, m, n, n)


def gene_names(n: int, m: int, form: Form = "full") -> tuple[str, ...]:
    """Names of the genes of the full (2(2n + m)) or tied (6) search space.

    Example
    -------
    >>> gene_names(3, 2, "tied")
    ('Qd_v1', 'Qd_v2', 'Qd_v3', 'Rd_m1', 'Rd_m2', 'Rd_m3')
    >>> gene_names(3, 2)[:4], len(gene_names(3, 2))
    (('Qd_v1[0]', 'Qd_v1[1]', 'Qd_v1[2]', 'Qd_v2[0]'), 16)
    """
    if form == "tied":
        return BLOCKS
    if form == "full":
        return tuple(f"{b}[{i}]" for b, size in zip(BLOCKS, _block_sizes(n, m), strict=True)
                     for i in range(size))
    raise UnknownName(f"unknown search-space form {form!r}; valid: 'full', 'tied'",
                      name=form, valid=["full", "tied"])


# ---------------------------------------------------------------------- search space
@dataclasses.dataclass(frozen=True)
class SearchSpace:
    """The genes of the EKF tuning: log10 bounds of the Qd and Rd diagonal entries (spec §4).

    Use :meth:`default` rather than the constructor.

    Parameters
    ----------
    n, m
        The robot's numbers of joints and outputs.
    lower, upper
        log10 bounds per gene (G,), ``lower < upper``.
    form
        ``"full"`` (G = 2(2n + m)) or ``"tied"`` (G = 6).
    base
        The other EKF parameters (κ constants, P0); the genes replace its ``qd`` and ``rd``
        (``p0 = None`` keeps P0 = Q, spec §2).

    Example
    -------
    >>> from overact_pin import Robot
    >>> space = SearchSpace.default(Robot.planar_3r(), form="tied")
    >>> space.names[0], space.lower[0], space.upper[0]
    ('Qd_v1', -6.0, -2.0)
    >>> round(space.to_params(space.center).rd[-1], 12)  # the untuned default of spec §2
    0.0025
    """

    n: int
    m: int
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    form: Form = "full"  # spec §2: the 2(2n + m) diagonal entries
    base: EKFParams = dataclasses.field(default_factory=EKFParams)

    def __post_init__(self) -> None:
        object.__setattr__(self, "n", positive_int(self.n, "n"))
        object.__setattr__(self, "m", positive_int(self.m, "m"))
        names = gene_names(self.n, self.m, self.form)
        G = len(names)
        lo = as_array(self.lower, "lower", (G,))
        hi = as_array(self.upper, "upper", (G,))
        for name, a, b in zip(names, lo.tolist(), hi.tolist(), strict=True):
            if not a < b:
                raise InvalidInput(
                    f"bounds of gene {name!r}: lower = {a!r} >= upper = {b!r} (log10), expected "
                    "lower < upper", name=name, value=(float(a), float(b)),
                )
        if not isinstance(self.base, EKFParams):
            raise InvalidInput(f"base is a {type(self.base).__name__}, expected EKFParams",
                               name="base", value=self.base)
        object.__setattr__(self, "lower", tuple(float(x) for x in lo))
        object.__setattr__(self, "upper", tuple(float(x) for x in hi))

    # ------------------------------------------------------------------ constructors
    @classmethod
    def default(
        cls,
        robot: Robot,
        form: Form = "full",
        decades: float = DEFAULT_DECADES,
        bounds: Mapping[str, Sequence[float]] | None = None,
        base: EKFParams | None = None,
    ) -> SearchSpace:
        """±``decades`` around the untuned default of spec §2, with optional explicit bounds.

        Parameters
        ----------
        robot
            Gives n and m.
        form
            ``"full"`` or ``"tied"``.
        decades
            Half-width of every gene's bounds [decades] (default 2).
        bounds
            ``{gene name: (lower, upper)}`` log10 bounds replacing the default ones. In the full
            form a block name (``"Qd_v1"``) sets every entry of that block.
        base
            Other EKF parameters (default :class:`EKFParams` ()).

        Raises
        ------
        UnknownName
            A name in ``bounds`` is not a gene (the message lists the valid names).
        InvalidInput
            A bound pair that is not two finite numbers with lower < upper.

        Example
        -------
        >>> from overact_pin import Robot
        >>> s = SearchSpace.default(Robot.planar_3r(), bounds={"Rd_m3": (-3.0, -1.0)})
        >>> s.lower[-3:], s.upper[-1]
        ((-3.0, -3.0, -3.0), -1.0)
        """
        n, m = robot.n, robot.m
        names = gene_names(n, m, form)
        half = positive(decades, "decades")
        center = _default_center(n, m, form)
        lower = center - half
        upper = center + half
        for key, pair in (bounds or {}).items():
            targets = _targets(names, key, form)
            lo_hi = as_array(pair, f"bounds[{key!r}]", (2,))
            for i in targets:
                lower[i], upper[i] = lo_hi
        return cls(n=n, m=m, lower=tuple(lower), upper=tuple(upper), form=form,
                   base=EKFParams() if base is None else base)

    # ------------------------------------------------------------------ derived values
    @property
    def names(self) -> tuple[str, ...]:
        """Gene names (G,)."""
        return gene_names(self.n, self.m, self.form)

    @property
    def size(self) -> int:
        """Number of genes G."""
        return len(self.lower)

    @property
    def bounds(self) -> FloatArray:
        """log10 bounds (G, 2), ``[lower, upper]``."""
        return np.stack([np.array(self.lower), np.array(self.upper)], axis=1)

    @property
    def center(self) -> FloatArray:
        """Middle of the bounds (G,) (the untuned default for :meth:`default` spaces)."""
        return 0.5 * (np.array(self.lower) + np.array(self.upper))

    def check_robot(self, robot: Robot) -> None:
        """Raise :class:`InvalidInput` if the space was built for other n, m than ``robot``'s."""
        if (self.n, self.m) != (robot.n, robot.m):
            raise InvalidInput(
                f"search space is for n = {self.n}, m = {self.m}; robot {robot.name!r} has "
                f"n = {robot.n}, m = {robot.m}", name="space", value=(self.n, self.m),
            )

    def diagonals(self, genes: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``(qd (2n+m,), rd (m+2n,))`` of one gene vector (log10 values)."""
        g = as_array(genes, "genes", (self.size,))
        vals = 10.0 ** g
        if self.form == "tied":
            vals = np.repeat(vals, _block_sizes(self.n, self.m))
        k = 2 * self.n + self.m
        return vals[:k], vals[k:]

    def to_params(self, genes: ArrayLike) -> EKFParams:
        """Return the :class:`EKFParams` of one gene vector (G,) (log10 values).

        Genes outside the bounds are accepted (the bounds constrain the search only).
        """
        qd, rd = self.diagonals(genes)
        return dataclasses.replace(self.base, qd=tuple(qd.tolist()), rd=tuple(rd.tolist()))

    def to_genes(self, params: EKFParams) -> FloatArray:
        """Return the gene vector (G,) of ``params`` (log10 of its diagonals).

        Raises
        ------
        InvalidInput
            ``params`` has no explicit diagonals of this space's sizes, or (tied form) a block
            whose entries differ.
        """
        if not isinstance(params, EKFParams) or params.qd is None or params.rd is None:
            raise InvalidInput("params must be EKFParams with explicit qd and rd (use "
                               "EKFParams.default(n, m) or .resolve(robot))",
                               name="params", value=params)
        k = 2 * self.n + self.m
        if len(params.qd) != k or len(params.rd) != k:
            raise InvalidInput(f"params has {len(params.qd)} qd and {len(params.rd)} rd entries, "
                               f"expected {k} each for n = {self.n}, m = {self.m}",
                               name="params", value=params)
        full = np.log10(np.concatenate([params.qd, params.rd]))
        if self.form == "full":
            return full
        parts = np.split(full, np.cumsum(_block_sizes(self.n, self.m))[:-1])
        for name, part in zip(BLOCKS, parts, strict=True):
            if not np.all(part == part[0]):
                raise InvalidInput(f"block {name} of params is not uniform ({10.0 ** part}); the "
                                   "tied space has one value per block", name=name, value=part)
        return np.array([part[0] for part in parts])

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (for JSON and settings hashes)."""
        return {"n": self.n, "m": self.m, "form": self.form, "names": list(self.names),
                "lower": list(self.lower), "upper": list(self.upper),
                "base": self.base.to_dict()}


def _default_center(n: int, m: int, form: Form) -> FloatArray:
    blocks = np.log10(np.array(DEFAULT_QD_BLOCKS + DEFAULT_RD_BLOCKS))
    if form == "tied":
        return blocks.copy()
    return np.repeat(blocks, _block_sizes(n, m))


def _targets(names: tuple[str, ...], key: str, form: Form) -> list[int]:
    """Return the genes a ``bounds`` key sets (a gene, or a whole block in the full form)."""
    if key in names:
        return [names.index(key)]
    if form == "full" and key in BLOCKS:
        return [i for i, nm in enumerate(names) if nm.startswith(key + "[")]
    valid = list(names) + (list(BLOCKS) if form == "full" else [])
    close = difflib.get_close_matches(str(key), valid, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    raise UnknownName(f"unknown gene name {key!r}{hint}; valid names ({form} form): "
                      f"{', '.join(valid)}", name=key, valid=valid)


# ---------------------------------------------------------------------- results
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
        The search space.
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
    space: SearchSpace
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
    def chosen(self) -> EKFParams:
        """The chosen EKF parameters (accepted as they are by ``evaluate_open_loop``).

        Raises
        ------
        InfeasibleSpecification
            No evaluated individual is feasible.
        """
        return self.space.to_params(self.individuals.genes[self._chosen()])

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

    def pick(self, index: int | None = None, weights: Sequence[float] | None = None) -> EKFParams:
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
        >>> res = tune_allocator(robot, ManeuverSuite(n_directions=4), generations=1,
        ...                      population=6)
        >>> res.pick(index=0) == res.chosen
        True
        """
        return self.space.to_params(self.individuals.genes[self.pick_index(index, weights)])

    def plot(self, fig: Figure | None = None) -> Figure:
        """Paper Fig 5: every individual, the Pareto front and the chosen point."""
        from .plots import plot_pareto

        return plot_pareto(self, fig=fig)

    def save(self, path: str | os.PathLike[str]) -> os.PathLike[str]:
        """Save as ``path.json`` + ``path.npz``; return the JSON path."""
        from ._io import save_dataclass

        return save_dataclass(self, path, kind="TuningResult")

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> TuningResult:
        """Load what :meth:`save` wrote (raises CheckpointError if missing or corrupted)."""
        from ._io import load_dataclass

        factories = {"TuningResult": cls, "Individuals": Individuals, "SearchSpace": SearchSpace,
                     "EKFParams": EKFParams, "ManeuverSuite": ManeuverSuite}
        res = load_dataclass(path, factories, kind="TuningResult")
        return dataclasses.replace(res, chosen_index=int(res.chosen_index))


# ---------------------------------------------------------------------- evaluation
def evaluate_genes(robot: Robot, suite: ManeuverSuite, space: SearchSpace,
                   genes: ArrayLike) -> tuple[FloatArray, np.ndarray]:
    """Criteria (P, 2) and feasibility (P,) of P gene vectors (P, G), in one lock-step batch.

    Example
    -------
    >>> from overact_pin import Robot
    >>> robot = Robot.planar_3r()
    >>> space = SearchSpace.default(robot)
    >>> crit, ok = evaluate_genes(robot, ManeuverSuite(n_directions=4), space, [space.center])
    >>> crit.shape, ok.tolist()
    ((1, 2), [True])
    """
    G = as_array(genes, "genes", (None, space.size))
    params = [space.to_params(g) for g in G]
    ev = evaluate_batch(robot, params, suite, allocator="ekf")
    return ev.criteria, ev.feasible


def _chunks(P: int, k: int) -> list[np.ndarray]:
    """Contiguous index chunks of ``range(P)`` for ``k`` evaluators (empty ones dropped)."""
    return [c for c in np.array_split(np.arange(P), max(1, min(k, P))) if c.size]


class _SerialEvaluator:
    """Evaluates a generation in this process (one batch)."""

    def __init__(self, robot: Robot, suite: ManeuverSuite, space: SearchSpace) -> None:
        self._args = (robot, suite, space)

    def __call__(self, genes: FloatArray) -> tuple[FloatArray, np.ndarray]:
        return evaluate_genes(*self._args, genes)

    def close(self) -> None:
        """Nothing to release."""


_WORKER: dict[str, Any] = {}


def _worker_init(robot: Robot, suite: ManeuverSuite, space: SearchSpace) -> None:
    """Process-pool initializer: keep the problem in the worker (sent once per worker)."""
    _WORKER["args"] = (robot, suite, space)


def _worker_eval(genes: FloatArray) -> tuple[FloatArray, np.ndarray]:
    robot, suite, space = _WORKER["args"]
    return evaluate_genes(robot, suite, space, genes)


class _PoolEvaluator:
    """Evaluates a generation on ``workers`` local processes (forkserver, else spawn)."""

    def __init__(self, robot: Robot, suite: ManeuverSuite, space: SearchSpace,
                 workers: int) -> None:
        methods = multiprocessing.get_all_start_methods()
        ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
        self.workers = workers
        self._pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx,
                                         initializer=_worker_init,
                                         initargs=(robot, suite, space))

    def __call__(self, genes: FloatArray) -> tuple[FloatArray, np.ndarray]:
        chunks = _chunks(len(genes), self.workers)
        try:
            futures = [self._pool.submit(_worker_eval, genes[c]) for c in chunks]
            parts = [f.result() for f in futures]
        except BrokenProcessPool as e:
            raise SolverError(f"a tuning worker process died ({e}); retry with workers=1 to see "
                              "the error") from e
        return (np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]))

    def close(self) -> None:
        """Stop the worker processes."""
        self._pool.shutdown(wait=True, cancel_futures=True)


def _dask_eval(args: tuple[Robot, ManeuverSuite, SearchSpace],
               genes: FloatArray) -> tuple[FloatArray, np.ndarray]:
    return evaluate_genes(*args, genes)


class _DaskEvaluator:
    """Evaluates a generation on a dask.distributed cluster (one chunk per worker thread)."""

    def __init__(self, robot: Robot, suite: ManeuverSuite, space: SearchSpace,
                 dask: Any) -> None:
        try:
            from distributed import Client
        except ImportError as e:
            raise SolverError("dask evaluation needs dask.distributed: pip install "
                              "'overact_pin[dask]'") from e
        if isinstance(dask, str):
            try:
                self._client = Client(dask, timeout="20s")
            except OSError as e:
                raise SolverError(f"cannot connect to the dask scheduler at {dask!r}: {e}",
                                  address=dask) from e
            self._own = True
        elif isinstance(dask, Client):
            self._client, self._own = dask, False
        else:
            raise InvalidInput(f"dask = {dask!r}, expected a scheduler address or a "
                               "distributed.Client", name="dask", value=dask)
        self._args = self._client.scatter((robot, suite, space), broadcast=True)
        info = self._client.scheduler_info()["workers"]
        self._slots = max(1, sum(int(w.get("nthreads", 1)) for w in info.values()))

    def __call__(self, genes: FloatArray) -> tuple[FloatArray, np.ndarray]:
        futures = [self._client.submit(_dask_eval, self._args, genes[c], pure=False)
                   for c in _chunks(len(genes), self._slots)]
        parts = self._client.gather(futures)
        return (np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]))

    def close(self) -> None:
        """Disconnect if this evaluator opened the client."""
        if self._own:
            self._client.close()


# ---------------------------------------------------------------------- checkpoints
def settings_hash(robot: Robot, suite: ManeuverSuite, space: SearchSpace, generations: int,
                  population: int, seed: int) -> str:
    """SHA-256 of everything that determines a tuning run's result (not the evaluator)."""
    q0 = suite.check_robot(robot)
    y, J, _ = robot.kinematics_batch(q0[None, :])
    fingerprint = {
        "name": robot.name, "n": robot.n, "m": robot.m, "reach": robot.reach,
        "base_output": [float(x) for x in robot.base_output],
        "y_q0": [f"{x:.12e}" for x in y.ravel()], "J_q0": [f"{x:.12e}" for x in J.ravel()],
    }
    settings = {"format": 1, "robot": fingerprint, "suite": suite.to_dict(),
                "space": space.to_dict(), "generations": generations,
                "population": population, "seed": seed, "algorithm": "pymoo NSGA2"}
    text = json.dumps(settings, sort_keys=True, default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def write_checkpoint(path: str | os.PathLike[str], settings: str, state: dict[str, Any]) -> Path:
    """Write ``state`` atomically as a checkpoint file.

    Layout: a magic line, a JSON header line (settings hash, SHA-256 of the payload), then the
    pickled payload.
    """
    payload = pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)
    header = {"settings": settings, "sha256": hashlib.sha256(payload).hexdigest(),
              "generation": int(state["generation"]), "bytes": len(payload)}
    data = _CHECKPOINT_MAGIC + json.dumps(header).encode("utf-8") + b"\n" + payload
    return atomic_write_bytes(path, data)


def read_checkpoint(path: str | os.PathLike[str], settings: str) -> dict[str, Any]:
    """Read a checkpoint of the run whose settings hash is ``settings``.

    The payload is unpickled only after the magic line, the settings hash and the payload's
    SHA-256 checksum have been verified.

    Raises
    ------
    CheckpointError
        Missing, not a checkpoint, corrupted (checksum), or of another run (settings).
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as e:
        raise CheckpointError(f"cannot read checkpoint {str(p)!r}: {e}", path=p) from e
    if not data.startswith(_CHECKPOINT_MAGIC):
        raise CheckpointError(f"{str(p)!r} is not an overact_pin tuning checkpoint", path=p)
    rest = data[len(_CHECKPOINT_MAGIC):]
    head, sep, payload = rest.partition(b"\n")
    try:
        header = json.loads(head.decode("utf-8")) if sep else None
    except (UnicodeDecodeError, ValueError):
        header = None
    if not isinstance(header, dict) or not {"settings", "sha256"} <= set(header):
        raise CheckpointError(f"checkpoint {str(p)!r} is corrupted (unreadable header)", path=p)
    if header["settings"] != settings:
        raise CheckpointError(
            f"checkpoint {str(p)!r} belongs to another run (its settings hash "
            f"{str(header['settings'])[:12]}… differs from this run's {settings[:12]}…: robot, "
            "suite, search space, budget or seed changed); delete it or run without resume",
            path=p,
        )
    if hashlib.sha256(payload).hexdigest() != header["sha256"]:
        raise CheckpointError(f"checkpoint {str(p)!r} is corrupted (checksum mismatch)", path=p)
    try:
        state = pickle.loads(payload)
    except Exception as e:  # noqa: BLE001 - unpickling can raise anything
        raise CheckpointError(f"checkpoint {str(p)!r} cannot be loaded: {e}", path=p) from e
    if not isinstance(state, dict):
        raise CheckpointError(f"checkpoint {str(p)!r} holds a {type(state).__name__}, expected "
                              "the tuning state", path=p)
    return state


# ---------------------------------------------------------------------- the tuner
def _make_problem(space: SearchSpace) -> Any:
    from pymoo.core.problem import Problem

    return Problem(n_var=space.size, n_obj=2, n_ieq_constr=1, xl=np.array(space.lower),
                   xu=np.array(space.upper))


def _seed(rng: int | np.random.Generator | None) -> int:
    """Draw the integer seed of pymoo's generator from ``rng``."""
    return int(np.random.default_rng(rng).integers(0, 2**31 - 1))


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


def tune_allocator(
    robot: Robot,
    suite: ManeuverSuite | None = None,
    space: SearchSpace | None = None,
    generations: int = 10,
    population: int = 40,
    rng: int | np.random.Generator | None = 0,
    workers: int = 1,
    dask: Any = None,
    checkpoint: str | os.PathLike[str] | None = None,
    resume: bool = False,
    progress: ProgressCallback | None = None,
) -> TuningResult:
    """Tune the EKF allocator's Qd and Rd with NSGA-II on the manoeuvre suite (paper §3).

    Parameters
    ----------
    robot
        The robot.
    suite
        The manoeuvres; ``None`` = ``ManeuverSuite.for_robot(robot)`` (paper §3.1).
    space
        The search space; ``None`` = the full space, ±2 decades around the untuned default
        (:meth:`SearchSpace.default`).
    generations, population
        NSGA-II budget (paper §3.2: 10 generations of 40 individuals).
    rng
        Seed of the genetic algorithm (an int gives a reproducible run; ``resume`` needs one).
    workers
        Local worker processes evaluating each generation (1 = in this process).
    dask
        A dask.distributed scheduler address or ``Client``: evaluate on that cluster instead.
    checkpoint
        File written atomically after every generation (a run without ``resume`` overwrites
        it).
    resume
        Continue from ``checkpoint`` if it exists (else start afresh). The run's settings
        (robot, suite, space, budget, seed — not the evaluator) must be those of the
        checkpoint; ``workers``/``dask`` may differ.
    progress
        ``progress(generation, generations, info)`` after each generation, ``info`` a dict
        with ``evaluated``, ``feasible``, ``best_deviation_deg``, ``front_size``,
        ``elapsed_s``. An exception it raises stops the run (the checkpoint stays).

    Returns
    -------
    TuningResult
        Every individual, the Pareto front and the chosen design point.

    Raises
    ------
    InvalidInput
        Bad budget, workers, or a space/suite that does not fit the robot.
    CheckpointError
        ``resume`` with a checkpoint of another run, or a corrupted one.

    Example
    -------
    >>> from overact_pin import Robot
    >>> from overact_pin.maneuvers import ManeuverSuite
    >>> robot = Robot.planar_3r()
    >>> res = tune_allocator(robot, ManeuverSuite(n_directions=4), generations=2, population=4)
    >>> len(res.individuals), bool(res.individuals.feasible[res.chosen_index])
    (8, True)
    """
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.evaluator import Evaluator
    from pymoo.problems.static import StaticProblem

    if not isinstance(robot, Robot):
        raise InvalidInput(f"robot is a {type(robot).__name__}, expected an overact_pin Robot",
                           name="robot", value=robot)
    suite = ManeuverSuite.for_robot(robot) if suite is None else suite
    suite.check_robot(robot)
    space = SearchSpace.default(robot) if space is None else space
    space.check_robot(robot)
    generations = positive_int(generations, "generations")
    population = positive_int(population, "population", minimum=2)
    workers = positive_int(workers, "workers")
    if dask is not None and workers > 1:
        raise InvalidInput(f"give either workers = {workers} (local processes) or dask (a "
                           "cluster), not both", name="workers", value=workers)
    if resume and checkpoint is None:
        raise InvalidInput("resume=True needs the checkpoint file to resume from",
                           name="resume", value=resume)
    if progress is not None and not callable(progress):
        raise InvalidInput(f"progress = {progress!r}, expected a callable or None",
                           name="progress", value=progress)
    seed = _seed(rng)
    settings = settings_hash(robot, suite, space, generations, population, seed)

    state: dict[str, Any] | None = None
    if resume and checkpoint is not None and Path(checkpoint).exists():
        state = read_checkpoint(checkpoint, settings)
    if state is None:
        algorithm = NSGA2(pop_size=population, seed=seed)
        algorithm.setup(_make_problem(space), termination=("n_gen", generations), verbose=False)
        state = {"algorithm": algorithm, "generation": 0, "genes": [], "criteria": [],
                 "feasible": [], "gen": []}

    start = time.perf_counter()
    evaluator: Any = None
    try:
        for g in range(int(state["generation"]) + 1, generations + 1):
            if evaluator is None:
                if dask is not None:
                    evaluator = _DaskEvaluator(robot, suite, space, dask)
                elif workers > 1:
                    evaluator = _PoolEvaluator(robot, suite, space, workers)
                else:
                    evaluator = _SerialEvaluator(robot, suite, space)
            algorithm = state["algorithm"]
            pop = algorithm.ask()
            X = np.asarray(pop.get("X"), dtype=np.float64)
            F, ok = evaluator(X)
            G = np.where(ok, 0.0, 1.0)[:, None]
            Evaluator().eval(StaticProblem(algorithm.problem, F=F, G=G), pop)
            algorithm.tell(infills=pop)
            state["genes"].append(X)
            state["criteria"].append(F)
            state["feasible"].append(ok)
            state["gen"].append(np.full(len(X), g, dtype=np.int64))
            state["generation"] = g
            if checkpoint is not None:
                write_checkpoint(checkpoint, settings, state)
            if progress is not None:
                progress(g, generations, _progress_info(state, start))
    finally:
        if evaluator is not None:
            evaluator.close()
    return _result(state, space, suite, robot, generations, population, seed)


def _archive(state: dict[str, Any], G: int) -> Individuals:
    if state["genes"]:
        genes = np.concatenate(state["genes"])
        crit = np.concatenate(state["criteria"])
        ok = np.concatenate(state["feasible"]).astype(bool)
        gen = np.concatenate(state["gen"])
    else:
        genes, crit = np.empty((0, G)), np.empty((0, 2))
        ok, gen = np.empty(0, dtype=bool), np.empty(0, dtype=np.int64)
    return Individuals(genes=genes, criteria=crit, feasible=ok, generation=gen,
                       index=np.arange(len(genes)))


def _progress_info(state: dict[str, Any], start: float) -> dict[str, Any]:
    ind = _archive(state, state["genes"][0].shape[1])
    front = pareto_front(ind.criteria, ind.feasible)
    best = float(ind.criteria[front[0], 0]) if front.size else float("nan")
    return {"evaluated": len(ind), "feasible": int(ind.feasible.sum()),
            "best_deviation_deg": best, "front_size": int(front.size),
            "elapsed_s": time.perf_counter() - start}


def _result(state: dict[str, Any], space: SearchSpace, suite: ManeuverSuite, robot: Robot,
            generations: int, population: int, seed: int) -> TuningResult:
    ind = _archive(state, space.size)
    front = pareto_front(ind.criteria, ind.feasible)
    chosen = int(front[0]) if front.size else -1
    return TuningResult(individuals=ind, front_index=front, chosen_index=chosen, space=space,
                        suite=suite, robot=robot.name, generations=generations,
                        population=population, seed=seed)


__all__ = [
    "BLOCKS",
    "DEFAULT_DECADES",
    "Individuals",
    "SearchSpace",
    "TuningResult",
    "evaluate_genes",
    "gene_names",
    "pareto_front",
    "read_checkpoint",
    "settings_hash",
    "tune_allocator",
    "write_checkpoint",
]
