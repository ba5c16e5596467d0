"""Compiled Dormand–Prince 5(4) over one control interval of the planar closed loop.

A transcription of the closed loop's integrator (:func:`overact_pin.dopri.dopri5`, the
package's own Dormand–Prince 5(4); first step = the whole interval) with the planar right-hand side
(:func:`.planar_dynamics.closed_loop_rhs`) evaluated inside the kernel: one call per control
interval instead of 7–20 right-hand-side calls and their Python loop. The tableau is an input
(:data:`overact_pin.dopri.TABLEAU_A`, ``_B``, ``_C``, ``_E``, as the numpy integrator uses).

Example
-------
>>> import numpy as np
>>> from overact_pin.dopri import TABLEAU_A, TABLEAU_B, TABLEAU_C, TABLEAU_E
>>> from overact_pin import Robot
>>> from overact_pin.kernels.planar import planar_geometry
>>> from overact_pin.kernels.planar_dynamics import planar_gravity, planar_inertia
>>> from overact_pin.kernels.dopri5 import dopri5_planar_interval
>>> robot = Robot.planar_3r()
>>> geom, inert, g = planar_geometry(robot), planar_inertia(robot), planar_gravity(robot)
>>> x, nfev, ok = dopri5_planar_interval(np.zeros(6), 0.0, 0.01, 1e-4, 1e-7,
...                                      TABLEAU_A, TABLEAU_B, TABLEAU_C, TABLEAU_E, np.ones(3),
...                                      np.zeros(3), np.zeros(3), False, 100.0, geom, inert,
...                                      inert, g)
>>> bool(ok), bool(np.all(x[3:] > 0.6))   # the joint rates follow q̇_d = 1 with k_w = 100
(True, True)
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np

from .planar_dynamics import WORK_ROWS, rhs_into

SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0  # overact_pin.dopri's step-size constants (HNW)
ERROR_EXPONENT = -1.0 / 5.0  # −1 / (error estimator order 4 + 1)


@nb.njit(cache=True, error_model="numpy")
def dopri5_planar_interval(x: Any, t0: float, t1: float, rtol: float, atol: float, A: Any,
                           B: Any, C: Any, E: Any, qdot_d: Any, noise_q: Any, noise_v: Any,
                           noisy: bool, kw: float, geom: Any, inertia_true: Any,
                           inertia_model: Any, gravity: Any) -> Any:  # pragma: no cover - jit
    """Integrate ẋ = rhs(x) from (t0, x) to t1: ``(x1 (2n,), nfev, ok)``.

    The right-hand side is :func:`.planar_dynamics.rhs_into` with the held command ``qdot_d``
    (n,) and, with ``noisy``, the held measurement noise ``noise_q``, ``noise_v`` (n,).
    ``ok`` is False where the numpy integrator raises (step size below the spacing of the
    floats, or a non-finite error estimate: the integration diverged); ``x1`` is then the
    state reached so far.
    """
    d = x.shape[0]
    K = np.empty((7, d))
    root = math.sqrt(d)
    n = d // 2
    work, mats = np.empty((WORK_ROWS, n)), np.empty((2, n, n))
    y = x.copy()
    f = np.empty(d)
    rhs_into(y, qdot_d, noise_q, noise_v, noisy, kw, geom, inertia_true, inertia_model, gravity,
             work, mats, f)
    nfev = 1
    t = t0
    h_abs = t1 - t0
    ys = np.empty(d)
    while t < t1:
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        h_abs = max(h_abs, min_step)
        rejected = False
        while True:
            if h_abs < min_step:
                return y, nfev, False
            t_new = min(t + h_abs, t1)
            h = t_new - t
            h_abs = abs(h)
            K[0] = f
            for s in range(1, 6):
                for i in range(d):
                    acc = 0.0
                    for j in range(s):
                        acc += K[j, i] * A[s, j]
                    ys[i] = y[i] + acc * h
                rhs_into(ys, qdot_d, noise_q, noise_v, noisy, kw, geom, inertia_true,
                         inertia_model, gravity, work, mats, K[s])
            y_new = np.empty(d)
            for i in range(d):
                acc = 0.0
                for j in range(6):
                    acc += K[j, i] * B[j]
                y_new[i] = y[i] + h * acc
            f_new = np.empty(d)
            rhs_into(y_new, qdot_d, noise_q, noise_v, noisy, kw, geom, inertia_true,
                     inertia_model, gravity, work, mats, f_new)
            K[6] = f_new
            nfev += 6
            sq = 0.0
            for i in range(d):
                acc = 0.0
                for j in range(7):
                    acc += K[j, i] * E[j]
                scale = atol + max(abs(y[i]), abs(y_new[i])) * rtol
                r = acc * h / scale
                sq += r * r
            error_norm = math.sqrt(sq) / root
            if not math.isfinite(error_norm):
                return y, nfev, False
            if error_norm < 1.0:
                if error_norm == 0.0:
                    factor = MAX_FACTOR
                else:
                    factor = min(MAX_FACTOR, SAFETY * error_norm ** ERROR_EXPONENT)
                h_abs *= min(1.0, factor) if rejected else factor
                break
            h_abs *= max(MIN_FACTOR, SAFETY * error_norm ** ERROR_EXPONENT)
            rejected = True
        t = t_new
        y = y_new
        f = f_new
    return y, nfev, True
