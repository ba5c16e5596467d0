"""Evaluate a generation in this process, as one batch."""

from __future__ import annotations

import numpy as np

from ..._validation import FloatArray
from ...maneuvers import ManeuverSuite
from ...robot import Robot
from ..parameters import TuningSpace
from .base import evaluate_genes


class SerialEvaluator:
    """Evaluates a generation in this process (one batch; with numba, ``workers`` threads)."""

    def __init__(self, robot: Robot, suite: ManeuverSuite, space: TuningSpace, *,
                 backend: str = "numpy", workers: int | None = None) -> None:
        self.args = (robot, suite, space)
        self.backend, self.workers = backend, workers

    def __call__(self, genes: FloatArray) -> tuple[FloatArray, np.ndarray]:
        """Criteria (P, 2) and feasibility (P,) of the gene vectors (P, G)."""
        return evaluate_genes(*self.args, genes=genes, backend=self.backend,
                              workers=self.workers)

    def close(self) -> None:
        """Nothing to release."""
