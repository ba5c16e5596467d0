"""The one place that integrates an interval of the spacecraft's ODE (swap it here).

The simulator hands :func:`integrate_interval` a Euclidean ODE ż = f(t, z) over one sampling
interval [0, ts] (the right-hand side is smooth inside it: the held commands only jump at the
samples), written in local coordinates of the configuration manifold
(:mod:`overact_pin.spacecraft.dynamics`). Two integrators:

- ``"rk4"`` (default): the classical fixed-step 4th-order Runge–Kutta, ``substeps`` steps per
  interval (4 right-hand-side evaluations each); cheap and deterministic;
- ``"solve_ivp:<method>"`` (``"solve_ivp:RK45"``, ``"solve_ivp:DOP853"``, ...): scipy's
  public :func:`scipy.integrate.solve_ivp` with ``rtol``/``atol``, one call per interval.

The package's own Dormand–Prince driver replaces the second form after the closed-loop
redesign merges; only this function changes.

Accuracy (measured; the exact flow conserves the total angular momentum H, so its drift is the
integrator's error): the default RK4 ×2 keeps ‖ΔH‖/‖H‖ at 3e-8 over the 60 s slew through the
elliptic singularity with the SR-dither inverse (×8 steps: 1e-10; the error falls as h⁴) and
‖ΔH‖ at 3e-10 N·m·s over the 30° slews. Its weak case is a command that jumps by the full
±2 rad/s at every sample (the pseudo-inverse chattering at the singularity, k_w h = 0.5 against
a 4 rad/s step): 1e-3 over 20 s (×8 steps: 3e-6; ``solve_ivp:RK45`` at rtol 1e-8: 3e-9, 10×
the evaluations). Every :class:`~overact_pin.spacecraft.slew.SlewResult` reports its drift.

Example
-------
>>> import numpy as np
>>> z1, nfev = integrate_interval(lambda t, z: -z, np.ones(1), 1.0, substeps=10)
>>> bool(abs(z1[0] - np.exp(-1.0)) < 1e-6), nfev
(True, 40)
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from .._validation import FloatArray, positive, positive_int
from ..exceptions import SolverError, UnknownName

#: The integrators :func:`integrate_interval` accepts.
INTEGRATORS: tuple[str, ...] = ("rk4", "solve_ivp:RK45", "solve_ivp:DOP853", "solve_ivp:RK23",
                                "solve_ivp:Radau", "solve_ivp:BDF", "solve_ivp:LSODA")
#: Default RK4 steps per 10 ms sample (h = 5 ms: k_w h = 0.5 for the 100 rad/s rate loops).
DEFAULT_SUBSTEPS = 2

RHS = Callable[[float, FloatArray], FloatArray]


def check_integrator(name: str) -> str:
    """Return ``name`` if it is one of :data:`INTEGRATORS`, else raise UnknownName."""
    if name not in INTEGRATORS:
        raise UnknownName(f"integrator {name!r} is unknown, expected one of {list(INTEGRATORS)}",
                          name=name, valid=INTEGRATORS)
    return name


def integrate_interval(f: RHS, z0: FloatArray, ts: float, *, method: str = "rk4",
                       substeps: int = DEFAULT_SUBSTEPS, rtol: float = 1e-8,
                       atol: float = 1e-10) -> tuple[FloatArray, int]:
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
        ``"rk4"`` or ``"solve_ivp:<scipy method>"`` (:data:`INTEGRATORS`).
    substeps
        RK4 steps over the interval (``"rk4"`` only).
    rtol, atol
        Tolerances of ``solve_ivp`` (unused by ``"rk4"``).

    Raises
    ------
    UnknownName
        ``method`` is not one of :data:`INTEGRATORS`.
    SolverError
        ``solve_ivp`` failed (wraps its message).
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
    sol = solve_ivp(f, (0.0, h_total), z0, method=method.split(":", 1)[1], rtol=rtol,
                    atol=atol)
    if not sol.success:
        raise SolverError(f"solve_ivp ({method}) failed over an interval of {h_total} s: "
                          f"{sol.message}", method=method)
    return np.asarray(sol.y[:, -1]), int(sol.nfev)


__all__ = ["DEFAULT_SUBSTEPS", "INTEGRATORS", "check_integrator", "integrate_interval"]
