"""The NSGA-II search loop of the allocator tuning (paper §3.2; any allocator, issue 15).

pymoo's NSGA-II is the open counterpart of the paper's MOGA-II.
The two objectives of the manoeuvre suite (:mod:`overact_pin.open_loop`) — the largest
direction deviation [deg] and the mean time to saturation [s] — are minimised over the genes of
a :class:`~overact_pin.tuning.SearchSpace` (the EKF's Qd, Rd) or of a
:class:`~overact_pin.tuning.ParameterSpace` (another allocator's declared tunable parameters),
10 generations of 40 individuals by default.

- The first generation of a :class:`~overact_pin.tuning.ParameterSpace` is pymoo's random
  sampling of the bounds (drawn from the run's seed) with its first individual replaced by
  the untuned default, so the search starts from what it must improve on; an EKF space keeps
  pymoo's sampling unchanged (the paper's run, bit for bit).

- Infeasible settings (stability monitor failure or non-finite values, spec §2) get a pymoo
  inequality constraint ``g = 1`` (feasible ones ``g = 0``): NSGA-II's constraint domination
  ranks every feasible individual before every infeasible one. Their criteria are recorded.
- NSGA-II is driven generation by generation through pymoo's public ask/tell interface; each
  generation is evaluated in one lock-step batch by an evaluator of
  :mod:`overact_pin.tuning.evaluators`, so the result is identical whatever the evaluator.
- After every generation the run's own state (:class:`~overact_pin.tuning.TuningState`) is
  written to a checkpoint; a resume rebuilds NSGA-II from the seed and replays the stored
  generations (the algorithm asks for the stored genes and is told the stored criteria), so it
  ends with exactly the result of an uninterrupted run.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .._validation import FloatArray, positive_int
from .._workers import check_main_guard, pool_context
from ..exceptions import CheckpointError, InvalidInput
from ..kernels.backend import resolve_backend
from ..maneuvers import ManeuverSuite
from ..open_loop.evaluate import uses_maneuver_kernel
from ..paper import GA_GENERATIONS, GA_POPULATION
from ..robot import Robot
from .checkpoint import TuningState, read_checkpoint, settings_hash, write_checkpoint
from .evaluators import Evaluator, make_evaluator
from .parameters import ParameterSpace, TuningSpace, space_for
from .result import Individuals, TuningResult, pareto_front
from .space import SearchSpace

#: ``progress(generation, generations, info)`` after each generation (and its checkpoint).
ProgressCallback = Callable[[int, int, dict[str, Any]], Any]


def _seed(rng: int | np.random.Generator | None) -> int:
    """Draw the integer seed of pymoo's generator from ``rng``."""
    if isinstance(rng, bool) or not (rng is None or isinstance(rng, (int, np.integer,
                                                                     np.random.Generator))):
        raise InvalidInput(f"rng = {rng!r}, expected an int seed, a numpy Generator or None",
                           name="rng", value=rng)
    try:
        return int(np.random.default_rng(rng).integers(0, 2**31 - 1))
    except ValueError as e:  # a negative seed
        raise InvalidInput(f"rng = {rng!r}: {e}", name="rng", value=rng) from e


class _NSGA2:
    """pymoo's NSGA-II behind two calls: ``ask() -> genes`` and ``tell(criteria, feasible)``."""

    def __init__(self, space: TuningSpace, *, population: int, generations: int,
                 seed: int) -> None:
        from pymoo.algorithms.moo.nsga2 import NSGA2
        from pymoo.core.evaluator import Evaluator as PymooEvaluator
        from pymoo.core.problem import Problem
        from pymoo.problems.static import StaticProblem

        self._static, self._evaluator = StaticProblem, PymooEvaluator()
        xl, xu = np.array(space.lower), np.array(space.upper)
        problem = Problem(n_var=space.size, n_obj=2, n_ieq_constr=1, xl=xl, xu=xu)
        if isinstance(space, ParameterSpace):
            first = _first_generation(space, population, seed)
            self._algorithm = NSGA2(pop_size=population, seed=seed, sampling=first)
        else:
            self._algorithm = NSGA2(pop_size=population, seed=seed)
        self._algorithm.setup(problem, termination=("n_gen", generations), verbose=False)
        self._pop: Any = None

    def ask(self) -> FloatArray:
        self._pop = self._algorithm.ask()
        return np.asarray(self._pop.get("X"), dtype=np.float64)

    def tell(self, criteria: FloatArray, feasible: np.ndarray) -> None:
        G = np.where(feasible, 0.0, 1.0)[:, None]
        problem = self._static(self._algorithm.problem, F=criteria, G=G)
        self._evaluator.eval(problem, self._pop)
        self._algorithm.tell(infills=self._pop)
        self._pop = None

    def rng_state(self) -> dict[str, Any]:
        """Return the numpy bit-generator state of the algorithm's random generator (JSON-able)."""
        return dict(self._algorithm.random_state.bit_generator.state)


def _first_generation(space: ParameterSpace, population: int, seed: int) -> FloatArray:
    """Uniform draws in the bounds (P, G) from ``seed``, row 0 the untuned default (clipped)."""
    lo, hi = np.array(space.lower), np.array(space.upper)
    X = lo + (hi - lo) * np.random.default_rng(seed).random((population, space.size))
    X[0] = np.clip(space.default_genes, lo, hi)
    return X


def _replay(nsga: _NSGA2, state: TuningState, path: Path) -> None:
    """Drive a fresh NSGA-II through the generations stored in ``state``."""
    for g in range(1, state.generation + 1):
        rows = state.rows(g)
        X = nsga.ask()
        if X.shape != state.genes[rows].shape or not np.array_equal(X, state.genes[rows]):
            raise CheckpointError(
                f"checkpoint {str(path)!r}: NSGA-II does not ask for the stored genes of "
                f"generation {g} (another pymoo version?); delete it or run without resume",
                path=path)
        nsga.tell(state.criteria[rows], state.feasible[rows])
    if state.generation and nsga.rng_state() != state.rng_state:
        raise CheckpointError(
            f"checkpoint {str(path)!r}: replaying its {state.generation} generations does not "
            "end in the stored generator state (another pymoo version?); delete it or run "
            "without resume", path=path)


def tune_allocator(
    robot: Robot,
    suite: ManeuverSuite | None = None,
    space: TuningSpace | None = None,
    *,
    allocator: str | None = None,
    generations: int = GA_GENERATIONS,
    population: int = GA_POPULATION,
    rng: int | np.random.Generator | None = 0,
    workers: int = 1,
    dask: Any = None,
    checkpoint: str | os.PathLike[str] | None = None,
    resume: bool = False,
    progress: ProgressCallback | None = None,
    backend: str | None = None,
) -> TuningResult:
    """Tune an allocator with NSGA-II on the manoeuvre suite (paper §3; the EKF's Qd, Rd).

    Parameters
    ----------
    robot
        The robot.
    suite
        The manoeuvres; ``None`` = ``ManeuverSuite.for_robot(robot)`` (paper §3.1).
    space
        The search space; ``None`` = the default space of ``allocator``
        (:func:`~overact_pin.tuning.space_for`: for the EKF the full space, ±2 decades around
        the untuned default, :meth:`SearchSpace.default`; for another allocator the
        parameters its parameter class declares tunable).
    allocator
        Registry name of the allocator to tune (``"ekf"``, ``"dls"``, ``"gradient_projection"``,
        ``"qp"``, ...); ``None`` = the space's (``"ekf"`` without a space).
    generations, population
        NSGA-II budget (paper §3.2: 10 generations of 40 individuals).
    rng
        Seed of the genetic algorithm (an int gives a reproducible run; ``resume`` needs one).
    workers
        Local worker processes evaluating each generation (1 = in this process), except
        where a generation runs as the one compiled manoeuvre kernel (the EKF on a planar arm
        with numba: ``workers`` threads in this process). Worker processes start with
        forkserver (else spawn) and import your script again, so a script must call
        ``tune_allocator(..., workers=2)`` under ``if __name__ == "__main__":``; a call from
        the top level of a script without that guard raises :class:`InvalidInput` before any
        process starts. Workers end when the calling process dies.
    dask
        A dask.distributed scheduler address or ``Client``: evaluate on that cluster instead.
    checkpoint
        File written atomically after every generation (a run without ``resume`` overwrites
        it); its format is described in :mod:`overact_pin.tuning.checkpoint`.
    resume
        Continue from ``checkpoint`` if it exists (else start afresh). The run's settings
        (robot, suite, space, budget, seed — not the evaluator) must be those of the
        checkpoint; ``workers``/``dask`` may differ.
    progress
        ``progress(generation, generations, info)`` after each generation, ``info`` a dict
        with ``evaluated``, ``feasible``, ``best_deviation_deg``, ``front_size``,
        ``elapsed_s``. An exception it raises stops the run (the checkpoint stays).
    backend
        ``"numba"``, ``"numpy"`` or ``None`` (numba where it imports,
        :func:`overact_pin.kernels.backend.resolve_backend`), in this process and in the
        workers. ``workers > 1`` starts worker processes, except where a generation runs as
        the one compiled manoeuvre kernel (the EKF on a planar arm with numba): then it runs in
        this process on ``workers`` threads
        (:func:`overact_pin.tuning.evaluators.make_evaluator`).

    Returns
    -------
    TuningResult
        Every individual, the Pareto front and the chosen design point.

    Raises
    ------
    InvalidInput
        Bad budget, workers, a space/suite that does not fit the robot, or a space of
        another allocator than ``allocator``; ``workers > 1`` called outside
        ``if __name__ == "__main__":`` in a script.
    CheckpointError
        ``resume`` with a checkpoint of another run, a corrupted one, or one that the
        installed NSGA-II does not replay.

    Example
    -------
    >>> from overact_pin import Robot
    >>> from overact_pin.maneuvers import ManeuverSuite
    >>> robot = Robot.planar_3r()
    >>> res = tune_allocator(robot, ManeuverSuite(n_directions=4), generations=2, population=4)
    >>> len(res.individuals), bool(res.individuals.feasible[res.chosen_index])
    (8, True)
    >>> dls = tune_allocator(robot, ManeuverSuite(n_directions=4), allocator="dls",
    ...                      generations=2, population=4)
    >>> dls.space.names, type(dls.chosen).__name__
    (('damping',), 'DLSParams')
    """
    if not isinstance(robot, Robot):
        raise InvalidInput(f"robot is a {type(robot).__name__}, expected an overact_pin Robot",
                           name="robot", value=robot)
    suite = ManeuverSuite.for_robot(robot) if suite is None else suite
    suite.check_robot(robot)
    if space is None:
        space = space_for(robot, "ekf" if allocator is None else allocator)
    elif not isinstance(space, (SearchSpace, ParameterSpace)):
        raise InvalidInput(f"space is a {type(space).__name__}, expected a SearchSpace or a "
                           "ParameterSpace", name="space", value=space)
    elif allocator is not None and allocator != space.allocator:
        raise InvalidInput(f"allocator = {allocator!r} but the space is of the "
                           f"{space.allocator!r} allocator; give one of them",
                           name="allocator", value=allocator)
    space.check_robot(robot)
    generations = positive_int(generations, "generations")
    population = positive_int(population, "population", minimum=2)
    workers = positive_int(workers, "workers")
    backend = resolve_backend(backend)
    if dask is not None and workers > 1:
        raise InvalidInput(f"give either workers = {workers} (local processes) or dask (a "
                           "cluster), not both", name="workers", value=workers)
    if dask is None and workers > 1 and not uses_maneuver_kernel(
            robot, suite, allocator=space.allocator, backend=backend):  # worker processes
        check_main_guard("tune_allocator", workers, pool_context().get_start_method())
    if resume and checkpoint is None:
        raise InvalidInput("resume=True needs the checkpoint file to resume from",
                           name="resume", value=resume)
    if progress is not None and not callable(progress):
        raise InvalidInput(f"progress = {progress!r}, expected a callable or None",
                           name="progress", value=progress)
    seed = _seed(rng)
    settings = settings_hash(robot, suite, space, generations=generations,
                             population=population, seed=seed)

    state = TuningState.empty(genes=space.size, seed=seed)
    if resume and checkpoint is not None and Path(checkpoint).exists():
        state = read_checkpoint(checkpoint, settings)
    if state.generation < generations:
        nsga = _NSGA2(space, population=population, generations=generations, seed=seed)
        if state.generation:
            _replay(nsga, state, Path(str(checkpoint)))
        state = _search(nsga, state, robot, suite, space, generations=generations,
                        workers=workers, dask=dask, checkpoint=checkpoint, settings=settings,
                        progress=progress, backend=backend)
    return _result(state, space, suite, robot, generations, population, seed)


def _search(nsga: _NSGA2, state: TuningState, robot: Robot, suite: ManeuverSuite,
            space: TuningSpace, *, generations: int, workers: int, dask: Any,
            checkpoint: str | os.PathLike[str] | None, settings: str,
            progress: ProgressCallback | None, backend: str) -> TuningState:
    """Run the generations after ``state.generation`` up to ``generations``."""
    start = time.perf_counter()
    evaluator: Evaluator | None = None
    try:
        for g in range(state.generation + 1, generations + 1):
            if evaluator is None:
                evaluator = make_evaluator(robot, suite, space, workers=workers, dask=dask,
                                           backend=backend)
            X = nsga.ask()
            F, ok = evaluator(X)
            nsga.tell(F, ok)
            state = state.append(X, F, ok, rng_state=nsga.rng_state())
            if checkpoint is not None:
                write_checkpoint(checkpoint, settings, state)
            if progress is not None:
                progress(g, generations, _progress_info(state, start))
    finally:
        if evaluator is not None:
            evaluator.close()
    return state


def _archive(state: TuningState) -> Individuals:
    return Individuals(genes=state.genes, criteria=state.criteria, feasible=state.feasible,
                       generation=state.born, index=np.arange(len(state.genes)))


def _progress_info(state: TuningState, start: float) -> dict[str, Any]:
    ind = _archive(state)
    front = pareto_front(ind.criteria, ind.feasible)
    best = float(ind.criteria[front[0], 0]) if front.size else float("nan")
    return {"evaluated": len(ind), "feasible": int(ind.feasible.sum()),
            "best_deviation_deg": best, "front_size": int(front.size),
            "elapsed_s": time.perf_counter() - start}


def _result(state: TuningState, space: TuningSpace, suite: ManeuverSuite, robot: Robot,
            generations: int, population: int, seed: int) -> TuningResult:
    ind = _archive(state)
    front = pareto_front(ind.criteria, ind.feasible)
    chosen = int(front[0]) if front.size else -1
    return TuningResult(individuals=ind, front_index=front, chosen_index=chosen, space=space,
                        suite=suite, robot=robot.name, generations=generations,
                        population=population, seed=seed)


__all__ = ["ProgressCallback", "tune_allocator"]
