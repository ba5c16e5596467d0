"""Multi-objective genetic tuning of an allocator (paper §3, spec §4: the EKF's covariances).

The two objectives of the manoeuvre suite (:mod:`overact_pin.open_loop`) — the largest
direction deviation [deg] and the mean time to saturation [s] — are minimised over the log10 of
the diagonals Qd and Rd of the EKF allocator (spec §2) with NSGA-II. One concept per module:

- :mod:`~overact_pin.tuning.space`: the EKF's genes and their bounds (:class:`SearchSpace`);
- :mod:`~overact_pin.tuning.parameters`: any other allocator's genes, from the parameters
  it declares tunable (:class:`ParameterSpace`, :func:`space_for`);
- :mod:`~overact_pin.tuning.hypervolume`: the area a front dominates (comparing fronts);
- :mod:`~overact_pin.tuning.evaluators`: how a generation is evaluated (serial, local
  processes, dask), all bit for bit the same;
- :mod:`~overact_pin.tuning.checkpoint`: the run's typed state and its versioned file;
- :mod:`~overact_pin.tuning.search`: the NSGA-II loop (:func:`tune_allocator`);
- :mod:`~overact_pin.tuning.result`: the archive, the Pareto front and the chosen point.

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

from .checkpoint import (
    FORMAT_VERSION,
    TuningState,
    read_checkpoint,
    settings_hash,
    write_checkpoint,
)
from .evaluators import evaluate_genes
from .hypervolume import common_reference, hypervolume
from .parameters import ParameterSpace, TuningSpace, default_genes, space_for
from .result import Individuals, TuningResult, pareto_front
from .search import ProgressCallback, tune_allocator
from .space import BLOCKS, DEFAULT_DECADES, Form, SearchSpace, gene_names

__all__ = [
    "BLOCKS",
    "DEFAULT_DECADES",
    "FORMAT_VERSION",
    "Form",
    "Individuals",
    "ParameterSpace",
    "ProgressCallback",
    "SearchSpace",
    "TuningResult",
    "TuningSpace",
    "TuningState",
    "common_reference",
    "default_genes",
    "evaluate_genes",
    "gene_names",
    "hypervolume",
    "pareto_front",
    "read_checkpoint",
    "settings_hash",
    "space_for",
    "tune_allocator",
    "write_checkpoint",
]
