"""The outer loop K of the closed loop: a discrete-time linear controller on the m outputs.

A continuous python-control controller is discretised at Ts (:func:`control.c2d`), a SISO one
spread over the m axes (paper §5: one controller for both degrees of freedom).

Example
-------
>>> import control
>>> K, text = outer_loop(control.tf([6.56, 13.74], [1, 0]), 0.01, 2, "tustin")
>>> K.A.shape, text
((2, 2), 'tf([6.56, 13.74], [1, 0], continuous)')
"""

from __future__ import annotations

import math
from typing import Any

import control
import numpy as np

from .._validation import FloatArray
from ..exceptions import InvalidInput


class OuterLoop:
    """A discrete-time linear controller ``x⁺ = A x + B e, u = C x + D e`` on m axes."""

    def __init__(self, A: FloatArray, B: FloatArray, C: FloatArray, D: FloatArray) -> None:
        self.A, self.B, self.C, self.D = A, B, C, D
        self.x = np.zeros(A.shape[0])

    def __call__(self, e: FloatArray) -> FloatArray:
        """Return ``u`` (m,) for the error ``e`` (m,) and advance the state."""
        u = self.C @ self.x + self.D @ e
        self.x = self.A @ self.x + self.B @ e
        return u


def outer_loop(controller: Any, ts: float, m: int, method: str) -> tuple[OuterLoop | None, str]:
    """Discretise ``controller`` at ``ts`` and spread a SISO one over the m axes.

    Returns ``(None, "open loop")`` for ``controller=None``, else the loop and its description.

    Raises
    ------
    InvalidInput
        Not a python-control system, another sampling time, improper, not SISO or m × m.
    """
    if controller is None:
        return None, "open loop"
    sys = getattr(controller, "controller", controller)  # a PIDesign carries its controller
    if not isinstance(sys, (control.TransferFunction, control.StateSpace)):
        raise InvalidInput(
            f"controller = {controller!r}, expected a python-control TransferFunction or "
            "StateSpace (e.g. control.tf([kp, ki], [1, 0])), an object with such a .controller, "
            "or None for the open loop", name="controller", value=controller,
        )
    if control.isdtime(sys, strict=True):
        if sys.dt is not True and not math.isclose(float(sys.dt), ts, rel_tol=1e-9):
            raise InvalidInput(
                f"controller has sampling time dt = {sys.dt} s, expected the allocator's "
                f"ts = {ts} s (or give it in continuous time)", name="controller", value=sys.dt,
            )
        dsys = sys
    else:
        try:
            dsys = control.c2d(sys, ts, method=method)
        except (ValueError, np.linalg.LinAlgError) as e:
            raise InvalidInput(f"cannot discretise the controller with {method!r}: {e}",
                               name="controller", value=sys) from e
    try:
        ss = control.ss(dsys)
    except ValueError as e:
        raise InvalidInput(f"the controller cannot be realised in state space ({e}): it must be "
                           "proper", name="controller", value=sys) from e
    A, B, C, D = (np.atleast_2d(np.asarray(M, dtype=np.float64)) for M in
                  (ss.A, ss.B, ss.C, ss.D))
    nx = ss.nstates
    A, B, C = A.reshape(nx, nx), B.reshape(nx, ss.ninputs), C.reshape(ss.noutputs, nx)
    D = D.reshape(ss.noutputs, ss.ninputs)
    if ss.ninputs == ss.noutputs == 1 and m > 1:
        eye = np.eye(m)
        A, B, C = (np.asarray(np.kron(eye, M), dtype=np.float64) for M in (A, B, C))
        D = D[0, 0] * eye
    elif (ss.noutputs, ss.ninputs) != (m, m):
        raise InvalidInput(
            f"controller is {ss.noutputs}x{ss.ninputs}, expected SISO (applied per axis) or "
            f"{m}x{m} for the robot's m = {m} outputs", name="controller",
            value=(ss.noutputs, ss.ninputs),
        )
    if not all(np.all(np.isfinite(M)) for M in (A, B, C, D)):
        raise InvalidInput("the discretised controller has non-finite matrices",
                           name="controller", value=sys)
    return OuterLoop(A, B, C, D), describe(sys)


def describe(sys: Any) -> str:
    """Return a short text for a controller (its transfer function when SISO)."""
    if isinstance(sys, control.TransferFunction) and sys.ninputs == sys.noutputs == 1:
        num = np.round(np.atleast_1d(np.squeeze(sys.num[0][0])), 6).tolist()
        den = np.round(np.atleast_1d(np.squeeze(sys.den[0][0])), 6).tolist()
        kind = "continuous" if control.isctime(sys) else f"dt={sys.dt}"
        return f"tf({num}, {den}, {kind})"
    kind = "continuous" if control.isctime(sys) else f"dt={sys.dt}"
    return f"{type(sys).__name__} {sys.noutputs}x{sys.ninputs} ({kind})"


__all__ = ["OuterLoop", "describe", "outer_loop"]
