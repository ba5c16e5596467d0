"""Gaussian measurement noise of the joints in the closed loop (paper §6's next step).

Example
-------
>>> as_noise((1e-4, 0.0)).q_std
0.0001
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from .._validation import FloatArray, as_array
from ..exceptions import InvalidInput


@dataclasses.dataclass(frozen=True)
class MeasurementNoise:
    """Gaussian measurement noise of the joints (the paper's announced next step, §6).

    A new draw is taken at every sample ``t_k`` and held over ``[t_k, t_{k+1})``: the allocator
    and the outer loop see ``q_m = q(t_k) + n_q``; the low-level controller sees
    ``q_m = q(t) + n_q`` and ``q̇_m = q̇(t) + n_q̇`` (zero-order-hold sensor samples).

    Parameters
    ----------
    q_std
        Standard deviation [rad] on q, a scalar or one value per joint (n,), ≥ 0.
    qdot_std
        Standard deviation [rad/s] on q̇, a scalar or one value per joint (n,), ≥ 0 (unused by
        ``dynamics="kinematic"``, which has no rate measurement).

    Example
    -------
    >>> MeasurementNoise(q_std=1e-4).qdot_std
    0.0
    """

    q_std: float | tuple[float, ...] = 0.0
    qdot_std: float | tuple[float, ...] = 0.0

    def __post_init__(self) -> None:
        for name in ("q_std", "qdot_std"):
            val = getattr(self, name)
            arr = as_array(val, name)
            if arr.ndim > 1 or np.any(arr < 0):
                raise InvalidInput(
                    f"{name} = {val!r}, expected a standard deviation >= 0 (scalar or one per "
                    "joint)", name=name, value=val,
                )
            object.__setattr__(self, name, float(arr) if arr.ndim == 0 else
                               tuple(float(x) for x in arr))

    def expanded(self, n: int) -> tuple[FloatArray, FloatArray]:
        """Return ``(q_std (n,), qdot_std (n,))``, checking per-joint values have length ``n``."""
        out = []
        for name in ("q_std", "qdot_std"):
            arr = np.asarray(getattr(self, name), dtype=np.float64)
            if arr.ndim == 1 and arr.shape != (n,):
                raise InvalidInput(f"noise {name} has {arr.size} entries, expected 1 or n = {n}",
                                   name=name, value=getattr(self, name))
            out.append(np.broadcast_to(arr, (n,)).copy())
        return out[0], out[1]


def as_noise(noise: Any) -> MeasurementNoise | None:
    """Return a :class:`MeasurementNoise` from one, a pair ``(q_std, qdot_std)`` or ``None``.

    Raises
    ------
    InvalidInput
        Anything else.
    """
    if noise is None or isinstance(noise, MeasurementNoise):
        return noise
    try:
        q_std, qdot_std = noise
    except (TypeError, ValueError) as e:
        raise InvalidInput(f"noise = {noise!r}, expected MeasurementNoise(q_std, qdot_std), a "
                           "pair (q_std, qdot_std) or None", name="noise", value=noise) from e
    return MeasurementNoise(q_std, qdot_std)


__all__ = ["MeasurementNoise", "as_noise"]
