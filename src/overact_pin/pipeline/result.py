"""What one run of the pipeline produced (:class:`ReproduceResult`)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from ..closed_loop import ClosedLoopResult
from ..hinf import PIDesign
from ..identification import Identification
from ..open_loop import OpenLoopResult
from ..robot import Robot
from ..tuning import TuningResult
from .design_mimo import MimoDesign
from .schema import ReproduceConfig


@dataclasses.dataclass(frozen=True)
class ReproduceResult:
    """Everything the pipeline produced (also written to the output folder).

    Attributes
    ----------
    config
        The configuration used.
    tuning
        The genetic tuning (paper Fig 5).
    open_loop, open_loop_default
        The manoeuvre suite with the chosen allocator and with the untuned default (Fig 6).
    identification
        The identified model (Fig 8, 9).
    design
        The robust PI (Fig 11).
    closed_loop, closed_loop_open
        The ramp on the worst direction on the rigid-body dynamics, with the PI and without
        (feed-forward only) (Fig 12).
    timings
        Wall time of each stage [s] (0 for a stage loaded from a previous run).
    out
        The output folder, or ``None``.
    warnings
        What the run found suspicious (e.g. a chosen allocator that never reaches
        saturation); also in ``results.json`` and at the top of ``report.md``.
    design_mimo, closed_loop_other
        With ``[design] method = "both"`` or ``"mimo"``: the PI per axis tuned on the coupled
        model (:class:`~overact_pin.pipeline.design_mimo.MimoDesign`) and the controlled ramp
        of the design that does not drive ``closed_loop`` (the MIMO one for ``"both"``, the
        small-gain one for ``"mimo"``); else ``None``.
    robot
        The robot the run was computed on (``None``: rebuilt from ``config.robot`` when
        needed).
    backends
        The compute backend (``"numba"`` | ``"numpy"``) each stage ran with, in the order the
        stages ran (``results.json``'s ``"backend"``): the run's backend, resolved once when
        it started, for the tuning and the open loop; numpy for the identification (no
        compiled kernel), the designs and the ramps
        (:func:`~overact_pin.pipeline.stages.stage_backends`). A stage loaded from the output
        folder has the backend of the run that computed it
        (:data:`~overact_pin.pipeline.folder.UNKNOWN_BACKEND` if that run recorded none).
    """

    config: ReproduceConfig
    tuning: TuningResult
    open_loop: OpenLoopResult
    open_loop_default: OpenLoopResult
    identification: Identification
    design: PIDesign
    closed_loop: ClosedLoopResult
    closed_loop_open: ClosedLoopResult
    timings: dict[str, float]
    out: Path | None
    warnings: tuple[str, ...] = ()
    design_mimo: MimoDesign | None = None
    closed_loop_other: ClosedLoopResult | None = None
    robot: Robot | None = dataclasses.field(default=None, compare=False, repr=False)
    backends: dict[str, str] = dataclasses.field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """Every headline number, with units in the key names (``results.json``)."""
        from .report import summarize

        return summarize(self)



__all__ = ["ReproduceResult"]
