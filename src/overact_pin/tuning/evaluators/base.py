"""What every generation evaluator does: criteria and feasibility of a batch of gene vectors.

A row's numbers never depend on its batch neighbours, so every evaluator gives the same result,
bit for bit, whatever the split of the generation into chunks.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from ..._validation import FloatArray, as_array
from ...maneuvers import ManeuverSuite
from ...open_loop import evaluate_batch
from ...robot import Robot
from ..parameters import TuningSpace


class Evaluator(Protocol):
    """Evaluates one generation; ``close()`` releases what it holds (processes, a client)."""

    def __call__(self, genes: FloatArray) -> tuple[FloatArray, np.ndarray]:
        """Criteria (P, 2) and feasibility (P,) of the gene vectors (P, G)."""
        ...

    def close(self) -> None:
        """Release the evaluator's resources."""
        ...


def evaluate_genes(robot: Robot, suite: ManeuverSuite, space: TuningSpace, *,
                   genes: ArrayLike, backend: str | None = "numpy",
                   workers: int | None = None) -> tuple[FloatArray, np.ndarray]:
    """Criteria (P, 2) and feasibility (P,) of P gene vectors (P, G), in one lock-step batch.

    ``backend`` and ``workers`` (threads of the compiled kernels) are those of
    :func:`overact_pin.open_loop.evaluate_batch`.

    Example
    -------
    >>> from overact_pin import Robot
    >>> from overact_pin.maneuvers import ManeuverSuite
    >>> from overact_pin.tuning import SearchSpace, evaluate_genes
    >>> robot = Robot.planar_3r()
    >>> space = SearchSpace.default(robot)
    >>> crit, ok = evaluate_genes(robot, ManeuverSuite(n_directions=4), space,
    ...                           genes=[space.center])
    >>> crit.shape, ok.tolist()
    ((1, 2), [True])
    """
    G = as_array(genes, "genes", (None, space.size))
    params = [space.to_params(g) for g in G]
    ev = evaluate_batch(robot, params, suite, allocator=space.allocator, backend=backend,
                        workers=workers)
    return ev.criteria, ev.feasible


def chunks(P: int, k: int) -> list[np.ndarray]:
    """Contiguous index chunks of ``range(P)`` for ``k`` evaluators (empty ones dropped).

    Example
    -------
    >>> [c.tolist() for c in chunks(5, 2)]
    [[0, 1, 2], [3, 4]]
    """
    return [c for c in np.array_split(np.arange(P), max(1, min(k, P))) if c.size]
