"""Generation evaluators of the genetic tuning: serial, local process pool, dask cluster.

:func:`make_evaluator` picks one from the run's ``workers``/``dask`` settings; all of them give
the same numbers bit for bit (a row never depends on its batch neighbours).
"""

from __future__ import annotations

from typing import Any

from ...maneuvers import ManeuverSuite
from ...robot import Robot
from ..parameters import TuningSpace
from .base import Evaluator, chunks, evaluate_genes
from .dask import DaskEvaluator
from .pool import PoolEvaluator
from .serial import SerialEvaluator


def make_evaluator(robot: Robot, suite: ManeuverSuite, space: TuningSpace, *,
                   workers: int = 1, dask: Any = None, backend: str = "numpy") -> Evaluator:
    """Return the evaluator of a run: dask if ``dask`` is given, a pool if ``workers > 1``.

    With ``backend="numba"`` (and no dask) the generation runs in this process, its compiled
    kernels on ``workers`` threads (no worker processes to start, nothing to recompile).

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
    """
    if dask is not None:
        return DaskEvaluator(robot, suite, space, dask=dask)
    if backend == "numba":
        return SerialEvaluator(robot, suite, space, backend="numba", workers=workers)
    if workers > 1:
        return PoolEvaluator(robot, suite, space, workers=workers)
    return SerialEvaluator(robot, suite, space)


__all__ = ["DaskEvaluator", "Evaluator", "PoolEvaluator", "SerialEvaluator", "chunks",
           "evaluate_genes", "make_evaluator"]
