"""The results of the open-loop manoeuvres: one allocator setting, or P settings' criteria.

Example
-------
>>> from overact_pin import Robot
>>> from overact_pin.maneuvers import ManeuverSuite
>>> from overact_pin.open_loop import evaluate_open_loop
>>> res = evaluate_open_loop(Robot.planar_3r(), "pinv", ManeuverSuite(n_directions=4))
>>> res.end_reason.tolist(), res.saturation_rule
(['envelope', 'envelope', 'envelope', 'envelope'], 'radius')
"""

from __future__ import annotations

import dataclasses
import os
from typing import TYPE_CHECKING, Any

import numpy as np

from .._validation import FloatArray
from ..maneuvers import ManeuverSuite
from .runs import REASON_DTYPE
from .saturation import ray_sphere_distance

if TYPE_CHECKING:
    from matplotlib.figure import Figure


@dataclasses.dataclass(frozen=True)
class OpenLoopResult:
    """The open-loop manoeuvres of one allocator setting (paper §3.1, Fig 6).

    Trajectory arrays are padded with NaN after each manoeuvre's end: row ``i`` holds valid
    samples ``0 … n_steps[i]`` only.

    Attributes
    ----------
    directions
        Commanded unit directions ``d_i`` (N, m).
    t
        Sample times ``k·Ts`` (K + 1,) [s], K = ``suite.n_steps_max``.
    q
        Joint angles (N, K + 1, n) [rad].
    y
        Outputs (N, K + 1, m) [m].
    ydot
        Output rates ``(y_k − y_{k−1}) / Ts`` (N, K + 1, m) [m/s]; ``ydot[:, 0] = 0`` (the arm
        starts at rest), so ``ydot[:, k]`` is the response at ``t_k`` to the command applied
        since ``t_0`` (a zero-order-hold step response).
    n_steps
        Number of steps taken per manoeuvre (N,) (int).
    reached
        Whether each manoeuvre saturated (N,) (bool): ended ``"envelope"`` or ``"joint_limit"``.
    deviation_deg
        Largest instantaneous direction deviation per manoeuvre (N,) [deg].
    time_to_saturation
        Time to the saturation (N,) [s]; ``suite.penalty_time`` where not reached.
    p_eig_min, p_eig_max
        Smallest / largest eigenvalue of the allocator's covariance P along each manoeuvre
        (N,) (NaN for allocators without a monitor).
    finite
        Whether every value stayed finite along each manoeuvre (N,) (bool).
    stable
        Whether the stability monitor passed along each manoeuvre (N,) (bool).
    suite
        The :class:`~overact_pin.maneuvers.ManeuverSuite` that was run.
    allocator
        Registry name of the allocator (e.g. ``"ekf"``).
    params
        The allocator's parameters as plain data (``AllocatorParams.to_dict()``).
    robot
        The robot's name.
    saturation_radius
        ``saturation_fraction × reach`` [m] (the ``"radius"`` rule's sphere; a scale otherwise).
    base_output
        The robot's base position in output space (m,) [m].
    method
        ``"batched"`` or ``"reference"``.
    end_reason
        Why each manoeuvre ended (N,) (str): ``"envelope"``, ``"joint_limit"``, ``"stall"``,
        ``"t_max"`` or ``"failed"`` (:mod:`overact_pin.open_loop.saturation`). A result saved
        before this field existed gets the reasons its other fields imply.
    saturation_distance
        Distance from ``y[:, 0]`` along each direction at which the manoeuvre saturates (N,)
        [output units]: ``saturation_fraction ×`` the estimated envelope distance, or the
        distance to the radius rule's sphere.
    saturation_rule
        The rule that ended the manoeuvres: ``"radius"`` or ``"envelope"``.
    """

    directions: FloatArray
    t: FloatArray
    q: FloatArray
    y: FloatArray
    ydot: FloatArray
    n_steps: np.ndarray
    reached: np.ndarray
    deviation_deg: FloatArray
    time_to_saturation: FloatArray
    p_eig_min: FloatArray
    p_eig_max: FloatArray
    finite: np.ndarray
    stable: np.ndarray
    suite: ManeuverSuite
    allocator: str
    params: dict[str, Any]
    robot: str
    saturation_radius: float
    base_output: FloatArray
    method: str = "batched"
    end_reason: np.ndarray | None = None
    saturation_distance: FloatArray | None = None
    saturation_rule: str = "radius"

    def __post_init__(self) -> None:
        # results saved before the general saturation rule: the radius rule's reasons
        if self.end_reason is None:
            failed = ~(np.asarray(self.finite, dtype=bool) & np.asarray(self.stable, dtype=bool))
            reason = np.where(np.asarray(self.reached, dtype=bool), "envelope",
                              np.where(failed, "failed", "t_max"))
            object.__setattr__(self, "end_reason", reason.astype(REASON_DTYPE))
        if self.saturation_distance is None:
            y = np.asarray(self.y, dtype=np.float64)
            base = np.asarray(self.base_output, dtype=np.float64)
            y0 = y[0, 0] if y.ndim == 3 and y.shape[0] and y.shape[1] else base
            object.__setattr__(self, "saturation_distance", ray_sphere_distance(
                y0, np.asarray(self.directions, dtype=np.float64), base,
                float(self.saturation_radius)))

    @property
    def ydot_d(self) -> FloatArray:
        """Commanded output rate per manoeuvre ``V·d_i`` (N, m) [m/s]."""
        return self.suite.speed * self.directions

    @property
    def max_deviation_deg(self) -> float:
        """Criterion 1: the largest deviation over the directions [deg]."""
        return float(np.max(self.deviation_deg))

    @property
    def mean_time_to_saturation(self) -> float:
        """Criterion 2: the mean time to saturation over the directions [s]."""
        return float(np.mean(self.time_to_saturation))

    @property
    def criteria(self) -> FloatArray:
        """``(max_deviation_deg, mean_time_to_saturation)`` (2,), the two tuning objectives."""
        return np.array([self.max_deviation_deg, self.mean_time_to_saturation])

    @property
    def feasible(self) -> bool:
        """True if every manoeuvre stayed finite and passed the stability monitor (spec §2)."""
        return bool(np.all(self.finite) and np.all(self.stable))

    @property
    def worst_direction(self) -> int:
        """Index of the manoeuvre with the largest deviation (paper Fig 9)."""
        return int(np.argmax(self.deviation_deg))

    @property
    def end_counts(self) -> dict[str, int]:
        """How many manoeuvres ended for each reason (every reason of ``END_REASONS``)."""
        from .runs import END_REASONS

        reasons = np.asarray(self.end_reason)
        return {r: int(np.sum(reasons == r)) for r in END_REASONS}

    def plot(self, fig: Figure | None = None) -> Figure:
        """Paper Fig 6: deviation and time to saturation per direction, end-effector paths."""
        from ..plots import plot_open_loop

        return plot_open_loop(self, fig=fig)

    def save(self, path: str | os.PathLike[str]) -> os.PathLike[str]:
        """Save as ``path.json`` + ``path.npz``; return the JSON path."""
        from .._io import save_dataclass

        return save_dataclass(self, path, kind="OpenLoopResult")

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> OpenLoopResult:
        """Load what :meth:`save` wrote (raises CheckpointError if missing or corrupted)."""
        from .._io import load_dataclass

        res = load_dataclass(path, {"OpenLoopResult": cls, "ManeuverSuite": ManeuverSuite},
                             kind="OpenLoopResult")
        return dataclasses.replace(
            res,
            saturation_radius=float(res.saturation_radius),
            base_output=np.asarray(res.base_output, dtype=np.float64),
            end_reason=np.asarray(res.end_reason).astype(REASON_DTYPE),
        )


@dataclasses.dataclass(frozen=True)
class BatchEvaluation:
    """The criteria of P allocator settings on one manoeuvre suite (:func:`evaluate_batch`).

    Attributes
    ----------
    criteria
        ``(max deviation [deg], mean time to saturation [s])`` per setting (P, 2).
    feasible
        Stability monitor passed and all values finite, per setting (P,) (bool).
    deviation_deg
        Deviation per setting and direction (P, N) [deg].
    time_to_saturation
        Time to saturation per setting and direction (P, N) [s].
    reached
        Saturation reached, per setting and direction (P, N) (bool).
    """

    criteria: FloatArray
    feasible: np.ndarray
    deviation_deg: FloatArray
    time_to_saturation: FloatArray
    reached: np.ndarray


__all__ = ["BatchEvaluation", "OpenLoopResult"]
