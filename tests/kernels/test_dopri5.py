"""Compiled Dormand–Prince interval against the closed loop's numpy integrator (3 s, planar)."""

from __future__ import annotations

import numpy as np

from overact_pin import Robot
from overact_pin.closed_loop import DEFAULT_ATOL, DEFAULT_KW, DEFAULT_RTOL
from overact_pin.dopri import TABLEAU_A, TABLEAU_B, TABLEAU_C, TABLEAU_E, dopri5
from overact_pin.kernels.dopri5 import dopri5_planar_interval
from overact_pin.kernels.planar import planar_geometry
from overact_pin.kernels.planar_dynamics import planar_gravity, planar_inertia

ZERO = np.zeros(3)


def test_300_intervals_match_the_numpy_integrator(planar: Robot) -> None:
    model = planar.with_inertia_scale([1.3, 0.7, 1.15])
    geom, inert, inert_m, g = (planar_geometry(planar), planar_inertia(planar),
                               planar_inertia(model), planar_gravity(planar))
    forward = planar.unchecked_dynamics()[1]
    inverse = model.unchecked_dynamics()[0]
    n, kw, ts = 3, DEFAULT_KW, 0.01
    state = {"qdot_d": np.zeros(n)}

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        q, v = x[:n], x[n:]
        return np.concatenate((v, forward(q, v, inverse(q, v, kw * (state["qdot_d"] - v)))))

    x_ref = x_k = np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3, 0.0, 0.0, 0.0])
    worst, nfev_ref, nfev_k = 0.0, 0, 0
    rng = np.random.default_rng(4)
    for k in range(300):  # 3 s, a new held rate command every interval (steps and ramps)
        state["qdot_d"] = np.sin(0.05 * k + np.arange(n)) + (0.5 * rng.normal(size=n)
                                                            if k % 50 == 0 else 0.0)
        x_ref, c_ref = dopri5(rhs, x_ref, k * ts, (k + 1) * ts, rtol=DEFAULT_RTOL,
                              atol=DEFAULT_ATOL)
        x_k, c_k, ok = dopri5_planar_interval(x_k, k * ts, (k + 1) * ts, DEFAULT_RTOL,
                                              DEFAULT_ATOL, TABLEAU_A, TABLEAU_B, TABLEAU_C,
                                              TABLEAU_E, state["qdot_d"], ZERO, ZERO, False,
                                              kw, geom, inert, inert_m, g)
        assert ok
        nfev_ref += c_ref
        nfev_k += c_k
        worst = max(worst, float(np.abs(x_k - x_ref).max()))
        x_k = x_ref.copy()  # step by step: both start every interval from the same state
    assert nfev_k == nfev_ref  # the same accepted and rejected steps
    assert worst <= 1e-12, worst


def test_divergence_is_reported(planar: Robot) -> None:
    geom, inert, g = planar_geometry(planar), planar_inertia(planar), planar_gravity(planar)
    x = np.array([0.0, 0.0, 0.0, np.inf, 0.0, 0.0])
    _, _, ok = dopri5_planar_interval(x, 0.0, 0.01, 1e-4, 1e-7, TABLEAU_A, TABLEAU_B,
                                      TABLEAU_C, TABLEAU_E, ZERO, ZERO, ZERO, False, 100.0,
                                      geom, inert, inert, g)
    assert not ok
