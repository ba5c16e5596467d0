"""A frame's full pose (6,): world position [m] stacked over the orientation error [rad].

y = (p(q), log3(R_refᵀ R(q))), J (6, nv), H (6, nv, nv), from one Pinocchio pass: rows 0–2 are
:class:`~overact_pin.outputs.FramePosition`, rows 3–5
:class:`~overact_pin.outputs.FrameOrientation` (see there for the error's derivatives). With it
a 7-DoF arm is allocated on 6 outputs (one redundant degree of freedom). The rows mix metres and
radians: weigh them in the allocator if that matters.

Example
-------
>>> import numpy as np, example_robot_data as erd
>>> model = erd.load("panda").model
>>> out = FramePose(model, "panda_hand_tcp")
>>> out.m, out.jacobian(model.createData(), np.zeros(model.nq) + 0.1).shape
(6, (6, 9))
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import FloatArray
from .base import Output
from .frame_orientation import FrameOrientation
from .frame_position import FramePosition


class FramePose(Output):
    """Position (3) and orientation error (3) of one frame.

    Parameters
    ----------
    model
        Pinocchio model.
    frame
        Frame name.
    reference
        R_ref (3, 3) of the orientation error (default identity).
    """

    m = 6

    def __init__(self, model: pin.Model, frame: str, reference: Any = None) -> None:
        super().__init__(model, [frame])
        self.position = FramePosition(model, frame)
        self.orientation = FrameOrientation(model, frame, reference)

    def _from_data(self, data: pin.Data, order: int) -> tuple[FloatArray, ...]:
        a = self.position._from_data(data, order)
        b = self.orientation._from_data(data, order)
        return tuple(np.concatenate([x, y]) for x, y in zip(a, b, strict=True))

    def __repr__(self) -> str:
        return f"FramePose(frame={self.frames[0]!r})"
