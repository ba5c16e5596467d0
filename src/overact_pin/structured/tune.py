"""Entry point: tune fixed-structure controllers against soft and hard H-infinity requirements.

:func:`tune_structured` compiles the problem (:class:`~.problem.StructuredProblem`), runs the
nominal start and ``n_starts - 1`` seeded random starts (in a process pool with ``workers``),
keeps the best, certifies every value exactly on the denser certification models and, when
the certification finds a violated hard requirement, adds the offending models (and the peak
frequencies the grid missed) to the optimisation and polishes again.

Parallel starts are deterministic for any worker count: each start is a pure function of its
start point, the start points are drawn in the parent from ``rng``, and the best is chosen in
start order. With the ``spawn`` / ``forkserver`` start methods a worker re-imports the user's
script, so the call must sit under ``if __name__ == "__main__":``; a call without the guard
(from the script's top level, or from such a re-import) raises an error that says so, and the
workers end when the calling process dies (:mod:`overact_pin._workers`).
"""

from __future__ import annotations

import math
import multiprocessing
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any

import numpy as np

from .._validation import positive_int
from .._workers import check_main_guard, watch_parent
from ..exceptions import InfeasibleSpecification, InvalidInput, SolverError
from .problem import StructuredProblem
from .requirements import Requirement
from .result import StructuredResult
from .solver import StartResult

_ROUNDS = 4
# A certification model whose soft value exceeds the optimised one by this (relative) joins the
# optimisation (the optimised values are sampled lower bounds accurate to ~1e-6 or better).
_SOFT_TOL = 1e-4
# Models per requirement in the initial active set (the worst at the nominal start).
_ACTIVE_PER_REQUIREMENT = 2
# Model counts above which the optimisation starts on an active set (tune_structured(active=)).
_ACTIVE_ABOVE = 32
# Iterations of the screening runs from every start (the best is then polished).
_SCREEN_ITER = 60
# A screened start counts as feasible up to this excess over the hard target (its short line
# searches stop a few 1e-11 off the kink; the polish that follows lands on it).
_SCREEN_HARD_TOL = 1e-6
# Before the polish, models within this fraction of a requirement's worst value join the set.
_NEAR = 0.03

_WORKER: StructuredProblem | None = None


def _init_worker(problem: StructuredProblem) -> None:
    global _WORKER
    watch_parent()
    _WORKER = problem


def _run(args: tuple[int, np.ndarray, int]) -> StartResult:
    index, x0, max_iter = args
    if _WORKER is None:  # pragma: no cover - set by the initializer
        raise RuntimeError("worker not initialised")
    return _WORKER.run_start(index, x0, max_iter, final=False)


def _best(starts: Sequence[StartResult], target: float, tol: float = 0.0) -> StartResult:
    feas = [s for s in starts if s.stable and s.hard <= target + tol]
    if feas:
        return min(feas, key=lambda s: (s.soft, s.index))
    stable = [s for s in starts if s.stable]
    if stable:
        return min(stable, key=lambda s: (s.hard, s.index))
    return min(starts, key=lambda s: (s.alpha, s.index))


def tune_structured(
    systems: Sequence[Any],
    requirements: Sequence[Requirement],
    *,
    inputs: Sequence[str] = (),
    points: Sequence[str] = (),
    n_starts: int = 4,
    rng: int | np.random.Generator | None = 0,
    workers: int = 1,
    mp_context: str | None = None,
    omega: Any = None,
    eps: float = 1e-7,
    margin: float = 1e-4,
    max_iter: int = 200,
    raise_infeasible: bool = True,
    active: bool | None = None,
    starts: Sequence[Any] = (),
    polish: str = "bundle",
    points_per_decade: int = 10,
) -> StructuredResult:
    """Tune the blocks of a named-signal block diagram against H-infinity requirements.

    Minimises the worst soft requirement subject to every hard requirement <= 1, on every
    model, with every closed loop stable (spectral abscissa <= -eps).

    Parameters
    ----------
    systems
        Fixed components (python-control systems with named signals, e.g. plants and
        ``control.summing_junction`` s; :class:`~.models.ModelSet` s; :class:`~.models.Delay` s)
        and tunable blocks (:mod:`.blocks`), connected by signal name.
    requirements
        :mod:`.requirements` objects, each ``hard=True`` or soft.
    inputs
        External input signal names.
    points
        Analysis points (signal names) for S, T and margins.
    n_starts
        Starts: the blocks' initial values, then ``starts``, then random ones up to
        ``n_starts`` in all.
    rng
        Seed or generator of the random starts; same seed, same result, for any ``workers``.
    workers
        Processes for the starts (1: in this process). With spawn / forkserver they import
        your script again: call ``tune_structured`` under ``if __name__ == "__main__":`` (a
        call from a script's top level without it raises :class:`InvalidInput`).
    mp_context
        Start method of the pool (default: multiprocessing's default).
    omega
        Optimisation frequency grid [rad/s] (default ``points_per_decade``, see there).
    eps
        Stability margin [rad/s].
    margin
        The optimiser aims at hard values <= 1 - margin.
    max_iter
        BFGS iterations per local run.
    raise_infeasible
        Raise :class:`~overact_pin.exceptions.InfeasibleSpecification` when no stable design
        meets the hard requirements (otherwise return the result with ``feasible=False``).
    active
        Optimise on an active set of models (default: when there are more than
        ``_ACTIVE_ABOVE`` = 32; below, evaluating every model costs less than the second
        polish that certifying an active set's design usually triggers): the two
        worst models per requirement at the nominal start; every certification model that
        violates a hard requirement or exceeds the optimised soft value then joins it and
        the design is polished again, so the result is certified on all models.
    starts
        Further start points (each (p,) in the order of the parameter names), tried after the
        blocks' initial values and before the random starts (e.g. good points of a cheaper
        screening). They count in ``n_starts`` (all are run even if more).
    polish
        Final polish of the best start: ``"bundle"`` (proximal bundle steps,
        :mod:`.bundle`) or ``"full"`` (BFGS restarted while it improves, then the bundle:
        slower, at times a slightly lower value in a flat valley).
    points_per_decade
        Density of the default optimisation grid (searched 4 times denser around every
        near-worst peak, then refined by a parabolic step; the certification is exact in any
        case and adds the peaks the grid missed). 10 instead of the engine's 20: on the MIMO
        benchmark the run is 1.5x faster for the same certified optimum (to 1e-5; with 8 the
        two-parameter brute-force test misses its optimum by 1.7e-3).

    Returns
    -------
    StructuredResult

    Raises
    ------
    InvalidInput, UnknownName
        Bad systems, signals, blocks, bounds or requirements (the message names the item);
        ``workers > 1`` with spawn / forkserver outside ``if __name__ == "__main__":``.
    SolverError
        A worker process died (with spawn / forkserver, typically a script without the
        ``if __name__ == "__main__":`` guard: the message says so).
    InfeasibleSpecification
        No start stabilises every model, or the hard requirements are not met; carries
        ``best`` (the best worst hard value, or the best spectral abscissa) and ``result``.

    Example
    -------
    >>> import control
    >>> from overact_pin.structured import PI, Sensitivity, ComplementarySensitivity
    >>> G = control.tf([10.0], [1.0, 10.0, 0.0], inputs="u", outputs="y")
    >>> s = control.tf("s")
    >>> res = tune_structured(
    ...     [G, control.summing_junction(["r", "-y"], "e"), PI("K", "e", "u")],
    ...     [Sensitivity("y", max_gain=s**2 / (s**2 + 4.2 * s + 9)),
    ...      ComplementarySensitivity("y", bound=1.5, hard=True)],
    ...     inputs=["r"], points=["y"], n_starts=2)
    >>> res.feasible, round(res.soft_value, 3)
    (True, 1.42)
    """
    n_starts = positive_int(n_starts, "n_starts")
    if polish not in ("bundle", "full"):
        raise InvalidInput(f"polish = {polish!r}, expected 'bundle' or 'full'",
                           name="polish", value=polish)
    workers = positive_int(workers, "workers")
    max_iter = positive_int(max_iter, "max_iter")
    try:
        gen = np.random.default_rng(rng)
    except (TypeError, ValueError) as e:
        raise InvalidInput(f"rng = {rng!r}, expected an int seed, a numpy Generator or None",
                           name="rng", value=rng) from e
    ctx = multiprocessing.get_context(mp_context)
    check_main_guard("tune_structured", min(workers, n_starts), ctx.get_start_method())
    prob = StructuredProblem(systems, requirements, inputs=inputs, points=points, omega=omega,
                             points_per_decade=points_per_decade,
                             eps=eps, margin=margin)
    given = [_start(prob, x, k) for k, x in enumerate(starts)]
    x_starts = [prob.initial, *given] + [prob.random_start(gen)
                                         for _ in range(n_starts - 1 - len(given))]
    n_starts = len(x_starts)
    n_models = prob.net.n_models
    if active is None:
        active = n_models > _ACTIVE_ABOVE
    if active and n_models > 2:
        prob.restrict(_active_set(prob, x_starts[0]))
    tasks = [(i, x, min(max_iter, _SCREEN_ITER)) for i, x in enumerate(x_starts)]
    if workers > 1 and n_starts > 1:
        try:
            with ProcessPoolExecutor(max_workers=min(workers, n_starts), mp_context=ctx,
                                     initializer=_init_worker, initargs=(prob,)) as pool:
                starts = list(pool.map(_run, tasks))
        except BrokenProcessPool as e:
            method = ctx.get_start_method()
            hint = (f" With the start method {method!r} every worker re-imports your script: "
                    "if it calls tune_structured at import, put the call under "
                    "'if __name__ == \"__main__\":'."
                    if method in ("spawn", "forkserver") else "")
            raise SolverError(f"a worker process of tune_structured died.{hint}",
                              workers=workers, start_method=method) from e
    else:
        starts = [prob.run_start(*t, final=False) for t in tasks]
    best = _best(starts, prob.target, _SCREEN_HARD_TOL)
    history = [tuple(s.history) for s in starts]
    if best.stable:  # polish the best start to full accuracy
        if len(prob.engines[0].models) < n_models:
            prob.restrict(_near_active(prob, best.x, prob.engines[0].models))
        best = prob.run_start(best.index, best.x, max_iter, final=True, polish=polish)
        history.append(tuple(best.history))
    if not best.stable:
        raise InfeasibleSpecification(
            f"no start stabilises every model: the best worst spectral abscissa reached is "
            f"{best.alpha:.6g} rad/s (> -eps = {-prob.eps:g}) over {n_starts} starts",
            requirement="stability", best=best.alpha)
    x = best.x
    rounds = 0
    for rounds in range(1, _ROUNDS + 1):  # noqa: B007 - the count is reported
        cert = prob.certify(x)
        vals = cert.values
        bad_models = set(np.flatnonzero(cert.alpha > -prob.eps).tolist())
        for i in prob.hard_idx:
            bad_models |= set(np.flatnonzero(vals[i] > 1.0).tolist())
        soft_seen = best.soft
        if prob.soft_idx and np.isfinite(soft_seen):
            # a model outside the active set that is worse for the soft objective
            for i in prob.soft_idx:
                bad_models |= set(np.flatnonzero(vals[i] > soft_seen * (1 + _SOFT_TOL)).tolist())
        if not bad_models or rounds == _ROUNDS or best.hard > prob.target:
            break  # met, out of rounds, or not met even where optimised: no new information
        # optimise on the violating models too, with the peaks the grid missed
        extra_w = [float(cert.peaks[i, j]) for i in prob.hard_idx for j in bad_models
                   if np.isfinite(cert.peaks[i, j]) and cert.peaks[i, j] > 0]
        prob.add_models(sorted(bad_models), extra_w)
        r = prob.run_start(best.index, x, max_iter, polish=polish)
        history.append(tuple(r.history))
        if r.stable:
            x = r.x
            best = r
    result = _result(prob, x, cert, starts, best.index, history, rounds)
    if raise_infeasible and not result.feasible:
        what = ("unstable at some certification model"
                if np.any(result.spectral_abscissa > -prob.eps) else
                f"the worst hard requirement value is {result.hard_value:.6g} > 1")
        worst = int(np.argmax(vals[prob.hard_idx].max(axis=1))) if prob.hard_idx else 0
        raise InfeasibleSpecification(
            f"hard requirements not met: {what} (requirement "
            f"{result.labels[prob.hard_idx[worst]] if prob.hard_idx else 'stability'!r})",
            requirement=result.labels[prob.hard_idx[worst]] if prob.hard_idx else "stability",
            best=result.hard_value, result=result)
    return result


def _start(prob: StructuredProblem, x: Any, k: int) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    p = len(prob.param_names)
    if arr.shape != (p,) or not np.all(np.isfinite(arr)):
        raise InvalidInput(f"starts[{k}] = {arr.tolist()}, expected {p} finite values for "
                           f"{list(prob.param_names)}",
                           name=f"starts[{k}]", value=arr)
    if np.any(arr < prob.lower) or np.any(arr > prob.upper):
        raise InvalidInput(f"starts[{k}] = {arr.tolist()} is outside the parameter bounds",
                           name=f"starts[{k}]", value=arr)
    return arr


def _active_set(prob: StructuredProblem, x0: np.ndarray) -> list[int]:
    """Return the worst models per requirement at ``x0`` and the least stable one."""
    ev = prob.full_engine.evaluate(x0, force_values=True)
    vals = np.where(np.isfinite(ev.values), ev.values, np.finfo(float).max)
    chosen: set[int] = {int(np.argmax(ev.alpha))}
    for i in range(vals.shape[0]):
        chosen |= set(np.argsort(-vals[i], kind="stable")[:_ACTIVE_PER_REQUIREMENT].tolist())
    return sorted(chosen)


def _near_active(prob: StructuredProblem, x: np.ndarray, current: np.ndarray) -> list[int]:
    """Return ``current`` plus every model within ``_NEAR`` of a worst value at ``x``."""
    ev = prob.full_engine.evaluate(x, force_values=True)
    chosen = set(current.tolist()) | set(np.flatnonzero(ev.alpha > -prob.eps).tolist())
    for i in range(ev.values.shape[0]):
        v = ev.values[i]
        if np.all(np.isfinite(v)):
            chosen |= set(np.flatnonzero(v >= (1 - _NEAR) * v.max()).tolist())
    return sorted(chosen)


def _result(prob: StructuredProblem, x: np.ndarray, cert: Any, starts: Sequence[StartResult],
            best: int, history: list[tuple[float, ...]], rounds: int) -> StructuredResult:
    vals = cert.values
    soft = float(vals[prob.soft_idx].max()) if prob.soft_idx else 0.0
    hard = float(vals[prob.hard_idx].max()) if prob.hard_idx else -math.inf
    stable = bool(np.all(cert.alpha <= -prob.eps))
    blocks = {}
    for b, sl in zip(prob.net.blocks, prob.net.param_slices, strict=True):
        blocks[b.name] = b.system(x[sl])
    labels = tuple(s.label for s in prob.specs)
    opt = prob.engines[0].evaluate(x).values
    model_labels = prob.cert_labels
    return StructuredResult(
        blocks=blocks,
        parameters={n: float(v) for n, v in zip(prob.param_names, x, strict=True)},
        x=np.array(x, dtype=float),
        labels=labels,
        hard=prob.hard_flags,
        values=vals,
        peak_omega=cert.peaks,
        cross_check=cert.cross,
        worst_model=tuple(int(np.argmax(v)) for v in vals),
        model_labels=model_labels,
        soft_value=soft,
        hard_value=hard,
        feasible=stable and (hard <= 1.0),
        spectral_abscissa=cert.alpha,
        optimised_values=opt,
        history=tuple(history),
        start_values=np.array([[s.soft, s.hard, float(s.stable)] for s in starts]),
        best_start=best,
        rounds=rounds,
        problem=prob,
    )


__all__ = ["tune_structured"]
