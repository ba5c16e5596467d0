"""Joint limits as rate bounds: the joint rates that keep a robot inside its limits for one Ts.

Over one sample ``q_{k+1} = q_k + Ts q̇``, a position limit ``lower ≤ q ≤ upper`` bounds the
rate by ``(lower − q_k) / Ts ≤ q̇ ≤ (upper − q_k) / Ts``, and a URDF velocity limit bounds it by
``|q̇| ≤ q̇_max``. :func:`rate_bounds` intersects the two (always a non-empty interval: a joint
already outside its limits may move back at up to ``q̇_max``); the simulations saturate the
commanded rates with it, and the ``"qp"`` allocator takes it as the box of its QP. Continuous
joints and joints without a URDF limit have infinite bounds.
"""

from __future__ import annotations

import numpy as np

from .._validation import FloatArray
from ..exceptions import InvalidInput


def rate_bounds(q_limits: FloatArray, velocity_limits: FloatArray, q: FloatArray,
                ts: float) -> tuple[FloatArray, FloatArray]:
    """Return the bounds ``(lower, upper)`` (n,) each [rad/s or m/s] of the rates at ``q``.

    Parameters
    ----------
    q_limits
        Position limits (n, 2) [rad or m] (:attr:`~overact_pin.robot.Robot.q_limits`).
    velocity_limits
        Rate limits (n,) > 0, inf for none (:attr:`~overact_pin.robot.Robot.velocity_limits`).
    q
        The joint positions (n,) at the start of the sample.
    ts
        The sample period [s] > 0.

    Example
    -------
    >>> import numpy as np
    >>> lo, hi = rate_bounds(np.array([[-0.3, 0.3]]), np.array([10.0]), np.array([0.29]), 0.01)
    >>> float(lo[0]), round(float(hi[0]), 9)       # 1 cm to the upper limit: 1 m/s at most
    (-10.0, 1.0)
    """
    vmax = velocity_limits
    lo = np.maximum(-vmax, np.minimum((q_limits[:, 0] - q) / ts, vmax))
    hi = np.minimum(vmax, np.maximum((q_limits[:, 1] - q) / ts, -vmax))
    return lo, hi


def step_within_limits(q_limits: FloatArray, velocity_limits: FloatArray, q: FloatArray,
                       qdot: FloatArray, ts: float) -> tuple[FloatArray, FloatArray]:
    """Move ``q`` by ``ts`` times the saturated ``qdot``: ``(q_next, applied rate)`` (n,) each.

    The rate is clipped to :func:`rate_bounds` and the new position to the position limits
    (round-off). Inside the limits with a rate below ``q̇_max`` nothing changes, bit for bit.

    Example
    -------
    >>> import numpy as np
    >>> q, v = step_within_limits(np.array([[-0.3, 0.3]]), np.array([np.inf]),
    ...                           np.array([0.25]), np.array([10.0]), 0.01)
    >>> float(q[0]), round(float(v[0]), 9)
    (0.3, 5.0)
    """
    lo, hi = rate_bounds(q_limits, velocity_limits, q, ts)
    applied = np.minimum(np.maximum(qdot, lo), hi)
    q_next = np.minimum(np.maximum(q + ts * applied, q_limits[:, 0]), q_limits[:, 1])
    return q_next, applied


def check_within_limits(q_limits: FloatArray, q: FloatArray, name: str = "q") -> None:
    """Raise :class:`InvalidInput` if ``q`` (n,) lies outside the position limits (n, 2).

    Example
    -------
    >>> import numpy as np
    >>> check_within_limits(np.array([[-0.3, 0.3]]), np.array([0.5]), "q0")
    Traceback (most recent call last):
    ...
    overact_pin.exceptions.InvalidInput: q0[0] = 0.5 is outside the joint limits [-0.3, 0.3]
    """
    bad = np.flatnonzero((q < q_limits[:, 0]) | (q > q_limits[:, 1]))
    if bad.size:
        i = int(bad[0])
        raise InvalidInput(f"{name}[{i}] = {float(q[i])!r} is outside the joint limits "
                           f"[{float(q_limits[i, 0])!r}, {float(q_limits[i, 1])!r}]",
                           name=name, value=q)


__all__ = ["check_within_limits", "rate_bounds", "step_within_limits"]
