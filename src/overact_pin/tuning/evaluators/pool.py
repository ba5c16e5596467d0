"""Evaluate a generation on local worker processes (forkserver, else spawn), in chunks.

Both start methods make every worker import the user's script again, so a script must start a
parallel tuning under ``if __name__ == "__main__":``; a call without the guard is refused with
an error that says so (:func:`overact_pin._workers.check_main_guard`). Each worker ends itself
when the process that started it dies (:func:`overact_pin._workers.watch_parent`).
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any

import numpy as np

from ..._validation import FloatArray
from ..._workers import check_main_guard, pool_context, watch_parent
from ...exceptions import SolverError
from ...kernels.backend import resolve_backend
from ...maneuvers import ManeuverSuite
from ...robot import Robot
from ..parameters import TuningSpace
from .base import chunks, evaluate_genes

_WORKER: dict[str, Any] = {}


def _worker_init(robot: Robot, suite: ManeuverSuite, space: TuningSpace, backend: str) -> None:
    """Process-pool initializer: keep the problem in the worker (sent once per worker)."""
    watch_parent()
    _WORKER["args"] = (robot, suite, space)
    _WORKER["backend"] = backend


def _worker_eval(genes: FloatArray) -> tuple[FloatArray, np.ndarray]:
    robot, suite, space = _WORKER["args"]
    # one thread per worker process: the processes are the run's ``workers``
    return evaluate_genes(robot, suite, space, genes=genes, backend=_WORKER["backend"],
                          workers=1)


class PoolEvaluator:
    """Evaluates a generation on ``workers`` local processes (forkserver, else spawn).

    Each process evaluates its chunk with ``backend`` (``"numpy"`` or ``"numba"``) on one
    thread.

    Raises
    ------
    InvalidInput
        Called from the top level of a script without ``if __name__ == "__main__":`` (every
        worker would run the script again).
    """

    def __init__(self, robot: Robot, suite: ManeuverSuite, space: TuningSpace, *,
                 workers: int, backend: str = "numpy") -> None:
        backend = resolve_backend(backend)
        ctx = pool_context()
        check_main_guard("tune_allocator", workers, ctx.get_start_method())
        self.workers, self.backend = workers, backend
        self._pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx,
                                         initializer=_worker_init,
                                         initargs=(robot, suite, space, backend))

    def __call__(self, genes: FloatArray) -> tuple[FloatArray, np.ndarray]:
        """Criteria (P, 2) and feasibility (P,) of the gene vectors (P, G)."""
        try:
            futures = [self._pool.submit(_worker_eval, genes[c])
                       for c in chunks(len(genes), self.workers)]
            parts = [f.result() for f in futures]
        except BrokenProcessPool as e:
            raise SolverError(f"a tuning worker process died ({e}); if your script starts the "
                              "tuning at import, put the call under 'if __name__ == "
                              "\"__main__\":'; else retry with workers=1 to see the error") from e
        return (np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]))

    def close(self) -> None:
        """Stop the worker processes."""
        self._pool.shutdown(wait=True, cancel_futures=True)
