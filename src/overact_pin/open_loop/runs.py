"""The per-row outcome of a set of manoeuvres, filled by the batched and the reference paths.

Example
-------
>>> from overact_pin.maneuvers import ManeuverSuite
>>> runs = Runs.empty(2, ManeuverSuite(), n=3, m=2, record=False)
>>> runs.end_reason.tolist(), runs.time.tolist()
(['t_max', 't_max'], [10.0, 10.0])
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .._validation import FloatArray
from ..maneuvers import ManeuverSuite

#: Steps with ``|Δy| ≤`` this [m] carry no direction and are skipped by the deviation (spec §3).
MOTION_THRESHOLD = 1e-9

#: Why a manoeuvre ended (:attr:`~overact_pin.open_loop.OpenLoopResult.end_reason`):
#: ``"envelope"`` (the output reached the saturation surface), ``"joint_limit"`` (a joint at its
#: position limit stopped the output along d), ``"stall"`` (the output did not follow the
#: command), ``"t_max"`` (none of these within ``t_max``), ``"failed"`` (non-finite rates or the
#: stability monitor). The first two are saturations (``reached``).
END_REASONS = ("envelope", "joint_limit", "stall", "t_max", "failed")

#: The end reasons that count as saturation (``reached``, time to saturation = time of the end).
SATURATED = ("envelope", "joint_limit")

#: dtype of the end-reason arrays (the longest name fits).
REASON_DTYPE = np.dtype("<U11")


@dataclasses.dataclass
class Runs:
    """Per-row outcome of a set of manoeuvres (filled in place by a simulation)."""

    n_steps: np.ndarray
    reached: np.ndarray
    deviation_deg: FloatArray
    time: FloatArray
    p_eig_min: FloatArray
    p_eig_max: FloatArray
    finite: np.ndarray
    stable: np.ndarray
    end_reason: np.ndarray  # (R,) str, one of END_REASONS
    q: FloatArray  # (R, K + 1, n), or (R, 0, n) when trajectories are not recorded
    y: FloatArray  # (R, K + 1, m), or (R, 0, m)

    @classmethod
    def empty(cls, rows: int, suite: ManeuverSuite, n: int, m: int, record: bool) -> Runs:
        """Rows that have not moved: ``t_max`` ends with the penalty time, NaN trajectories."""
        K = suite.n_steps_max
        return cls(
            n_steps=np.zeros(rows, dtype=np.int64),
            reached=np.zeros(rows, dtype=bool),
            deviation_deg=np.zeros(rows),
            time=np.full(rows, suite.penalty_time),
            p_eig_min=np.full(rows, np.nan),
            p_eig_max=np.full(rows, np.nan),
            finite=np.ones(rows, dtype=bool),
            stable=np.ones(rows, dtype=bool),
            end_reason=np.full(rows, "t_max", dtype=REASON_DTYPE),
            q=np.full((rows, K + 1 if record else 0, n), np.nan),
            y=np.full((rows, K + 1 if record else 0, m), np.nan),
        )


__all__ = ["END_REASONS", "MOTION_THRESHOLD", "REASON_DTYPE", "SATURATED", "Runs"]
