"""Exact evaluation of a design: the closed-loop transfers and their H∞ norms (slycot)."""

from __future__ import annotations

import math
import warnings

import control
import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array
from ..exceptions import SolverError
from ..paper import TEMPLATE_WD, TEMPLATE_XI
from .frequency import _Family
from .structure import ControllerStructure

# Relative tolerances of slycot's ab13dd, tried in turn (see _hinf_norm).
_NORM_TOLS = (1e-10, 1e-8, 1e-6, 1e-4)


def closed_loop_transfers(
    structure: ControllerStructure, gains: ArrayLike, t1: float, t2: float, *,
    xi: float = TEMPLATE_XI, wd: float = TEMPLATE_WD,
) -> tuple[control.TransferFunction, control.TransferFunction]:
    """Return (S/S_des, T_c) of one model as python-control transfer functions.

    S/S_des = (s + t2)(dK/s)(s^2 + 2 xi wd s + wd^2) / chi and T_c = (t1 nK + t2 s dK) / chi with
    chi = s (s + t2) dK + t1 nK (the s^2 of S_des cancels analytically).

    Parameters
    ----------
    structure
        The controller structure.
    gains
        (p,) gains in ``structure.gain_names`` order.
    t1, t2
        Model parameters [1/s].
    xi, wd
        Template damping [-] and bandwidth [rad/s].

    Example
    -------
    >>> perf, tc = closed_loop_transfers(ControllerStructure.pi(), [6.56, 13.74], 10.0, 10.0)
    >>> tc.den[0][0].tolist()
    [1.0, 10.0, 65.6, 137.4]
    """
    num = structure.numerator(as_array(gains, "gains", (structure.n_gains,)))
    den = structure.den
    chi = np.polyadd(np.polymul([1.0, t2, 0.0], den), t1 * num)
    perf_num = np.polymul(np.polymul([1.0, t2], den[:-1]), [1.0, 2.0 * xi * wd, wd * wd])
    tc_num = np.polyadd(np.polymul([t2, 0.0], den), t1 * num)
    return control.tf(perf_num, chi), control.tf(tc_num, chi)


def _hinf_norm(sys: control.TransferFunction, what: str, lower: float) -> float:
    """H-infinity norm of a stable system with slycot (ab13dd), wrapping solver failures.

    ``lower`` is a sampled value of |H(j w)|, a true lower bound of the norm. ab13dd can return
    a wrong value without an error: for S/S_des = (s^4 + 205.2 s^3 + 1053 s^2 + 2649 s + 1800) /
    (s^4 + 201 s^3 + 1.491e4 s^2 + 1.108e5 s + 1.845e5) (norm 1.23455 at 151 rad/s) it returns the
    feedthrough 1.0 for tol <= 1e-8, and for the PI loop K = 6.56 + 13.74/s, t1 = 10, t2 = 12 it
    returns 1.0 instead of 1.48343 for tol <= 1e-11. A result below ``lower`` is therefore
    retried with looser tolerances, then with python-control's Hamiltonian bisection
    (``method="scipy"``); if every result stays below, it is a :class:`SolverError`.
    """
    from slycot.exceptions import SlycotError

    value = math.nan
    attempts = [("slycot", tol) for tol in _NORM_TOLS] + [("scipy", _NORM_TOLS[0])]
    for method, tol in attempts:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                value = float(control.norm(sys, "inf", tol=tol, method=method,
                                           print_warning=False))
        except (SlycotError, ArithmeticError, np.linalg.LinAlgError, ValueError,
                ImportError) as e:
            raise SolverError(f"{method} failed to compute ||{what}||_inf: {e}",
                              system=sys) from e
        if value >= lower * (1.0 - 10.0 * tol):
            return value
    raise SolverError(
        f"||{what}||_inf = {value:.10g} from slycot and scipy is below the sampled "
        f"|{what}(j w)| = {lower:.10g}", system=sys,
    )


def _exact(structure: ControllerStructure, gains: FloatArray, models: FloatArray, xi: float,
           wd: float, omega: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Exact norms per model: gamma (m,), ||T_c|| (m,), largest pole real part (m,) [rad/s].

    The poles are checked first: the norms are H-infinity norms only for stable closed loops
    (python-control's is an L-infinity norm); unstable models get ``inf``. The sampled peaks on
    ``omega`` guard the slycot results (see :func:`_hinf_norm`).
    """
    gam = np.full(len(models), np.inf)
    tau = np.full(len(models), np.inf)
    maxre = np.empty(len(models))
    with np.errstate(divide="ignore", invalid="ignore"):
        low_g, low_t = (v[0] for v in _Family(structure, models, xi, wd, omega).peaks(gains[None]))
    for i, (t1, t2) in enumerate(models):
        perf, tc = closed_loop_transfers(structure, gains, t1, t2, xi=xi, wd=wd)
        maxre[i] = np.roots(perf.den[0][0]).real.max()
        if maxre[i] < 0.0:
            gam[i] = _hinf_norm(perf, "S/S_des", low_g[i])
            tau[i] = _hinf_norm(tc, "T_c", low_t[i])
    return gam, tau, maxre


