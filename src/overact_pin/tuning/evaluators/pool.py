"""Evaluate a generation on local worker processes (forkserver, else spawn), in chunks."""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any

import numpy as np

from ..._validation import FloatArray
from ...exceptions import SolverError
from ...maneuvers import ManeuverSuite
from ...robot import Robot
from ..parameters import TuningSpace
from .base import chunks, evaluate_genes

_WORKER: dict[str, Any] = {}


def _worker_init(robot: Robot, suite: ManeuverSuite, space: TuningSpace) -> None:
    """Process-pool initializer: keep the problem in the worker (sent once per worker)."""
    _WORKER["args"] = (robot, suite, space)


def _worker_eval(genes: FloatArray) -> tuple[FloatArray, np.ndarray]:
    robot, suite, space = _WORKER["args"]
    return evaluate_genes(robot, suite, space, genes=genes)


class PoolEvaluator:
    """Evaluates a generation on ``workers`` local processes (forkserver, else spawn)."""

    def __init__(self, robot: Robot, suite: ManeuverSuite, space: TuningSpace,
                 workers: int) -> None:
        methods = multiprocessing.get_all_start_methods()
        ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
        self.workers = workers
        self._pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx,
                                         initializer=_worker_init,
                                         initargs=(robot, suite, space))

    def __call__(self, genes: FloatArray) -> tuple[FloatArray, np.ndarray]:
        """Criteria (P, 2) and feasibility (P,) of the gene vectors (P, G)."""
        try:
            futures = [self._pool.submit(_worker_eval, genes[c])
                       for c in chunks(len(genes), self.workers)]
            parts = [f.result() for f in futures]
        except BrokenProcessPool as e:
            raise SolverError(f"a tuning worker process died ({e}); retry with workers=1 to see "
                              "the error") from e
        return (np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]))

    def close(self) -> None:
        """Stop the worker processes."""
        self._pool.shutdown(wait=True, cancel_futures=True)
