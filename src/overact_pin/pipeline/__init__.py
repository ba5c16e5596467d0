"""The whole procedure of the paper as one resumable pipeline (``overact-pin reproduce``).

Stages, each saved to the output folder as soon as it is done (atomic writes), so that an
interrupted run resumes from the last finished stage (and the genetic tuning from its last
generation):

1. ``tuning`` — NSGA-II over the EKF allocator's covariances (paper §3, spec §2–4);
2. ``open_loop`` — the manoeuvre suite with the chosen allocator and with the untuned default
   (paper Fig 6);
3. ``identification`` — the coupled first-order model per direction (paper §4, Fig 8–9);
4. ``design`` — the robust PI by structured H∞ (paper §5, Fig 10–11);
5. ``closed_loop`` — the ramp along the worst direction on the full rigid-body dynamics, closed
   loop vs open loop (paper Fig 12).

Then ``results.json`` (every number, with units), the figures, and ``report.md`` (the paper's
values beside ours) are written.

On the built-in CMG cluster (``[robot] builtin = "cmg_pyramid"``) the same stages run with the
cluster's high-level loop: the identification of allocator + gimbal loops on the free-flying
spacecraft, the attitude PD by structured H∞, and the spacecraft's slews with the EKF, the
pseudo-inverse and the SR-dither inverse side by side (:mod:`~overact_pin.pipeline.cluster`).

One concept per module: :mod:`~overact_pin.pipeline.schema` (the configuration of every
command, in one place), :mod:`~overact_pin.pipeline.stages` (the stage computations),
:mod:`~overact_pin.pipeline.folder` (the run folder and its resume state),
:mod:`~overact_pin.pipeline.run` (:func:`reproduce`), :mod:`~overact_pin.pipeline.result`
and :mod:`~overact_pin.pipeline.report` (figures, ``results.json``, ``report.md``).

Example
-------
>>> from overact_pin.pipeline import ReproduceConfig, reproduce
>>> result = reproduce(ReproduceConfig.fast(), out=None)   # doctest: +SKIP
>>> result.design.kp > 0                                      # doctest: +SKIP
True
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

#: Public names imported on first use (PEP 562): the planar ``reproduce`` does not pay for the
#: CMG cluster's modules (spacecraft dynamics, its PD design), ``overact-pin --help`` for none.
_LAZY: dict[str, str] = {
    "FIGURES": "report",
    "PAPER": "report",
    "STAGES": "run",
    "TUNING_CHECKPOINT": "folder",
    "ClosedLoopConfig": "schema",
    "ClusterReproduceResult": "cluster",
    "DesignConfig": "schema",
    "GAConfig": "schema",
    "IdentificationConfig": "schema",
    "ProgressCallback": "run",
    "ReproduceConfig": "schema",
    "ReproduceResult": "result",
    "SearchConfig": "schema",
    "SuiteConfig": "schema",
    "TuningConfig": "schema",
    "load_tuning_config": "schema",
    "render_report": "report",
    "reproduce": "run",
    "reproduce_cluster": "cluster",
    "summarize": "report",
    "write_outputs": "report",
}

if TYPE_CHECKING:  # static analysers see the real imports
    from .cluster import ClusterReproduceResult, reproduce_cluster
    from .folder import TUNING_CHECKPOINT
    from .report import FIGURES, PAPER, render_report, summarize, write_outputs
    from .result import ReproduceResult
    from .run import STAGES, ProgressCallback, reproduce
    from .schema import (
        ClosedLoopConfig,
        DesignConfig,
        GAConfig,
        IdentificationConfig,
        ReproduceConfig,
        SearchConfig,
        SuiteConfig,
        TuningConfig,
        load_tuning_config,
    )


def __getattr__(name: str) -> Any:
    """Import a public name from its module on first access (PEP 562)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "FIGURES",
    "PAPER",
    "STAGES",
    "TUNING_CHECKPOINT",
    "ClosedLoopConfig",
    "ClusterReproduceResult",
    "DesignConfig",
    "GAConfig",
    "IdentificationConfig",
    "ProgressCallback",
    "ReproduceConfig",
    "ReproduceResult",
    "SearchConfig",
    "SuiteConfig",
    "TuningConfig",
    "load_tuning_config",
    "render_report",
    "reproduce",
    "reproduce_cluster",
    "summarize",
    "write_outputs",
]
