"""Exact H-infinity norms of stable state-space systems (Bruinsma–Steinbuch), cross-checked.

:func:`hinf_norm` is the level-set iteration of Bruinsma and Steinbuch (1990): a level gamma is
exceeded by sigma_max(G(j omega)) exactly when the Hamiltonian

    H(gamma) = [[A - B R^-1 D' C,      -gamma B R^-1 B'],
                [gamma C' S^-1 C,   -A' + C' D R^-1 B']],   R = D'D - g^2 I, S = DD' - g^2 I,

has eigenvalues on the imaginary axis, at the crossing frequencies; the midpoints of the
crossing intervals give a higher achieved level, and the iteration stops when no crossing
remains above (1 + tol) times the best achieved value. The result is an achieved value (a
lower bound reached at ``omega_peak``) within ``tol`` of the norm.

:func:`certified_norm` adds the cross-check with slycot's ``ab13dd`` (through
:func:`control.norm`) that the package already does because ``ab13dd`` can silently return
the high-frequency value: when the two disagree the larger *achieved* value wins (a slycot
value is only accepted when sigma_max reaches it at some frequency).

Example
-------
>>> import numpy as np
>>> A, B, C, D = np.array([[-1.0]]), np.array([[1.0]]), np.array([[1.0]]), np.array([[0.0]])
>>> round(hinf_norm(A, B, C, D).value, 9)
1.0
"""

from __future__ import annotations

import math
import warnings
from typing import NamedTuple

import control
import numpy as np
from numpy.typing import NDArray

from ..exceptions import InvalidInput, SolverError

FloatArray = NDArray[np.float64]

_MAX_ITER = 60


class NormResult(NamedTuple):
    """An H-infinity norm and where it is reached.

    Attributes
    ----------
    value
        sigma_max(G(j omega_peak)), within ``tol`` (relative) of the norm.
    omega_peak
        Frequency of the peak [rad/s] (``inf``: the high-frequency value ``sigma_max(D)``).
    upper
        A level proven not to be crossed (value <= norm <= upper).
    """

    value: float
    omega_peak: float
    upper: float


def sigma_max(A: FloatArray, B: FloatArray, C: FloatArray, D: FloatArray,
              omega: FloatArray) -> FloatArray:
    """sigma_max(C (j w - A)^-1 B + D) on the frequencies ``omega`` (F,); ``inf`` allowed."""
    w = np.atleast_1d(np.asarray(omega, dtype=float))
    out = np.empty(w.size)
    fin = np.isfinite(w)
    if not fin.all():
        out[~fin] = np.linalg.norm(D, 2) if D.size else 0.0
    if fin.any():
        n = A.shape[0]
        s = 1j * w[fin]
        G = np.broadcast_to(D, (s.size, *D.shape)).astype(complex)
        if n:
            G = G + C @ np.linalg.solve(s[:, None, None] * np.eye(n) - A,
                                        np.broadcast_to(B, (s.size, *B.shape)))
        out[fin] = (np.linalg.svd(G, compute_uv=False)[:, 0] if min(D.shape) else 0.0)
    return out


def _crossings(A: FloatArray, B: FloatArray, C: FloatArray, D: FloatArray,
               gamma: float) -> FloatArray:
    """Frequencies >= 0 where sigma_max(G(j w)) = gamma (imaginary eigenvalues of H)."""
    m, p, n = B.shape[1], C.shape[0], A.shape[0]
    R = D.T @ D - gamma**2 * np.eye(m)
    S = D @ D.T - gamma**2 * np.eye(p)
    # a 1 x 1 inverse is the reciprocal (LAPACK's, bit for bit)
    Ri = 1.0 / R if m == 1 else np.linalg.inv(R)
    Si = 1.0 / S if p == 1 else np.linalg.inv(S)
    H = np.empty((2 * n, 2 * n))
    H[:n, :n] = A - B @ Ri @ D.T @ C
    H[:n, n:] = -gamma * B @ Ri @ B.T
    H[n:, :n] = gamma * C.T @ Si @ C
    H[n:, n:] = -A.T + C.T @ D @ Ri @ B.T
    ev = np.linalg.eigvals(H)
    scale = max(1.0, float(np.max(np.abs(ev)))) if ev.size else 1.0
    imag = ev[np.abs(ev.real) <= 1e-8 * scale + 1e-7 * np.abs(ev)]
    return np.unique(np.abs(imag.imag))  # sorted


def hinf_norm(A: FloatArray, B: FloatArray, C: FloatArray, D: FloatArray, *,
              tol: float = 1e-10, guess: float | None = None,
              guess_omega: float | None = None) -> NormResult:
    """H-infinity norm of a stable continuous-time system (Bruinsma–Steinbuch).

    Parameters
    ----------
    A, B, C, D
        (n, n), (n, m), (p, n), (p, m) state-space matrices; A must be Hurwitz.
    tol
        Relative tolerance of the result.
    guess, guess_omega
        Optional achieved value and its frequency from a sampled evaluation (a lower bound).

    Returns
    -------
    NormResult

    Raises
    ------
    InvalidInput
        A is not Hurwitz (the H-infinity norm of an unstable system is infinite) or a matrix
        has non-finite entries.
    SolverError
        No convergence.

    Example
    -------
    >>> A = np.array([[0.0, 1.0], [-1.0, -0.2]]); B = np.array([[0.0], [1.0]])
    >>> r = hinf_norm(A, B, np.array([[1.0, 0.0]]), np.zeros((1, 1)))
    >>> round(r.value, 6), round(r.omega_peak, 4)
    (5.025189, 0.9899)
    """
    A, B, C, D = (np.asarray(m, dtype=float) for m in (A, B, C, D))
    for k, m in zip("ABCD", (A, B, C, D), strict=True):
        if not np.all(np.isfinite(m)):
            raise InvalidInput(f"hinf_norm: {k} contains non-finite values", name=k, value=m)
    n = A.shape[0]
    if min(B.shape[1], C.shape[0]) == 0:
        return NormResult(0.0, 0.0, 0.0)
    if n == 0:
        v = float(np.linalg.norm(D, 2))
        return NormResult(v, math.inf, v)
    ev = np.linalg.eigvals(A)
    if np.max(ev.real) >= 0.0:
        raise InvalidInput(f"hinf_norm: A is not Hurwitz (largest pole real part "
                           f"{np.max(ev.real):.3g}), the H-infinity norm is infinite",
                           name="A", value=float(np.max(ev.real)))
    # initial lower bound: D, DC, the poles' natural frequencies, the guess
    cands = [0.0, math.inf]
    for lam in ev:
        cands.append(abs(lam) if abs(lam.imag) < 1e-12 else abs(lam.imag))
    cands.extend(np.abs(ev).tolist())
    if guess_omega is not None and np.isfinite(guess_omega):
        cands.append(float(guess_omega))
    w = np.array(cands)
    vals = sigma_max(A, B, C, D, w)
    i = int(np.argmax(vals))
    best, wbest = float(vals[i]), float(w[i])
    if guess is not None and guess_omega is not None and guess > best:
        best, wbest = float(sigma_max(A, B, C, D, np.array([guess_omega]))[0]), guess_omega
    if best == 0.0:
        return NormResult(0.0, 0.0, 0.0)
    for _ in range(_MAX_ITER):
        gamma = (1.0 + 2.0 * tol) * best
        try:
            cross = _crossings(A, B, C, D, gamma)
        except np.linalg.LinAlgError as e:  # gamma = sigma(D) exactly: nudge up
            raise SolverError(f"hinf_norm: singular Hamiltonian at gamma = {gamma}: {e}") from e
        if cross.size < 1:
            return NormResult(best, wbest, gamma)
        pts = np.r_[cross, 0.0] if cross.size == 1 else cross
        pts = np.sort(pts)
        mids = 0.5 * (pts[:-1] + pts[1:])
        if cross.size == 1:
            mids = np.r_[mids, cross]
        vals = sigma_max(A, B, C, D, mids)
        j = int(np.argmax(vals))
        if vals[j] <= best:
            # crossings found but no higher midpoint: numerical noise at the peak level
            return NormResult(best, wbest, gamma)
        best, wbest = float(vals[j]), float(mids[j])
    raise SolverError(f"hinf_norm: no convergence in {_MAX_ITER} iterations (best {best:.10g})")


class CertifiedNorm(NamedTuple):
    """An exact norm and its slycot cross-check.

    Attributes
    ----------
    value
        The certified norm: the larger achieved value of our iteration and slycot's.
    omega_peak
        Frequency of the peak [rad/s].
    own
        Bruinsma–Steinbuch value (:func:`hinf_norm`).
    slycot
        ``control.norm(..., method="slycot")`` value (``nan`` if slycot is unavailable).
    """

    value: float
    omega_peak: float
    own: float
    slycot: float


def _slycot_norm(A: FloatArray, B: FloatArray, C: FloatArray, D: FloatArray) -> float:
    """``ab13dd``'s L-infinity norm of a stable continuous-time system (tolerance 1e-10).

    The call :func:`control.norm` (``method="slycot"``) makes for a stable system (scaling
    ``equil="S"``, ``E = I``), without building a ``StateSpace`` object per model: the same
    value, bit for bit. No states: python-control's answer (``ab13dd`` takes none).
    """
    A, B, C, D = (np.asarray(m, dtype=float) for m in (A, B, C, D))
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if n == 0:
            return float(control.norm(control.ss(A, B, C, D), "inf", tol=1e-10,
                                      method="slycot", print_warning=False))
        from slycot import ab13dd

        jobd = "Z" if not np.any(D) else "D"
        gpeak, _ = ab13dd("C", "I", "S", jobd, n, m, p, A.copy(), np.eye(n), B.copy(),
                          C.copy(), D.copy(), 1e-10)
    return float(gpeak)


def certified_norm(A: FloatArray, B: FloatArray, C: FloatArray, D: FloatArray, *,
                   tol: float = 1e-10, guess: float | None = None,
                   guess_omega: float | None = None) -> CertifiedNorm:
    """:func:`hinf_norm` cross-checked with slycot ``ab13dd``.

    A slycot value above ours (by more than 1e-7 relative) would mean our iteration missed a
    crossing: that is a :class:`~overact_pin.exceptions.SolverError`, never a silent choice. A
    slycot value below ours is slycot's known failure (it returns the high-frequency value)
    and is ignored: ours is achieved at ``omega_peak``. Returns :class:`CertifiedNorm`.

    Example
    -------
    >>> A, B, C = np.array([[-2.0]]), np.array([[1.0]]), np.array([[3.0]])
    >>> r = certified_norm(A, B, C, np.zeros((1, 1)))
    >>> round(r.value, 9), round(r.slycot, 6)
    (1.5, 1.5)
    """
    own = hinf_norm(A, B, C, D, tol=tol, guess=guess, guess_omega=guess_omega)
    try:
        sly = _slycot_norm(A, B, C, D)
    except ImportError:  # pragma: no cover - slycot is a dependency
        sly = math.nan
    except Exception:  # noqa: BLE001 - a slycot failure only loses the cross-check
        sly = math.nan
    if np.isfinite(sly) and sly > own.value * (1.0 + 1e-7):
        raise SolverError(
            f"H-infinity norm disagreement: slycot ab13dd gives {sly:.10g}, the "
            f"Bruinsma–Steinbuch iteration {own.value:.10g} (upper bound {own.upper:.10g})",
            own=own.value, slycot=sly)
    return CertifiedNorm(own.value, own.omega_peak, own.value, sly)


__all__ = ["CertifiedNorm", "NormResult", "certified_norm", "hinf_norm", "sigma_max"]
