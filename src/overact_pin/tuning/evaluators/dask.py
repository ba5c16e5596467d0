"""Evaluate a generation on a dask.distributed cluster (one chunk per worker thread)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..._validation import FloatArray
from ...exceptions import InvalidInput, SolverError
from ...kernels.backend import resolve_backend
from ...maneuvers import ManeuverSuite
from ...robot import Robot
from ..parameters import TuningSpace
from .base import chunks, evaluate_genes


def _dask_eval(args: tuple[Robot, ManeuverSuite, TuningSpace], genes: FloatArray,
               backend: str) -> tuple[FloatArray, np.ndarray]:
    # one chunk per worker thread: each on one kernel thread
    return evaluate_genes(*args, genes=genes, backend=backend, workers=1)


class DaskEvaluator:
    """Evaluates a generation on a dask.distributed cluster (one chunk per worker thread).

    Every chunk is evaluated with ``backend``; with ``"numba"`` the cluster's workers need
    numba installed (each compiles or loads the kernels once).
    """

    def __init__(self, robot: Robot, suite: ManeuverSuite, space: TuningSpace, *,
                 dask: Any, backend: str = "numpy") -> None:
        self.backend = resolve_backend(backend)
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
        """Criteria (P, 2) and feasibility (P,) of the gene vectors (P, G)."""
        futures = [self._client.submit(_dask_eval, self._args, genes[c], self.backend,
                                       pure=False)
                   for c in chunks(len(genes), self._slots)]
        parts = self._client.gather(futures)
        return (np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]))

    def close(self) -> None:
        """Disconnect if this evaluator opened the client."""
        if self._own:
            self._client.close()
