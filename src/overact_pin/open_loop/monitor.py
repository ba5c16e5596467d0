"""The stability monitor of the open-loop manoeuvres (spec §2): its limits and its verdict.

A row fails when the allocator's covariance P loses positive definiteness or grows without
bound (the EKF; allocators without a covariance have no monitor).

Example
-------
>>> from overact_pin.allocators import EKFParams
>>> covariance_scale([EKFParams()]).shape
(1,)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._validation import FloatArray
from ..allocators.base import AllocatorParams
from ..allocators.health import BoolArray, Health

#: Stability monitor (spec §2, "P_k staying bounded"): a row fails when λ_max(P_k) exceeds this
#: factor times its covariance scale ``max(Qd ∪ P0)``. In exact arithmetic the update keeps
#: ``P_k ≤ A^k P0 A^kᵀ + Σ_j A^j Q A^jᵀ``, i.e. λ_max(P_k) ≤ 2.8·max(Qd ∪ P0) (A is a contraction
#: of spectral radius 2/3), so exceeding 1000 times the scale means the covariance has diverged.
P_GROWTH_LIMIT = 1e3

#: Stability monitor (spec §2, "P loses positive definiteness"): a row fails when
#: ``λ_min(P_k) ≤ λ_max(P_k) / P_COND_LIMIT``. An eigenvalue below ε·λ_max (ε = 2.2e-16) is
#: round-off, its sign is noise (two correct implementations disagree on it), so "λ_min > 0" is
#: tested as "P is numerically positive definite": condition number below 1e12, far above the
#: worst condition number met inside the default search space (≈ 5e8) and far below 1/ε.
P_COND_LIMIT = 1e12


def covariance_scale(params: Sequence[AllocatorParams]) -> FloatArray:
    """Per-row scale of the covariance growth bound (NaN: no bound; ``covariance_scale``)."""
    return np.array([p.covariance_scale() for p in params], dtype=np.float64)


def verdict(health: Health, scale: FloatArray) -> BoolArray | None:
    """Return the stability verdict of one step (spec §2) at this module's limits.

    :meth:`Health.verdict` with λ_max ≤ ``P_GROWTH_LIMIT × scale``, condition ≤ ``P_COND_LIMIT``.
    """
    return health.verdict(P_GROWTH_LIMIT * scale, P_COND_LIMIT)


__all__ = ["P_COND_LIMIT", "P_GROWTH_LIMIT", "covariance_scale", "verdict"]
