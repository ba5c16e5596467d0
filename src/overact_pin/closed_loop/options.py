"""Names and defaults of the closed loop's settings, and the checks of their values.

Example
-------
>>> choice("rigid", "dynamics", DYNAMICS)
'rigid'
>>> model_errors(0.2, 2)
(0.2, 0.2)
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import FloatArray, as_array
from ..exceptions import InvalidInput, UnknownName
from ..robot import Robot

#: The joint-motion models of :func:`simulate_closed_loop`.
DYNAMICS: tuple[str, ...] = ("rigid", "lag", "kinematic")
#: Integrators accepted for ``dynamics="rigid"``: ``"RK45"`` (Dormand–Prince 5(4) by
#: :func:`overact_pin.dopri.dopri5`; ``"dopri5"`` is the same), ``"solve_ivp:RK45"`` and the
#: other ``solve_ivp`` methods (through ``solve_ivp``).
INTEGRATORS: tuple[str, ...] = ("RK45", "dopri5", "solve_ivp:RK45", "DOP853", "RK23", "Radau",
                                "BDF", "LSODA")
#: :func:`control.c2d` methods accepted to discretise a continuous-time outer-loop controller.
DISCRETIZATIONS: tuple[str, ...] = ("tustin", "zoh", "foh", "euler", "backward_diff")

#: Low-level joint-rate gain [rad/s] (spec §1 [resolved]: the paper gives none).
DEFAULT_KW = 100.0
#: Integration tolerances of ``dynamics="rigid"`` (state q [rad], q̇ [rad/s]). On the paper's
#: planar arm (EKF, 3 s ramp along its worst direction, exact or 20 % model error) they keep the
#: output within 3e-7 m of a DOP853 run at rtol 1e-12, with 7 right-hand-side evaluations per
#: sample (one accepted step of Ts) once the allocator's transient has passed, 19 during it.
DEFAULT_RTOL = 1e-4
DEFAULT_ATOL = 1e-7


def model_errors(model_error: Any, n: int) -> tuple[float, ...] | None:
    """Return the relative inertia errors (n,) of the controller's model, ``None`` if exact.

    Raises
    ------
    InvalidInput
        Not a scalar or (n,), or an entry ≤ −1.
    """
    if model_error is None:
        return None
    arr = as_array(model_error, "model_error")
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise InvalidInput(
            f"model_error has shape {arr.shape}, expected a scalar or ({n},) (one relative "
            "inertia error per link)", name="model_error", value=arr.shape,
        )
    if np.any(arr <= -1.0):
        raise InvalidInput(f"model_error = {arr!r}, expected every entry > -1 (the model's "
                           "inertia is (1 + error) × the true one)", name="model_error",
                           value=arr)
    return tuple(float(x) for x in arr)


def choice(value: Any, name: str, valid: tuple[str, ...]) -> str:
    """Return ``value`` if it is one of ``valid``.

    Raises
    ------
    UnknownName
        Otherwise, listing the valid names.
    """
    if value not in valid:
        raise UnknownName(f"{name} = {value!r}; expected one of {', '.join(valid)}",
                          name=value, valid=list(valid))
    return str(value)


def default_q0(robot: Robot) -> FloatArray:
    """Return the robot's default start (the paper's q0 on the planar arm)."""
    from ..robot_spec import robot_default_q0

    return robot_default_q0(robot)


__all__ = ["DEFAULT_ATOL", "DEFAULT_KW", "DEFAULT_RTOL", "DISCRETIZATIONS", "DYNAMICS",
           "INTEGRATORS", "choice", "default_q0", "model_errors"]
