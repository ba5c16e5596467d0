"""The identified model of "allocator + robot" (spec §5, eq 10) and its step responses.

The coupled first-order model ẏ = (1/s) C_c (t1 ẏ_d − t2 ẏ) as a python-control
``StateSpace`` (:func:`coupled_model`), its coupling matrix (:func:`coupling_matrix`), the closed
form of its interval-averaged step response that an open loop measures
(:func:`averaged_step_response`, with the Jacobian the fit uses) and its simulated continuous
response (:func:`model_step_response`). The derivation is in :mod:`overact_pin.identification`.

Example
-------
>>> coupling_matrix(0.3, 3).round(2).tolist()
[[1.0, 0.15, 0.15], [0.15, 1.0, 0.15], [0.15, 0.15, 1.0]]
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, positive
from ..exceptions import InvalidInput, SolverError

if TYPE_CHECKING:
    import control

__all__ = ["averaged_step_response", "coupled_model", "coupling_matrix", "model_step_response"]


def coupling_matrix(c: float, m: int = 2) -> FloatArray:
    """Return the coupling matrix ``C_c`` (m, m) of the identified model.

    ``C_c = I + c/(m − 1)·(11ᵀ − I)`` (m ≥ 2): the spec's [[1, c], [c, 1]] for m = 2, and
    ``‖C_c − I‖₂ = |c|`` for every m (module docstring). ``[[1]]`` for m = 1.

    Parameters
    ----------
    c
        Coupling coefficient, ``|c|`` < 1 [-].
    m
        Number of outputs.

    Example
    -------
    >>> coupling_matrix(0.3).tolist()
    [[1.0, 0.3], [0.3, 1.0]]
    """
    c = _check_c(c)
    if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 1:
        raise InvalidInput(f"m = {m!r}, expected an integer >= 1", name="m", value=m)
    m = int(m)
    if m == 1:
        return np.ones((1, 1))
    return np.eye(m) + c / (m - 1) * (np.ones((m, m)) - np.eye(m))


def coupled_model(t1: float, t2: float, c: float = 0.0, *, m: int = 2) -> control.StateSpace:
    """Return the identified model, a ``control.StateSpace`` from ẏ_d (m,) to ẏ (m,) [m/s].

    ẋ = C_c (t1 u − t2 x), y = x (spec §5 eq 10): ``A = −t2 C_c``, ``B = t1 C_c``, ``C = I``,
    ``D = 0``; its transfer matrix for m = 2 is the 2×2 of the module docstring.

    Parameters
    ----------
    t1, t2
        Model parameters [1/s] (> 0).
    c
        Coupling coefficient [-], ``|c|`` < 1.
    m
        Number of outputs.

    Example
    -------
    >>> sys = coupled_model(9.0, 10.0, 0.3)
    >>> np.round(sys.dcgain(), 12).tolist()
    [[0.9, 0.0], [0.0, 0.9]]
    """
    import control

    t1 = positive(t1, "t1")
    t2 = positive(t2, "t2")
    cc = coupling_matrix(c, m)
    k = cc.shape[0]
    return control.ss(
        -t2 * cc, t1 * cc, np.eye(k), np.zeros((k, k)),
        inputs=[f"ydot_d[{i}]" for i in range(k)],
        outputs=[f"ydot[{i}]" for i in range(k)],
        states=[f"x[{i}]" for i in range(k)],
        name="allocator_robot",
    )


def averaged_step_response(
    t1: float, t2: float, c: float, *, speed: float, ts: float, n: int
) -> tuple[FloatArray, FloatArray]:
    """Interval-averaged step response of the model in the direction-aligned frame.

    Sample k is ``(1/Ts)∫_{kTs}^{(k+1)Ts} ẏ dt`` for the step ẏ_d = V e_a at t = 0: exactly
    what an open loop's ``Δy_k/Ts`` measures (closed form in the module docstring).

    Parameters
    ----------
    t1, t2
        Model parameters [1/s].
    c
        Coupling coefficient [-].
    speed
        Step size V [m/s].
    ts
        Sampling period [s].
    n
        Number of samples.

    Returns
    -------
    along, cross
        ``(n,)`` along-track and cross-track rates [m/s].

    Example
    -------
    >>> a, c = averaged_step_response(9.0, 10.0, 0.0, speed=1.0, ts=0.01, n=1000)
    >>> round(float(a[-1]), 9), float(np.abs(c).max())
    (0.9, 0.0)
    """
    t1, t2, speed, ts = (positive(v, name) for v, name in
                         ((t1, "t1"), (t2, "t2"), (speed, "speed"), (ts, "ts")))
    c = _check_c(c)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise InvalidInput(f"n = {n!r}, expected an integer >= 0", name="n", value=n)
    tk = ts * np.arange(int(n), dtype=np.float64)
    return _averaged(t1 / t2, t2, c, speed, ts, tk)


def model_step_response(
    t1: float, t2: float, c: float, *, speed: float, t: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Simulate the continuous response (along, cross) [m/s] of the 2×2 model to V e_a.

    Simulated with :func:`control.forced_response` of :func:`coupled_model` on the grid ``t``
    [s] (increasing, starting at the step time 0).

    Example
    -------
    >>> a, _ = model_step_response(9.0, 10.0, 0.3, speed=1.0, t=np.linspace(0.0, 3.0, 301))
    >>> round(float(a[-1]), 6)
    0.9
    """
    import control

    t = as_array(t, "t", (None,))
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise InvalidInput(f"t has {t.size} points, expected at least 2 increasing times",
                           name="t", value=t)
    sys = coupled_model(t1, t2, c, m=2)
    u = np.zeros((2, t.size))
    u[0] = positive(speed, "speed")
    try:
        resp = control.forced_response(sys, T=t, U=u)
    except Exception as e:  # noqa: BLE001 - python-control raises assorted types
        raise SolverError(f"forced_response of the identified model failed: {e}") from e
    y = np.asarray(resp.outputs)
    return y[0], y[1]


def _check_c(c: Any) -> float:
    try:
        val = float(c)
    except (TypeError, ValueError) as e:
        raise InvalidInput(f"c = {c!r} is not a number", name="c", value=c) from e
    if not (np.isfinite(val) and abs(val) < 1.0):
        raise InvalidInput(f"c = {c!r}, expected |c| < 1 (spec §5: stable iff |c| < 1)",
                           name="c", value=c)
    return val


def _phi(lam: float, ts: float) -> float:
    """φ(λ) = (1 − e^{−λ Ts})/(λ Ts), the interval average of e^{−λ t} relative to its start."""
    x = lam * ts
    return -math.expm1(-x) / x


def _averaged(g: float, t2: float, c: float, speed: float, ts: float, tk: FloatArray
              ) -> tuple[FloatArray, FloatArray]:
    """Closed-form interval averages (along, cross) (K,) for G = g at the times ``tk``."""
    lp, lm = t2 * (1.0 + c), t2 * (1.0 - c)
    Ep = _phi(lp, ts) * np.exp(-lp * tk)
    Em = _phi(lm, ts) * np.exp(-lm * tk)
    gv = g * speed
    return gv * (1.0 - 0.5 * (Ep + Em)), 0.5 * gv * (Em - Ep)


def _averaged_jac(g: float, t2: float, c: float, speed: float, ts: float, tk: FloatArray
                  ) -> FloatArray:
    """Jacobian (2, K, 3) of :func:`_averaged` with respect to (G, t2, c)."""
    lp, lm = t2 * (1.0 + c), t2 * (1.0 - c)
    php, phm = _phi(lp, ts), _phi(lm, ts)
    ep, em = np.exp(-lp * tk), np.exp(-lm * tk)
    Ep, Em = php * ep, phm * em
    gv = g * speed
    # dE/dλ = e^{−λ t}(φ'(λ) − t φ(λ)), φ'(λ) = (e^{−λ Ts} − φ(λ))/λ
    dEp = ep * ((np.exp(-lp * ts) - php) / lp - tk * php)
    dEm = em * ((np.exp(-lm * ts) - phm) / lm - tk * phm)
    J = np.empty((2, tk.size, 3))
    J[0, :, 0] = speed * (1.0 - 0.5 * (Ep + Em))
    J[0, :, 1] = -0.5 * gv * (dEp * (1.0 + c) + dEm * (1.0 - c))
    J[0, :, 2] = -0.5 * gv * t2 * (dEp - dEm)
    J[1, :, 0] = 0.5 * speed * (Em - Ep)
    J[1, :, 1] = 0.5 * gv * (dEm * (1.0 - c) - dEp * (1.0 + c))
    J[1, :, 2] = -0.5 * gv * t2 * (dEm + dEp)
    return J
