"""One allocator on the kinematic model ``q_{k+1} = q_k + Ts q̇_d`` (spec §1).

The model the paper tunes and identifies the allocator on: the low-level joint-rate loop is
taken as exact, so the joints move by exactly ``Ts q̇_d`` per sample — saturated by the
robot's position limits, and by its URDF velocity limits with ``rate_limits=True``
(:func:`overact_pin.robot.limits.step_within_limits`; ``qdot_d`` records the allocator's
command, ``q`` the saturated motion). At each sample time
``t_k = k Ts`` the command ``ẏ_d = ydot_d_fn(t_k, y_k)`` (or a constant) goes to the allocator,
which returns ``q̇_d`` from the measured ``q_k``.

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot
>>> from overact_pin.kinematic import simulate_kinematic
>>> robot = Robot.planar_3r()
>>> q0 = np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3])
>>> res = simulate_kinematic(robot, "pinv", q0, ydot_d_fn=np.array([0.5, 0.0]),
...                          duration=0.5)
>>> res.q.shape, res.y.shape, res.qdot_d.shape
((51, 3), (51, 2), (50, 3))
>>> bool(np.abs(res.ydot - [0.5, 0.0]).max() < 5e-3)  # tracks, up to the 2nd-order term
True
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from ._validation import FloatArray, as_array, as_vector, positive
from .allocators.base import Allocator, AllocatorParams, checked_vector
from .allocators.resolve import resolve_allocator
from .exceptions import InvalidInput
from .robot import Robot
from .robot.limits import check_within_limits, step_within_limits

if TYPE_CHECKING:
    from matplotlib.figure import Figure

Command = Callable[[float, FloatArray], Any] | FloatArray | Any


@dataclasses.dataclass(frozen=True)
class KinematicResult:
    """A kinematic-model simulation of one allocator (K samples).

    Attributes
    ----------
    t
        Sample times (K+1,) [s]: ``t_k = k Ts``.
    q
        Joint angles (K+1, n) [rad]; ``q[0] = q0``.
    y
        Outputs (K+1, m) [m]: ``y_k = h(q_k)``.
    qdot_d
        Allocator outputs (K, n) [rad/s], applied over ``[t_k, t_k+1)``.
    ydot_d
        Commands (K, m) [m/s] given at ``t_k``.
    ydot
        Measured output rates (K, m) [m/s]: ``(y_{k+1} − y_k) / Ts``.
    monitor
        The allocator's :meth:`~overact_pin.allocators.base.Allocator.monitor` at the end
        (for the EKF: ``p_eig_min``, ``p_eig_max``, ``finite``, ``kappa``, each (K,)).
    allocator
        Registry name of the allocator.
    params
        The allocator's parameters (plain data).
    robot
        Name of the robot.
    ts
        Sampling period [s].
    """

    t: FloatArray
    q: FloatArray
    y: FloatArray
    qdot_d: FloatArray
    ydot_d: FloatArray
    ydot: FloatArray
    monitor: dict[str, np.ndarray]
    allocator: str
    params: dict[str, Any]
    robot: str
    ts: float

    @property
    def tracking_error(self) -> FloatArray:
        """``ydot − ydot_d`` (K, m) [m/s]."""
        return self.ydot - self.ydot_d

    def plot(self, fig: Figure | None = None) -> Figure:
        """Plot the output path and the joint rates (:func:`overact_pin.plots.plot_kinematic`)."""
        from .plots import plot_kinematic

        return plot_kinematic(self, fig)

    def save(self, path: str | os.PathLike[str]) -> os.PathLike[str]:
        """Save as ``path.json`` + ``path.npz`` (atomic); return the JSON path."""
        from ._io import save_dataclass

        keys = sorted(self.monitor)
        record = _Stored(
            **{f.name: getattr(self, f.name) for f in dataclasses.fields(self)
               if f.name != "monitor"},
            monitor_keys=keys, monitor_values=[np.asarray(self.monitor[k]) for k in keys])
        return save_dataclass(record, path, kind="KinematicResult")

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> KinematicResult:
        """Load what :meth:`save` wrote (raises CheckpointError if missing or corrupted)."""
        from ._io import load_dataclass

        rec = load_dataclass(path, {"_Stored": _Stored}, kind="KinematicResult")
        fields = {f.name: getattr(rec, f.name) for f in dataclasses.fields(cls)
                  if f.name != "monitor"}
        fields["monitor"] = dict(zip(rec.monitor_keys, rec.monitor_values, strict=True))
        fields["ts"] = float(fields["ts"])
        return cls(**fields)


@dataclasses.dataclass(frozen=True)
class _Stored:
    """The on-disk form of :class:`KinematicResult` (the monitor as parallel lists)."""

    t: FloatArray
    q: FloatArray
    y: FloatArray
    qdot_d: FloatArray
    ydot_d: FloatArray
    ydot: FloatArray
    allocator: str
    params: dict[str, Any]
    robot: str
    ts: float
    monitor_keys: list[str]
    monitor_values: list[np.ndarray]


def simulate_kinematic(
    robot: Robot,
    allocator: Allocator | AllocatorParams | str,
    q0: Any,
    *,
    ydot_d_fn: Command,
    duration: float,
    rate_limits: bool = False,
) -> KinematicResult:
    """Run ``allocator`` on the kinematic model ``q_{k+1} = q_k + Ts q̇_d`` for ``duration``.

    Parameters
    ----------
    robot
        The robot.
    allocator
        An allocator built for ``robot`` (it is reset to ``q0``; its ``ts`` is the sampling
        period), a registry name or a parameter dataclass such as ``EKFParams`` (built with
        Ts = 0.01 s); the rules of :func:`overact_pin.allocators.resolve_allocator`.
    q0
        Initial joint angles (n,) [rad].
    ydot_d_fn
        The command: ``ydot_d_fn(t, y) -> (m,)`` [m/s] evaluated at each sample ``t_k`` with the
        current output ``y_k``, or a constant (m,) array.
    duration
        Simulated time [s] (> 0); ``round(duration / Ts)`` samples.
    rate_limits
        Also saturate the rates by the URDF velocity limits (default ``False``: the paper's
        kinematic model has no rate limit; the position limits always hold).

    Returns
    -------
    KinematicResult

    Raises
    ------
    InvalidInput
        Bad ``q0`` (or outside the joint limits), ``duration``, a command of the wrong
        shape or non-finite, or an allocator built for a robot of other sizes.
    UnknownName
        Unknown allocator name.
    SolverError
        The allocator failed (e.g. the EKF diverged).

    Examples
    --------
    >>> import numpy as np
    >>> from overact_pin import Robot
    >>> robot = Robot.planar_3r()
    >>> res = simulate_kinematic(robot, "ekf", np.zeros(3), ydot_d_fn=np.array([-1.0, 0.0]),
    ...                          duration=1.0)
    >>> np.round(res.y[-1], 2).tolist()                # escapes the stretched singularity
    [0.32, 0.01]
    """
    allocator = resolve_allocator(robot, allocator)
    n, m, ts = robot.n, robot.m, allocator.ts
    q0 = as_vector(q0, "q0", n)
    check_within_limits(robot.q_limits, q0, "q0")
    duration = positive(duration, "duration")
    steps = int(round(duration / ts))
    if steps < 1:
        raise InvalidInput(f"duration = {duration!r} s is shorter than one sample (Ts = {ts} s)",
                           name="duration", value=duration)
    if callable(ydot_d_fn):
        command = ydot_d_fn
    else:
        constant = as_array(ydot_d_fn, "ydot_d_fn", (m,))

        def command(t: float, y: FloatArray) -> FloatArray:
            return constant

    t: FloatArray = np.arange(steps + 1, dtype=np.float64) * ts
    q = np.empty((steps + 1, n))
    y = np.empty((steps + 1, m))
    qdot = np.empty((steps, n))
    cmd = np.empty((steps, m))
    allocator.reset(q0)
    q[0] = q0
    y[0] = robot.output(q0)
    qk = q0
    q_lim = robot.q_limits
    v_lim = robot.velocity_limits if rate_limits else np.full(n, np.inf)
    for k in range(steps):
        u = checked_vector(command(float(t[k]), y[k].copy()), "ydot_d_fn(t, y)", m)
        cmd[k] = u
        qdot[k] = allocator.step(qk, u)
        qk = step_within_limits(q_lim, v_lim, qk, qdot[k], ts)[0]
        q[k + 1] = qk
        y[k + 1] = robot.output(qk)
    ydot = np.diff(y, axis=0) / ts
    monitor = {key: np.asarray(val) for key, val in allocator.monitor().items()}
    return KinematicResult(t=t, q=q, y=y, qdot_d=qdot, ydot_d=cmd, ydot=ydot, monitor=monitor,
                           allocator=allocator.name, params=allocator.params.to_dict(),
                           robot=robot.name, ts=float(ts))


__all__ = ["KinematicResult", "simulate_kinematic"]
