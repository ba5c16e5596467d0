"""Dormand–Prince 5(4): an embedded explicit Runge–Kutta pair with adaptive step size.

The closed loop integrates the rigid-body dynamics over each sampling interval [t_k, t_k+1]
separately (the command is piecewise constant). Building a ``scipy.integrate.solve_ivp`` solver
per interval costs more than the few steps it takes, so this module holds a small integrator of
its own, written from the published method:

- the coefficients are those of Dormand & Prince, "A family of embedded Runge–Kutta formulae",
  J. Comput. Appl. Math. 6 (1980), table 2 (RK5(4)7M), as printed in Hairer, Nørsett & Wanner,
  *Solving Ordinary Differential Equations I*, 2nd ed., table II.5.2: a 7-stage FSAL pair whose
  5th-order solution propagates (local extrapolation) and whose 4th-order companion estimates
  the error;
- the step-size control is that of Hairer–Nørsett–Wanner §II.4: the error is measured in the
  root-mean-square norm scaled by ``atol + rtol · max(|y_n|, |y_n+1|)``, a step is accepted when
  that norm is < 1, and the next step is ``h · min(fac_max, max(fac_min, 0.9 · err^(−1/5)))``
  with ``fac_min = 0.2``, ``fac_max = 10`` (``fac_max = 1`` right after a rejection).

This is the same method and control as ``solve_ivp(method="RK45")``; the tests compare the two on
problems with known solutions and on the closed loop.

Example
-------
>>> import numpy as np
>>> y, nfev = dopri5(lambda t, y: -y, np.array([1.0]), 0.0, 1.0, rtol=1e-10, atol=1e-12)
>>> bool(abs(y[0] - np.exp(-1.0)) < 1e-9)
True
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ._validation import FloatArray
from .exceptions import SolverError

__all__ = ["ERROR_ORDER", "dopri5", "TABLEAU_A", "TABLEAU_B", "TABLEAU_C", "TABLEAU_E"]

#: Nodes c_i (Dormand & Prince 1980, table 2).
TABLEAU_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
#: Stage coefficients a_ij of stages 1..6 (row i: stage i + 1); stage 7's row is the weights
#: :data:`TABLEAU_B` (first same as last: k_7 is the next step's k_1).
TABLEAU_A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [1 / 5, 0.0, 0.0, 0.0, 0.0],
    [3 / 40, 9 / 40, 0.0, 0.0, 0.0],
    [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
])
#: Weights b_i of the 5th-order solution (stages 1..6; stage 7's weight is 0).
TABLEAU_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
#: Error weights e_i = b̂_i − b_i (b̂: the 4th-order weights 5179/57600, 0, 7571/16695,
#: 393/640, −92097/339200, 187/2100, 1/40), stages 1..7.
TABLEAU_E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525,
                      1 / 40])
#: Order of the error estimate (the embedded 4th-order solution): err ∝ h^(ERROR_ORDER + 1).
ERROR_ORDER = 4

SAFETY = 0.9  # HNW §II.4 eq (4.13): fac = 0.9
MIN_FACTOR = 0.2  # HNW §II.4: facmin
MAX_FACTOR = 10.0  # HNW §II.4: facmax
_EXPONENT = -1.0 / (ERROR_ORDER + 1)


def dopri5(rhs: Callable[[float, FloatArray], FloatArray], y0: FloatArray, t0: float,
           t1: float, *, rtol: float, atol: float,
           first_step: float | None = None) -> tuple[FloatArray, int]:
    """Integrate ``y' = rhs(t, y)`` from ``(t0, y0)`` to ``t1 > t0`` with Dormand–Prince 5(4).

    Parameters
    ----------
    rhs
        The derivative, ``rhs(t, y) -> (d,)``; it is called with fresh arrays only.
    y0
        Initial state (d,).
    t0, t1
        Start and end time [s], ``t1 > t0``.
    rtol, atol
        Relative and absolute tolerance of the local error (scaled RMS norm < 1).
    first_step
        First step tried [s]; ``None`` = the whole interval (the control shortens it).

    Returns
    -------
    y, nfev
        The state at ``t1`` (d,) and the number of ``rhs`` evaluations.

    Raises
    ------
    SolverError
        When the error norm is not finite (a stage derivative or the state overflowed), or the
        step size falls below ten times the spacing of floating-point numbers at ``t``.

    Examples
    --------
    >>> import numpy as np
    >>> y, _ = dopri5(lambda t, y: np.array([y[1], -y[0]]), np.array([0.0, 1.0]), 0.0,
    ...               np.pi, rtol=1e-10, atol=1e-12)
    >>> bool(np.allclose(y, [0.0, -1.0], atol=1e-8))
    True
    """
    A, B, C, E = TABLEAU_A, TABLEAU_B, TABLEAU_C, TABLEAU_E
    y = np.asarray(y0, dtype=float)
    K = np.empty((7, y.size))  # the stage derivatives k_1..k_7
    root_size = y.size ** 0.5
    f = rhs(t0, y)
    nfev = 1
    t = t0
    h_abs = t1 - t0 if first_step is None else first_step
    while t < t1:
        min_step = 10 * abs(np.nextafter(t, np.inf) - t)
        h_abs = max(h_abs, min_step)
        rejected = False
        while True:
            if h_abs < min_step:
                raise SolverError(f"dopri5 failed at t = {t:.9g} s: the step size fell below "
                                  "the spacing of floating-point numbers", t=t, method="dopri5")
            t_new = min(t + h_abs, t1)
            h = t_new - t
            h_abs = abs(h)
            K[0] = f
            for s in range(1, 6):
                K[s] = rhs(t + C[s] * h, y + np.dot(K[:s].T, A[s, :s]) * h)
            y_new = y + h * np.dot(K[:-1].T, B)
            f_new = rhs(t + h, y_new)
            K[-1] = f_new  # FSAL: k_7 is the next step's k_1
            nfev += 6
            scale = atol + np.maximum(np.abs(y), np.abs(y_new)) * rtol
            err = float(np.linalg.norm(np.dot(K.T, E) * h / scale)) / root_size
            if not math.isfinite(err):
                raise SolverError(f"the RK45 integration diverged at t = {t:.9g} s (non-finite "
                                  "state or derivative)", t=t, method="RK45")
            if err < 1:
                factor = MAX_FACTOR if err == 0 else min(MAX_FACTOR, SAFETY * err ** _EXPONENT)
                h_abs *= min(1.0, factor) if rejected else factor
                break
            h_abs *= max(MIN_FACTOR, SAFETY * err ** _EXPONENT)
            rejected = True
        t, y, f = t_new, y_new, f_new
    return y, nfev
