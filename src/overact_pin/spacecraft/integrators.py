"""The one place that integrates an interval of the spacecraft's ODE (swap it here).

The simulator hands :func:`integrate_interval` a Euclidean ODE ż = f(t, z) over one sampling
interval [0, ts] (the right-hand side is smooth inside it: the held commands only jump at the
samples), written in local coordinates of the configuration manifold
(:mod:`overact_pin.spacecraft.dynamics`). Three integrators:

- ``"dopri5"`` (default): the package's own adaptive Dormand–Prince 5(4)
  (:func:`overact_pin.dopri.dopri5`), one call per interval, first step the whole interval,
  tolerances :data:`DEFAULT_RTOL` / :data:`DEFAULT_ATOL`;
- ``"rk4"``: the classical fixed-step 4th-order Runge–Kutta, ``substeps`` steps per interval
  (4 right-hand-side evaluations each);
- ``"solve_ivp:<method>"`` (``"solve_ivp:RK45"``, ``"solve_ivp:DOP853"``, ...): scipy's public
  :func:`scipy.integrate.solve_ivp` with ``rtol``/``atol``, one call per interval.

Why adaptive Dormand–Prince is the default (measured; the exact flow conserves the total
angular momentum H, so its drift ‖ΔH‖/‖H‖ is the integrator's error). On the 60 s slew through
the elliptic singularity with the SR-dither inverse (Ts = 10 ms, k_w = k_r = 100/s):

==========================  ===============  ==================  =====================
integrator                  drift ‖ΔH‖/‖H‖   evaluations/sample  × real time (CPU)
==========================  ===============  ==================  =====================
RK4 × 2                     3.0e-8           8                   50
RK4 × 8                     1.2e-10          32                  ~12
dopri5 rtol 1e-6            1.2e-9           10.8                —
dopri5 rtol 3e-7 (default)  2.7e-10          11.9                33
dopri5 rtol 1e-8            4.7e-12          17.3                —
==========================  ===============  ==================  =====================

(CPU time, load ≈ 9 on 2 cores; the step size control puts its steps where the gimbal loops'
10 ms transients after each command jump are, so 63 % of the intervals take one 7-evaluation
step and the rest two or three.) A fixed-step method meets 1e-9 only at RK4 × 5 (20
evaluations); one fixed Dormand–Prince step per interval drifts 4e-7. A projection onto
H = H0 would meet any target by construction and so hide the integration error the drift is
meant to show: not used. The weak case is a command that jumps by the full ±2 rad/s at every
sample (the pseudo-inverse chattering at the singularity): the default takes 40 evaluations per
sample there and drifts 8e-7 over 60 s (RK4 × 2: 3e-3). Every
:class:`~overact_pin.spacecraft.slew.SlewResult` reports its drift and evaluations.

Example
-------
>>> import numpy as np
>>> z1, nfev = integrate_interval(lambda t, z: -z, np.ones(1), 1.0, method="rk4", substeps=10)
>>> bool(abs(z1[0] - np.exp(-1.0)) < 1e-6), nfev
(True, 40)
>>> z1, nfev = integrate_interval(lambda t, z: -z, np.ones(1), 1.0)
>>> bool(abs(z1[0] - np.exp(-1.0)) < 1e-6)
True
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from .._validation import FloatArray, positive, positive_int
from ..dopri import dopri5
from ..exceptions import SolverError, UnknownName

#: The integrators :func:`integrate_interval` accepts.
INTEGRATORS: tuple[str, ...] = ("dopri5", "rk4", "solve_ivp:RK45", "solve_ivp:DOP853",
                                "solve_ivp:RK23", "solve_ivp:Radau", "solve_ivp:BDF",
                                "solve_ivp:LSODA")
#: Default RK4 steps per 10 ms sample (h = 5 ms: k_w h = 0.5 for the 100 rad/s rate loops).
DEFAULT_SUBSTEPS = 2
#: Default integrator (see the module's table).
DEFAULT_INTEGRATOR = "dopri5"
#: Default tolerances of the adaptive integrators: ‖ΔH‖/‖H‖ 2.7e-10 over the 60 s singular
#: slew (target 1e-9, issue 14) at 11.9 evaluations per sample.
DEFAULT_RTOL = 3e-7
DEFAULT_ATOL = 3e-9

RHS = Callable[[float, FloatArray], FloatArray]


def check_integrator(name: str) -> str:
    """Return ``name`` if it is one of :data:`INTEGRATORS`, else raise UnknownName."""
    if name not in INTEGRATORS:
        raise UnknownName(f"integrator {name!r} is unknown, expected one of {list(INTEGRATORS)}",
                          name=name, valid=INTEGRATORS)
    return name


def integrate_interval(f: RHS, z0: FloatArray, ts: float, *,
                       method: str = DEFAULT_INTEGRATOR, substeps: int = DEFAULT_SUBSTEPS,
                       rtol: float = DEFAULT_RTOL,
                       atol: float = DEFAULT_ATOL) -> tuple[FloatArray, int]:
    """Integrate ż = f(t, z) from z(0) = z0 to t = ts; return (z(ts), evaluations of f).

    Parameters
    ----------
    f
        Right-hand side, ``f(t, z) -> ż`` (shape of z0).
    z0
        Initial state (N,).
    ts
        Interval length [s] (> 0).
    method
        ``"dopri5"`` (default), ``"rk4"`` or ``"solve_ivp:<scipy method>"``
        (:data:`INTEGRATORS`).
    substeps
        RK4 steps over the interval (``"rk4"`` only).
    rtol, atol
        Tolerances of ``"dopri5"`` and ``solve_ivp`` (> 0; unused by ``"rk4"``).

    Raises
    ------
    UnknownName
        ``method`` is not one of :data:`INTEGRATORS`.
    InvalidInput
        ``ts``, ``substeps``, ``rtol`` or ``atol`` not positive.
    SolverError
        ``dopri5`` or ``solve_ivp`` failed (wraps its message).
    """
    h_total = positive(ts, "ts")
    if method == "rk4":
        n = positive_int(substeps, "substeps")
        h = h_total / n
        z = z0
        t = 0.0
        for _ in range(n):
            k1 = f(t, z)
            k2 = f(t + 0.5 * h, z + (0.5 * h) * k1)
            k3 = f(t + 0.5 * h, z + (0.5 * h) * k2)
            k4 = f(t + h, z + h * k3)
            z = z + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
            t += h
        return z, 4 * n
    check_integrator(method)
    if method == "dopri5":
        z1, nfev = dopri5(f, z0, 0.0, h_total, rtol=positive(rtol, "rtol"),
                          atol=positive(atol, "atol"))
        return z1, nfev
    sol = solve_ivp(f, (0.0, h_total), z0, method=method.split(":", 1)[1], rtol=rtol,
                    atol=atol)
    if not sol.success:
        raise SolverError(f"solve_ivp ({method}) failed over an interval of {h_total} s: "
                          f"{sol.message}", method=method)
    return np.asarray(sol.y[:, -1]), int(sol.nfev)


__all__ = ["DEFAULT_ATOL", "DEFAULT_INTEGRATOR", "DEFAULT_RTOL", "DEFAULT_SUBSTEPS",
           "INTEGRATORS", "check_integrator", "integrate_interval"]
