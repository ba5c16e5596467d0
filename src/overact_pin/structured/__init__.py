"""Structured H-infinity tuning: fixed-structure controllers, many models, many requirements.

The general tool behind :func:`overact_pin.hinf.synthesize_pi` (issue 12): tunable blocks
(:mod:`.blocks`), fixed components and model sets (:mod:`.models`), a named-signal
interconnection (:mod:`.interconnect`), requirements (:mod:`.requirements`), exact H-infinity
norms (:mod:`.norms`), the nonsmooth solver (:mod:`.solver`) and the entry point
:func:`tune_structured` (:mod:`.tune`) returning a :class:`StructuredResult`.

Example
-------
>>> import control
>>> from overact_pin.structured import PI, Sensitivity, tune_structured
>>> G = control.tf([10.0], [1.0, 10.0, 0.0], inputs="u", outputs="y")
>>> res = tune_structured([G, control.summing_junction(["r", "-y"], "e"), PI("K", "e", "u")],
...                       [Sensitivity("y")], inputs=["r"], points=["y"], n_starts=1)
>>> res.feasible
True
"""

from __future__ import annotations

from .blocks import (
    PI,
    PID,
    ExpressionBlock,
    Gain,
    RealParameter,
    StateSpaceBlock,
    TransferFunctionBlock,
    TunableBlock,
)
from .delay_margin import DelayMargins, delay_margin
from .delay_requirement import DelayMargin
from .models import Delay, ModelSet
from .norms import certified_norm, hinf_norm
from .requirements import (
    ComplementarySensitivity,
    Margins,
    Poles,
    Requirement,
    Sensitivity,
    Tracking,
    WeightedGain,
    disk_alpha,
)
from .result import StructuredResult
from .tune import tune_structured

__all__ = [
    "PI",
    "PID",
    "ComplementarySensitivity",
    "Delay",
    "DelayMargin",
    "DelayMargins",
    "ExpressionBlock",
    "Gain",
    "Margins",
    "ModelSet",
    "Poles",
    "RealParameter",
    "Requirement",
    "Sensitivity",
    "StateSpaceBlock",
    "StructuredResult",
    "Tracking",
    "TransferFunctionBlock",
    "TunableBlock",
    "WeightedGain",
    "certified_norm",
    "delay_margin",
    "disk_alpha",
    "hinf_norm",
    "tune_structured",
]
