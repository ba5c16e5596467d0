"""A frame's world position, selected rows (today's ``Robot`` outputs ``"xy"``, ``"position"``).

y = p(q)[rows] (m,) [m] with p the frame origin's position in the world frame; J and H are the
rows of Pinocchio's LOCAL_WORLD_ALIGNED frame Jacobian and kinematic Hessian (linear part).

Example
-------
>>> import numpy as np, pinocchio as pin
>>> from overact_pin.robot import shipped_urdf
>>> model = pin.buildModelFromUrdf(str(shipped_urdf("planar_3r")))
>>> out = FramePosition(model, "ee", rows=(0, 1))
>>> (out.jacobian(model.createData(), np.zeros(3)).round(12) + 0.0).tolist()
[[0.0, 0.0, 0.0], [1.2, 0.8, 0.4]]
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from .._validation import FloatArray
from ..exceptions import InvalidInput
from .base import Output, frame_hessian, frame_jacobian


def position_rows(rows: Sequence[int]) -> tuple[int, ...]:
    """Validate rows: distinct entries of {0, 1, 2}, at least one."""
    if isinstance(rows, str):
        raise InvalidInput(f"rows = {rows!r}, expected a sequence of indices in {{0, 1, 2}}",
                           name="rows", value=rows)
    items = list(rows)
    if (not items or any(isinstance(r, bool) or not isinstance(r, (int, np.integer))
                         for r in items)
            or len(set(items)) != len(items) or any(r not in (0, 1, 2) for r in items)):
        raise InvalidInput(f"rows = {rows!r}, expected distinct indices in {{0, 1, 2}}",
                           name="rows", value=rows)
    out = tuple(int(r) for r in items)
    return out


class FramePosition(Output):
    """Selected rows of a frame's world position.

    Parameters
    ----------
    model
        Pinocchio model.
    frame
        Frame name.
    rows
        Rows of the position (0 = x, 1 = y, 2 = z), default all three [m].
    """

    def __init__(self, model: pin.Model, frame: str, rows: Sequence[int] = (0, 1, 2)) -> None:
        super().__init__(model, [frame])
        self.rows = position_rows(rows)
        self.m = len(self.rows)
        self._rows = np.array(self.rows, dtype=np.intp)

    def _from_data(self, data: pin.Data, order: int) -> tuple[FloatArray, ...]:
        fid = self.frame_ids[0]
        y = np.array(data.oMf[fid].translation)[self._rows]
        if order == 0:
            return (y,)
        J = frame_jacobian(self.model, data, fid)[self._rows]
        if order == 1:
            return y, J
        return y, J, frame_hessian(self.model, data, fid)[self._rows]

    def __repr__(self) -> str:
        return f"FramePosition(frame={self.frames[0]!r}, rows={list(self.rows)})"
