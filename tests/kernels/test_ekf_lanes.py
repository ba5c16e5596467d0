"""The lane EKF step (kernels.ekf_lanes) against the single filter's (kernels.ekf.ekf_core).

Each lane must perform the single step's floating-point operations in the same order: the
numbers are compared for exact equality (NaN where a lane breaks down), over random filters
of several sizes with κ on and off and some lanes whose covariance is not positive definite.
"""

from __future__ import annotations

import numpy as np
import pytest

from overact_pin.kernels.ekf import ekf_step
from overact_pin.kernels.ekf_lanes import LANES, ekf_lanes, lane_work


def _filter(rng: np.random.Generator, n: int, m: int, lane: int, t: int) -> tuple:
    N = 2 * n + m
    J = rng.standard_normal((m, n))
    H = rng.standard_normal((m, n, n))
    H = H + H.transpose(0, 2, 1)
    A = rng.standard_normal((N, N)) * 10.0 ** rng.uniform(-4, 0)
    P = A @ A.T + 1e-6 * np.eye(N)
    if lane == 3 and t % 3 == 0:
        P[0, 0] = -1.0  # P⁻ not positive definite: the lane breaks down
    v = 0.01 * rng.standard_normal(N)
    w = 1e-3 * rng.standard_normal(m)
    qd, rd = 10.0 ** rng.uniform(-6, -1, N), 10.0 ** rng.uniform(-6, 0, N)
    kappa = np.array([1000.0, 5.0, float(lane % 2)])
    return v, P, J, H, w, qd, rd, kappa


@pytest.mark.parametrize(("n", "m"), [(3, 2), (1, 1), (4, 3), (2, 2)])
def test_every_lane_equals_the_single_step_bit_for_bit(n: int, m: int) -> None:
    rng = np.random.default_rng(20 + n + m)
    N = 2 * n + m
    for t in range(6):
        filters = [_filter(rng, n, m, lane, t) for lane in range(LANES)]
        V, P, J, H, w, qd, rd, kappa = (np.ascontiguousarray(np.stack(x, axis=-1))
                                        for x in zip(*filters, strict=True))
        W, X, T = lane_work(N)
        for a in (W, X, T):
            a.fill(np.nan)  # "any content"
        kap, ok = np.empty(LANES), np.empty(LANES, dtype=np.bool_)
        ekf_lanes(n, m, V, P, J, H, w, qd, rd, kappa, W, X, T, kap, ok)
        for lane, f in enumerate(filters):
            v1, P1, k1, ok1 = ekf_step(*f)
            assert ok[lane] == ok1
            assert kap[lane] == k1
            assert np.array_equal(V[:, lane], v1, equal_nan=True)
            assert np.array_equal(P[:, :, lane], P1, equal_nan=True)
        if t % 3 == 0:
            assert not ok[3] and ok[[0, 1, 2, 4, 5, 6, 7]].all()
