"""Generation evaluators of the genetic tuning: serial, local process pool, dask cluster.

:func:`make_evaluator` picks one from the run's ``workers``/``dask`` settings; all of them give
the same numbers bit for bit (a row never depends on its batch neighbours).
"""

from __future__ import annotations

from typing import Any

from ...kernels.backend import resolve_backend
from ...maneuvers import ManeuverSuite
from ...open_loop.evaluate import uses_maneuver_kernel
from ...robot import Robot
from ..parameters import TuningSpace
from .base import Evaluator, chunks, evaluate_genes
from .dask import DaskEvaluator
from .pool import PoolEvaluator
from .serial import SerialEvaluator


def make_evaluator(robot: Robot, suite: ManeuverSuite, space: TuningSpace, *,
                   workers: int = 1, dask: Any = None, backend: str | None = None) -> Evaluator:
    """Return the evaluator of a run: dask if ``dask`` is given, a pool if ``workers > 1``.

    ``backend`` (``None``: numba where it imports) is that of every evaluation, in this
    process or in the workers. The one exception to the pool: when the generation runs as the
    one compiled manoeuvre kernel (the EKF on a planar arm with numba,
    :func:`overact_pin.open_loop.evaluate.uses_maneuver_kernel`) it runs in this process on
    ``workers`` threads (no worker processes to start, nothing to load again). Elsewhere the
    batch's Python driver would hold one core, so ``workers > 1`` starts worker processes,
    each on one thread. Every choice gives the same numbers bit for bit.

    Example
    -------
    >>> from overact_pin import Robot
    >>> from overact_pin.maneuvers import ManeuverSuite
    >>> from overact_pin.tuning import SearchSpace
    >>> robot = Robot.planar_3r()
    >>> ev = make_evaluator(robot, ManeuverSuite(n_directions=4), SearchSpace.default(robot))
    >>> type(ev).__name__
    'SerialEvaluator'
    >>> ev.close()

    Raises
    ------
    UnknownName
        ``backend`` is not a known backend.
    """
    backend = resolve_backend(backend)
    if dask is not None:
        return DaskEvaluator(robot, suite, space, dask=dask, backend=backend)
    if workers > 1 and not uses_maneuver_kernel(robot, suite, allocator=space.allocator,
                                                backend=backend):
        return PoolEvaluator(robot, suite, space, workers=workers, backend=backend)
    return SerialEvaluator(robot, suite, space, backend=backend, workers=workers)

__all__ = ["DaskEvaluator", "Evaluator", "PoolEvaluator", "SerialEvaluator", "chunks",
           "evaluate_genes", "make_evaluator"]
