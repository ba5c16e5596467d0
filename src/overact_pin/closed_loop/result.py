"""The result of one closed-loop (or open-loop) run, saved and loaded as JSON + NPZ."""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._io import load_dataclass, save_dataclass
from .._validation import FloatArray
from ..open_loop import MOTION_THRESHOLD

if TYPE_CHECKING:
    from matplotlib.figure import Figure


@dataclasses.dataclass(frozen=True)
class ClosedLoopResult:
    """One closed-loop (or open-loop) run: samples at ``t_k = k Ts``, k = 0..K.

    Commands are held over ``[t_k, t_{k+1})`` and have K rows; states have K + 1.

    Attributes
    ----------
    t
        Sample times (K+1,) [s].
    q, qdot
        True joint angles and rates at the samples (K+1, n) [rad], [rad/s]
        (``"kinematic"``: ``qdot[k+1]`` is the rate held over the interval ending at ``t_{k+1}``).
    y
        True output ``h(q)`` (K+1, m) [m].
    y_d, ydot_ref
        Reference position (K+1, m) [m] and its rate (K+1, m) [m/s].
    ydot_d
        What the outer loop asked the allocator, ``u_d`` (K, m) [m/s].
    qdot_d
        The allocator's output at each sample (K, n) [rad/s]; the low-level controller receives
        ``qdot_d[k - delay_steps]`` over interval k (zero before).
    tau
        Low-level torque at the start of each interval ``t_k⁺`` (K, n) [N m]; NaN unless
        ``dynamics == "rigid"``.
    path_deviation
        Distance from ``y`` to the reference path (K+1,) [m] (for a :class:`Ramp`: the
        perpendicular distance to its line).
    direction_deviation_deg
        Angle between each output step ``y_{k+1} − y_k`` and the path's direction (K,) [deg];
        NaN where the output moved less than 1e-9 m (spec §3).
    max_path_deviation
        ``max(path_deviation)`` [m].
    max_direction_deviation_deg
        Largest defined ``direction_deviation_deg`` [deg] (NaN if the output never moved).
    ts, kw, delay
        Sampling period [s], low-level gain [rad/s], pure delay on q̇_d [s].
    dynamics, integrator, discretization
        How the run was simulated (see :func:`simulate_closed_loop`).
    closed_loop, feedforward
        Whether the outer loop was closed, and whether ``ẏ_ref`` was added to its output.
    allocator, controller, reference
        Descriptions of the allocator, the outer-loop controller (``"open loop"`` if none) and
        the reference.
    model_error
        Relative inertia errors (n,) of the low-level controller's model, or ``None`` (exact).
    noise
        ``(q_std, qdot_std)`` of the measurement noise (scalars or per-joint), or ``None``.
    rhs_evaluations
        Number of ODE right-hand-side evaluations (0 unless ``dynamics == "rigid"``).
    """

    t: FloatArray
    q: FloatArray
    qdot: FloatArray
    y: FloatArray
    y_d: FloatArray
    ydot_ref: FloatArray
    ydot_d: FloatArray
    qdot_d: FloatArray
    tau: FloatArray
    path_deviation: FloatArray
    direction_deviation_deg: FloatArray
    max_path_deviation: float
    max_direction_deviation_deg: float
    ts: float
    kw: float
    delay: float
    dynamics: str
    integrator: str
    discretization: str
    closed_loop: bool
    feedforward: bool
    allocator: str
    controller: str
    reference: str
    model_error: tuple[float, ...] | None = None
    noise: tuple[Any, Any] | None = None
    rhs_evaluations: int = 0

    def __post_init__(self) -> None:
        # JSON round trip: lists back to tuples, null back to NaN
        for name in ("model_error", "noise"):
            val = getattr(self, name)
            if isinstance(val, list):
                object.__setattr__(self, name, tuple(
                    tuple(v) if isinstance(v, list) else v for v in val))
        for name in ("max_path_deviation", "max_direction_deviation_deg"):
            val = getattr(self, name)
            object.__setattr__(self, name, math.nan if val is None else float(val))

    @property
    def n_steps(self) -> int:
        """Number of sampling intervals K."""
        return len(self.t) - 1

    @property
    def delay_steps(self) -> int:
        """The pure delay on q̇_d in samples."""
        return int(round(self.delay / self.ts))

    @property
    def error(self) -> FloatArray:
        """Tracking error ``y_d − y`` (K+1, m) [m]."""
        return self.y_d - self.y

    def plot(self, open_loop: ClosedLoopResult | None = None, fig: Figure | None = None) -> Figure:
        """Draw paper Fig 12: paths in the plane and deviations over time (vs ``open_loop``).

        Parameters
        ----------
        open_loop
            The open-loop run on the same reference (``simulate_closed_loop(...,
            controller=None)``), drawn alongside; ``None`` draws this run alone.
        fig
            A figure to draw into (new one if ``None``).
        """
        from ..plots import plot_closed_loop

        return plot_closed_loop(self, open_loop=open_loop, fig=fig)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Save as ``path.json`` + ``path.npz`` (atomic); return the JSON path."""
        return save_dataclass(self, path, kind="ClosedLoopResult")

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> ClosedLoopResult:
        """Load what :meth:`save` wrote.

        Raises
        ------
        CheckpointError
            The files are missing, corrupted or hold another kind of result.
        """
        result: ClosedLoopResult = load_dataclass(path, {"ClosedLoopResult": cls},
                                                  kind="ClosedLoopResult")
        return result


def direction_deviation(dY: FloatArray, D: FloatArray) -> FloatArray:
    """Angle [deg] between each output step ``dY`` (K, m) and the unit directions ``D`` (K, m).

    NaN where the step is not longer than Stage 3's motion threshold (1e-9 m, spec §3) or the
    direction is undefined.
    """
    norm = np.linalg.norm(dY, axis=1)
    ok = (norm > MOTION_THRESHOLD) & np.all(np.isfinite(D), axis=1)
    cos = np.einsum("km,km->k", dY, np.where(np.isfinite(D), D, 0.0)) / np.where(ok, norm, 1.0)
    return np.where(ok, np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))), np.nan)


__all__ = ["ClosedLoopResult", "direction_deviation"]
