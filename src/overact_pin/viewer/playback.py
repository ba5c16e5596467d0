"""What the viewer plays: joint trajectories, end-effector traces and references of a result."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from .._validation import FloatArray
from ..exceptions import InvalidInput
from ..robot import Robot


# ---------------------------------------------------------------------- what is played
@dataclasses.dataclass(frozen=True)
class Playback:
    """The frames :func:`show` plays, extracted from a result with joint trajectories.

    Attributes
    ----------
    t
        Playback time of each frame (K,) [s]: the manoeuvres one after the other, each starting
        one sample period after the previous one ends.
    q
        Joint coordinates of each frame (K, n) [rad or m].
    dt
        Sample period [s] of the result (median step of its ``t``); NaN for a single sample.
    segments
        ``(start, stop)`` frame indices of each manoeuvre played.
    manoeuvres
        Index of each played manoeuvre along the result's direction axis (``(0,)`` when the
        result has none).
    traces
        End-effector trace of each manoeuvre, (L_i, 3) [m] in the world frame.
    references
        Reference path of each manoeuvre, (R_i, 3) [m], or ``None`` where the result has none.

    Example
    -------
    >>> import numpy as np
    >>> from types import SimpleNamespace
    >>> from overact_pin import Robot
    >>> robot = Robot.planar_3r()
    >>> q = np.zeros((2, 4, 3)); q[1, 2:] = np.nan          # 2 manoeuvres, the 2nd one shorter
    >>> pb = Playback.from_result(robot, SimpleNamespace(t=np.arange(4) * 0.01, q=q))
    >>> pb.segments, pb.manoeuvres, pb.q.shape
    (((0, 4), (4, 6)), (0, 1), (6, 3))
    """

    t: FloatArray
    q: FloatArray
    dt: float
    segments: tuple[tuple[int, int], ...]
    manoeuvres: tuple[int, ...]
    traces: tuple[FloatArray, ...]
    references: tuple[FloatArray | None, ...]

    @property
    def duration(self) -> float:
        """Length [s] of the whole playback."""
        return float(self.t[-1] - self.t[0])

    @classmethod
    def from_result(cls, robot: Robot, result: Any, direction: int | None = None) -> Playback:
        """Extract the frames of ``result`` (see the module docstring for what it needs).

        Parameters
        ----------
        robot
            The robot the result was computed on (``q`` must have ``robot.n`` columns).
        result
            Any object with ``t`` and ``q`` (and optionally ``y``, ``y_d``/``reference``,
            ``directions``, ``n_steps``).
        direction
            Index of the manoeuvre to play along the result's direction axis; ``None`` plays
            all of them one after the other. Only for results with a direction axis.

        Raises
        ------
        InvalidInput
            ``result`` has no ``t``/``q``, shapes that do not fit the robot, no valid sample,
            or ``direction`` is out of range / given for a result without a direction axis.
        """
        if not (hasattr(result, "t") and hasattr(result, "q")):
            raise InvalidInput(
                f"{type(result).__name__} has no joint trajectories: expected attributes 't' "
                "(K,) and 'q' (K, n) or (N, K, n)", name="result", value=type(result).__name__)
        t = np.asarray(result.t, dtype=float).reshape(-1)
        q = np.asarray(result.q, dtype=float)
        n, m = robot.n, robot.m
        if q.ndim not in (2, 3) or q.shape[-1] != n or q.shape[-2] != t.size:
            raise InvalidInput(
                f"result q has shape {q.shape}, expected ({t.size}, {n}) or (N, {t.size}, {n}) "
                f"for t of {t.size} samples and robot {robot.name!r} (n = {n})",
                name="q", value=q.shape)
        directional = q.ndim == 3
        Q = q if directional else q[None]
        N = Q.shape[0]
        Y = _optional_output(result, ("y",), N, t.size, m, directional)
        YD = _optional_output(result, ("y_d", "y_ref", "reference"), N, t.size, m,
                              directional)
        D = getattr(result, "directions", None) if directional else None
        if D is not None:
            D = np.asarray(D, dtype=float)
            if D.shape != (N, m):
                raise InvalidInput(f"result directions has shape {D.shape}, expected ({N}, {m})",
                                   name="directions", value=D.shape)
        n_steps = getattr(result, "n_steps", None) if directional else None
        if direction is None:
            chosen = list(range(N))
        else:
            if not directional:
                raise InvalidInput(
                    f"direction = {direction} given but this {type(result).__name__} has no "
                    "direction axis (q is (K, n)): omit direction", name="direction",
                    value=direction)
            if isinstance(direction, bool) or not isinstance(direction, (int, np.integer)) or not (
                    0 <= direction < N):
                raise InvalidInput(f"direction = {direction!r}, expected an integer in "
                                   f"[0, {N - 1}]", name="direction", value=direction)
            chosen = [int(direction)]
        finite_t = np.isfinite(t)
        if t.size > 1 and np.any(np.diff(t[finite_t]) <= 0):
            raise InvalidInput("result t is not strictly increasing", name="t")
        steps = np.diff(t[finite_t])
        dt = float(np.median(steps)) if steps.size else float("nan")

        times, frames, segments, played, traces, refs = [], [], [], [], [], []
        start, offset = 0, 0.0
        for i in chosen:
            ok = finite_t & np.all(np.isfinite(Q[i]), axis=1)
            if Y is not None:
                ok &= np.all(np.isfinite(Y[i]), axis=1)
            count = int(np.argmin(ok)) if not ok.all() else ok.size
            if n_steps is not None:
                count = min(count, int(np.asarray(n_steps).reshape(-1)[i]) + 1)
            if count == 0:
                continue
            qi = Q[i, :count]
            yi = Y[i, :count] if Y is not None else robot.kinematics_batch(qi)[0]
            trace = to_world(robot, yi)
            ref: FloatArray | None = None
            if YD is not None:
                yd = YD[i, :count]
                yd = yd[np.all(np.isfinite(yd), axis=1)]
                ref = to_world(robot, yd) if len(yd) else None
            elif D is not None:
                ref = _straight_reference(robot, trace, D[i])
            ti = t[:count] - t[0]
            times.append(ti + offset)
            frames.append(qi)
            segments.append((start, start + count))
            played.append(i)
            traces.append(trace)
            refs.append(ref)
            start += count
            offset += float(ti[-1]) + (dt if np.isfinite(dt) else 1.0)
        if not frames:
            raise InvalidInput("the result has no valid (finite) sample to play",
                               name="result", value=type(result).__name__)
        return cls(t=np.concatenate(times), q=np.concatenate(frames), dt=dt,
                   segments=tuple(segments), manoeuvres=tuple(played), traces=tuple(traces),
                   references=tuple(refs))


def _optional_output(result: Any, names: Sequence[str], N: int, K: int, m: int,
                     directional: bool) -> FloatArray | None:
    """Return the first of the attributes ``names`` present, as (N, K, m), or ``None``."""
    for name in names:
        value = getattr(result, name, None)
        if value is None or isinstance(value, str):
            continue
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            continue  # e.g. a reference *description* object, not a path
        want = (N, K, m) if directional else (K, m)
        if arr.shape != want:
            raise InvalidInput(f"result {name} has shape {arr.shape}, expected {want}",
                               name=name, value=arr.shape)
        return arr if directional else arr[None]
    return None


def to_world(robot: Robot, y: FloatArray) -> FloatArray:
    """Map outputs (L, m) [m] to world points (L, 3): the output rows, zeros elsewhere."""
    points = np.zeros((len(y), 3))
    points[:, list(robot.rows)] = y
    return points


def _straight_reference(robot: Robot, trace: FloatArray, d: FloatArray) -> FloatArray:
    """Return the commanded line from the trace's start along ``d`` (m,).

    It extends as far as the trace progressed along ``d`` (at least 5 % of the reach).
    """
    d3 = to_world(robot, np.asarray(d, dtype=float)[None])[0]
    norm = float(np.linalg.norm(d3))
    if norm == 0.0:
        return trace[:1].copy()
    d3 = d3 / norm
    progress = float(np.max((trace - trace[0]) @ d3))
    length = max(progress, 0.05 * robot.reach)
    return np.vstack([trace[0], trace[0] + length * d3])
