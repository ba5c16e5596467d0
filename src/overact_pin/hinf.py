"""Structured robust H-infinity PI / PID design of the outer position loop (paper §5, spec §6).

Per axis, the identified model of subsystem A (spec §5) seen by the outer loop is

    G(s) = t1 / (s (s + t2))          from the velocity command u_d [m/s] to the position y [m],

with (t1, t2) anywhere in a box [t1_lo, t1_hi] x [t2_lo, t2_hi] (t1 and t2 in [1/s]). The same
controller K(s) is used on both axes, u_d = K (y_d - y). The design problem is::

    minimise    gamma = max_box || S / S_des ||_inf
    subject to  max_box || T_c ||_inf < 1 / c_max      (small gain on the cross-coupling c)
                the closed loop is stable at every model of the box,

with S = s (s + t2) dK / chi the output sensitivity, S_des = s^2 / (s^2 + 2 xi wd s + wd^2) the
template, T_c = (t1 nK + t2 s dK) / chi the transfer seen by the coupling, K = nK / dK, and
chi = s (s + t2) dK + t1 nK the closed-loop characteristic polynomial. For the PI,
chi = s^3 + t2 s^2 + t1 kp s + t1 ki and

    S / S_des = (s + t2)(s^2 + 2 xi wd s + wd^2) / chi,   T_c = (t2 s^2 + t1 kp s + t1 ki) / chi.

S / S_des -> 1 at high frequency, so gamma >= 1; T_c -> 1 at DC, so ||T_c||_inf >= 1 and the
coupling constraint needs c_max < 1 (c_max >= 1 is also the model's own stability limit). For
small gains ||T_c||_inf - 1 is of the order of ki / (t2 kp) + t1 kp / t2^2: ||T_c||_inf -> 1 when
kp -> 0 *and* ki / kp -> 0 (with ki / kp fixed it does not: 1.18 for ki / kp = 1.5, t1 = t2 = 10):
for every c_max < 1 the constraint alone can be met, at the price of performance.

Method (a nonsmooth, sampled-uncertainty, multi-start local method):

1. *Models*: the vertices of the box plus an interior grid (``grid``, default 3 x 3).
2. *Frequency evaluation*: ``|S/S_des|^2`` and ``|T_c|^2`` are ratios of polynomials in omega^2 (the
   squared magnitudes of the polynomials on j omega), so each is one matrix product of their
   coefficients (candidates x models, order + 1) with the powers of omega^2 (order + 1,
   frequencies), vectorised with numpy. The largest peaks of every response are then refined
   around their grid maxima by a vectorised section search in log omega (the many-point form of
   golden section) and a parabolic step, and the analytic limits at omega = 0 and omega -> inf
   are included, so the sampled value is accurate to ~1e-9.
3. *Optimisation*: Nelder-Mead on the log-gains of an exact penalty
   ``max gamma + mu * max(0, max ||T_c|| - bound)`` (unstable candidates are rejected), from the
   best of a batch of random starts drawn with ``np.random.default_rng(rng)``; the best strictly
   feasible point visited is kept, so the optimiser never returns a violating design.
4. *Refinement*: the design is re-evaluated with exact H-infinity norms (slycot ``ab13dd`` through
   :func:`control.norm`, after a stability check of the closed-loop poles) on a denser model grid
   (``validation_grid``, default 7 x 7). If the dense check finds a violation or an unstable
   model, those models join the optimisation set, the constraint is backed off by the violation,
   and the problem is solved again.

The paper (MATLAB structured H-infinity) reports K = 6.56 + 13.74/s for c_max = 0.66, xi = 0.7,
wd = 3 rad/s on an identified box it does not print; see :class:`PIDesign` for what that controller
achieves on plausible boxes.

Example
-------
>>> from overact_pin.hinf import synthesize_pi
>>> d = synthesize_pi((8.0, 12.0), (12.0, 16.0), c_max=0.66)
>>> d.feasible, round(d.gamma_perf, 2), d.gamma_coupling < 1 / 0.66
(True, 1.48, True)
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize

from ._io import load_dataclass, save_dataclass, to_jsonable
from ._validation import as_array, positive, positive_int
from .exceptions import InfeasibleSpecification, InvalidInput, SolverError, UnknownName

if TYPE_CHECKING:
    from matplotlib.figure import Figure

FloatArray = NDArray[np.float64]

#: Names accepted by ``structure=``.
STRUCTURES = ("pi", "pid")

#: Template damping and bandwidth [rad/s] (paper §5: xi = 0.7, omega_d = 3 rad/s).
DEFAULT_XI = 0.7
DEFAULT_WD = 3.0

#: The paper's result (paper §5, eq. after Fig 10) for c_max = 0.66.
PAPER_GAINS = (6.56, 13.74)

# Weight of the exact penalty on the coupling constraint (gamma per unit of violation of ||T_c||).
# It must exceed the constraint's multiplier d gamma / d bound: ~10 for the [8, 12]^2 box at
# c_max = 0.66, but ~1e5 at c_max = 0.99, so it starts at 1e3 and is raised tenfold (up to
# _PENALTY_MAX) while the polished optimum still violates the constraint.
_PENALTY = 1e3
_PENALTY_MAX = 1e9
# Objective value of an unstable candidate (any stable candidate is better).
_UNSTABLE = 1e15
# Log-gain search box around the reference gains: random starts within +-2 decades, the
# optimiser within +-4 decades (8 decades down for ki).
_START_DECADES = 2.0
_BOUND_DECADES = 4.0
# Peak refinement (_Family._refine): peaks refined per response, block size of the peak search
# [grid points], samples of each peak's bracket (spacing 1/16 of the grid's).
_REFINE_POINTS = 33
_REFINE_PEAKS = 3
_REFINE_BLOCK = 40
# Rounds of "add violating models, back off, re-solve" before giving up.
_MAX_ROUNDS = 5
# Relative tolerances of slycot's ab13dd, tried in turn (see _hinf_norm).
_NORM_TOLS = (1e-10, 1e-8, 1e-6, 1e-4)


# --- controller structures -------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ControllerStructure:
    """A controller K(s) = nK(s) / dK(s) whose numerator is linear in the tunable gains.

    ``nK(s) = sum_i gains[i] * num_basis[i](s)`` and ``dK`` is fixed; dK(0) = 0 (integral action)
    so that S / S_des stays bounded at DC. Polynomials are coefficient rows in descending powers
    of s (the numpy / python-control convention), all of the same length q = len(den).

    Parameters
    ----------
    name
        Short name (``"pi"``, ``"pid"``).
    gain_names
        Names of the p tunable gains, in order.
    num_basis
        (p, q) numerator basis polynomials.
    den
        (q,) denominator dK, last coefficient 0.
    n_f
        Derivative filter bandwidth [rad/s] (``None`` if there is no derivative term).

    Example
    -------
    >>> s = ControllerStructure.pid(n_f=50.0)
    >>> s.gain_names, s.transfer_function([2.0, 1.0, 0.5]).den[0][0].tolist()
    (('kp', 'ki', 'kd'), [1.0, 50.0, 0.0])
    """

    name: str
    gain_names: tuple[str, ...]
    num_basis: FloatArray
    den: FloatArray
    n_f: float | None = None

    def __post_init__(self) -> None:
        basis = as_array(self.num_basis, "num_basis", (len(self.gain_names), None))
        den = as_array(self.den, "den", (basis.shape[1],))
        if den[-1] != 0.0 or den[0] == 0.0:
            raise InvalidInput(
                f"den = {den.tolist()} must have a zero constant term (integral action) and a "
                "non-zero leading coefficient",
                name="den",
                value=den,
            )
        object.__setattr__(self, "num_basis", basis)
        object.__setattr__(self, "den", den)

    @classmethod
    def pi(cls) -> ControllerStructure:
        """Return the PI structure K = kp + ki/s (kp [1/s], ki [1/s^2])."""
        return cls("pi", ("kp", "ki"), np.array([[1.0, 0.0], [0.0, 1.0]]), np.array([1.0, 0.0]))

    @classmethod
    def pid(cls, n_f: float) -> ControllerStructure:
        """Return the filtered PID K = kp + ki/s + kd s / (1 + s/n_f).

        Written over the common denominator s (s + n_f):
        K = [kp (s^2 + n_f s) + ki (s + n_f) + kd n_f s^2] / (s^2 + n_f s); kd [-], n_f [rad/s].
        """
        n = positive(n_f, "n_f")
        basis = np.array([[1.0, n, 0.0], [0.0, 1.0, n], [n, 0.0, 0.0]])
        return cls("pid", ("kp", "ki", "kd"), basis, np.array([1.0, n, 0.0]), n_f=n)

    @property
    def n_gains(self) -> int:
        """Number p of tunable gains."""
        return len(self.gain_names)

    def numerator(self, gains: ArrayLike) -> FloatArray:
        """Return nK's coefficients, shape (q,) for gains (p,) or (c, q) for gains (c, p)."""
        return np.asarray(gains, dtype=np.float64) @ self.num_basis

    def transfer_function(self, gains: ArrayLike) -> control.TransferFunction:
        """Return K(s) for the gains (p,) as a python-control ``TransferFunction``."""
        g = as_array(gains, "gains", (self.n_gains,))
        return control.tf(self.numerator(g), self.den)


def controller_structure(name: str, *, n_f: float | None = None) -> ControllerStructure:
    """Return the structure called ``name`` (one of :data:`STRUCTURES`).

    Parameters
    ----------
    name
        ``"pi"`` or ``"pid"``.
    n_f
        Derivative filter bandwidth [rad/s], required for ``"pid"``.

    Example
    -------
    >>> controller_structure("pi").gain_names
    ('kp', 'ki')
    """
    key = str(name).lower()
    if key == "pi":
        return ControllerStructure.pi()
    if key == "pid":
        if n_f is None:
            raise InvalidInput("structure 'pid' needs a derivative filter n_f > 0 [rad/s]",
                               name="n_f", value=n_f)
        return ControllerStructure.pid(n_f)
    raise UnknownName(f"structure = {name!r} is not one of {list(STRUCTURES)}", name="structure",
                      value=name)


# --- the closed-loop family, evaluated on (candidates x models x frequencies) -------------------


def _asc(p: ArrayLike) -> FloatArray:
    """Descending -> ascending coefficients."""
    return np.asarray(p, dtype=np.float64)[..., ::-1]


class _Family:
    """Precomputed closed loops of one structure over a set of models and a frequency grid.

    Ascending coefficient arrays of length L = q + 2 (q = len(dK)):
    E = s^2 dK; F_m = t2 s dK; A_m = (s + t2) (dK / s) P_des; for gains g,
    N_tc = F_m + t1 g @ B (numerator of T_c) and chi = E + N_tc. Magnitudes are evaluated as
    |p(j w)|^2, a polynomial in w^2 (:func:`_abs2`), so each response on the grid costs one
    matrix product (rows, L) @ (L, F) with the powers of w^2.
    """

    def __init__(self, structure: ControllerStructure, models: FloatArray, xi: float, wd: float,
                 omega: FloatArray) -> None:
        den = _asc(structure.den)  # (q,)
        q = den.size
        L = q + 2
        self.t1 = models[:, 0]
        t2 = models[:, 1]
        self.E = np.concatenate([[0.0, 0.0], den])  # (L,)
        self.F = t2[:, None] * np.concatenate([[0.0], den, [0.0]])[None, :]  # (m, L)
        self.B = np.concatenate([_asc(structure.num_basis), np.zeros((structure.n_gains, 2))], 1)
        pdes = np.array([wd * wd, 2.0 * xi * wd, 1.0])
        a = np.convolve(np.convolve(den[1:], pdes), [0.0, 1.0])  # s (dK / s) P_des, length L
        b = np.convolve(den[1:], pdes)  # (dK / s) P_des, length L - 1
        self.A = a[None, :] + t2[:, None] * np.concatenate([b, [0.0]])[None, :]  # (m, L)
        self.W2 = omega[None, :] ** (2 * np.arange(L)[:, None])  # (L, F): w^(2m)
        self.A2c = _abs2(self.A)  # (m, L): |A_m(j w)|^2 in powers of w^2
        self.A2 = self.A2c @ self.W2  # (m, F)
        self.logw = np.log(omega)
        self.t_refine = np.linspace(0.0, 1.0, _REFINE_POINTS)

    # coefficient arrays for a batch of gains (c, p)
    def _coefs(self, gains: FloatArray) -> tuple[FloatArray, FloatArray]:
        num = gains @ self.B  # (c, L)
        ntc = self.F[None] + self.t1[None, :, None] * num[:, None, :]  # (c, m, L)
        return ntc, ntc + self.E

    def stability(self, gains: FloatArray) -> FloatArray:
        """Largest real part of the closed-loop poles, (c, m) [rad/s]."""
        _, chi = self._coefs(gains)
        lead = chi[..., -1:]
        n = chi.shape[-1] - 1
        comp = np.zeros(chi.shape[:-1] + (n, n))
        comp[..., 0, :] = -chi[..., -2::-1] / lead
        comp[..., np.arange(1, n), np.arange(n - 1)] = 1.0
        return np.linalg.eigvals(comp).real.max(axis=-1)

    def magnitudes(self, gains: FloatArray) -> tuple[FloatArray, FloatArray]:
        """|S/S_des| and |T_c| on the frequency grid, each (c, m, F)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            both = self._squared(*self._abs2_coefs(gains))
        return np.sqrt(both[0]), np.sqrt(both[1])

    def _abs2_coefs(self, gains: FloatArray) -> tuple[FloatArray, FloatArray]:
        """|N_tc(j w)|^2 and |chi(j w)|^2 as polynomials in w^2, each (c, m, L)."""
        ntc, chi = self._coefs(gains)
        return _abs2(ntc), _abs2(chi)

    def _squared(self, ntc2: FloatArray, chi2: FloatArray) -> FloatArray:
        """|S/S_des|^2 and |T_c|^2 on the grid, stacked: (2, c, m, F)."""
        out = np.empty((2, *chi2.shape[:-1], self.W2.shape[1]))
        inv = 1.0 / (chi2 @ self.W2)
        np.multiply(self.A2, inv, out=out[0])
        np.matmul(ntc2, self.W2, out=out[1])
        out[1] *= inv
        return out

    def peaks(self, gains: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Sup over omega in [0, inf] of |S/S_des| and |T_c|, each (c, m).

        Grid maximum, refined in log omega (:meth:`_refine`), and compared with the analytic
        values at omega = 0 and omega -> inf. Meaningful only for stable candidates.
        """
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            return self._peaks(gains)

    def _peaks(self, gains: FloatArray) -> tuple[FloatArray, FloatArray]:
        ntc2, chi2 = self._abs2_coefs(gains)
        shape, L = ntc2.shape[:-1], ntc2.shape[-1]
        vals = self._squared(ntc2, chi2).reshape(-1, self.W2.shape[1])  # (2 N, F), N = c m
        nums = np.concatenate([np.broadcast_to(self.A2c, ntc2.shape).reshape(-1, L),
                               ntc2.reshape(-1, L)])  # (2 N, L)
        dens = np.concatenate([chi2.reshape(-1, L)] * 2)
        ends = np.fmax(nums[:, 0] / dens[:, 0], nums[:, -1] / dens[:, -1])
        out = np.sqrt(np.fmax(self._refine(vals, nums, dens), ends))
        n = out.size // 2
        return out[:n].reshape(shape), out[n:].reshape(shape)

    def _refine(self, vals: FloatArray, nums: FloatArray, dens: FloatArray) -> FloatArray:
        """Refine the grid maxima of rows num/den (R, F) in log omega; return (R,).

        ``nums`` and ``dens`` (R, L) are the squared magnitudes as polynomials in w^2. The grid
        is cut into blocks of ``_REFINE_BLOCK`` points; the block maxima that are local maxima of
        the row (not the edge of a monotone stretch) are the candidate peaks, and the
        ``_REFINE_PEAKS`` highest of each row are refined. One is not enough: at a nonsmooth
        optimum two peaks are equal (e.g. the DC plateau of S/S_des and a resonance), and the
        optimiser would otherwise hide the true one between samples. Two peaks closer than a
        block (0.15 decade by default) are not separated. The bracket of a peak, its two grid
        neighbours, is sampled at ``_REFINE_POINTS`` points at once (a one-level, many-point
        section search: the vectorised counterpart of golden section) and a parabolic step
        through the best sample and its neighbours ends it; the result is the best value seen.
        """
        R, F = vals.shape
        bs = _REFINE_BLOCK
        B = -(-F // bs)
        padded = vals if B * bs == F else np.pad(vals, ((0, 0), (0, B * bs - F)),
                                                 constant_values=-np.inf)
        pos = padded.reshape(R, B, bs).argmax(axis=-1) + bs * np.arange(B)  # (R, B)
        r = np.arange(R)[:, None]
        v = vals[r, pos]
        peak = (((v > vals[r, np.maximum(pos - 1, 0)]) | (pos == 0))
                & (v >= vals[r, np.minimum(pos + 1, F - 1)]))
        cand = np.where(peak, v, -np.inf)
        K = min(_REFINE_PEAKS, B)
        chosen = np.empty((R, K), dtype=np.intp)
        for i in range(K):
            chosen[:, i] = cand.argmax(axis=-1)
            cand[r[:, 0], chosen[:, i]] = -np.inf
        k = pos[r, chosen].ravel()  # (R K,)
        best = vals[r, pos[r, chosen]].ravel()
        nums, dens = np.repeat(nums, K, axis=0), np.repeat(dens, K, axis=0)
        lo = self.logw[np.maximum(k - 1, 0)]
        u = lo[:, None] + (self.logw[np.minimum(k + 1, F - 1)] - lo)[:, None] * self.t_refine
        f = _ratio2(nums, dens, u)  # (R K, P)
        rows = np.arange(R * K)
        j = np.minimum(np.maximum(f.argmax(axis=-1), 1), _REFINE_POINTS - 2)
        y0, y1, y2 = f[rows, j - 1], f[rows, j], f[rows, j + 1]
        curv = y0 - 2.0 * y1 + y2
        step = np.where(curv < 0.0, 0.5 * (y0 - y2) / np.where(curv < 0.0, curv, -1.0), 0.0)
        step = np.minimum(np.maximum(step, -1.0), 1.0)
        us = u[rows, j] + step * (u[:, 1] - u[:, 0])
        best = np.fmax(np.fmax(best, y1), _ratio2(nums, dens, us[:, None])[:, 0])
        return best.reshape(R, K).max(axis=1)


def _ratio2(nums: FloatArray, dens: FloatArray, u: FloatArray) -> FloatArray:
    """num(w^2) / den(w^2) at w = exp(u) (R, P), for polynomials in w^2 (R, L), ascending."""
    x = np.exp(2.0 * u)
    num = np.broadcast_to(nums[:, -1:], x.shape)
    den = np.broadcast_to(dens[:, -1:], x.shape)
    for k in range(nums.shape[1] - 2, -1, -1):  # Horner
        num = num * x + nums[:, k:k + 1]
        den = den * x + dens[:, k:k + 1]
    return num / den


@functools.cache
def _abs2_matrix(L: int) -> FloatArray:
    """M (L^2, L) with |p(j w)|^2 = sum_m (vec(c c^T) @ M)[m] w^(2m), c ascending (L,).

    p(j w) conj(p(j w)) = sum_jk c_j c_k j^(j+k) (-1)^k w^(j+k); the odd j + k cancel and
    j^(2m) = (-1)^m.
    """
    j, k, m = np.ogrid[:L, :L, :L]
    return np.where(j + k == 2 * m, (-1.0) ** ((m + k) % 2), 0.0).reshape(L * L, L)


def _abs2(c: FloatArray) -> FloatArray:
    """Coefficients (..., L) in powers of w^2 of |p(j w)|^2 for ascending real p (..., L)."""
    L = c.shape[-1]
    outer = c[..., :, None] * c[..., None, :]
    return outer.reshape(*c.shape[:-1], L * L) @ _abs2_matrix(L)


# --- input checks and grids ------------------------------------------------------------------


def _bounds(x: ArrayLike, name: str) -> tuple[float, float]:
    """Return a (lo, hi) box side with 0 < lo <= hi."""
    arr = as_array(x, name, (2,))
    lo, hi = float(arr[0]), float(arr[1])
    if lo <= 0.0:
        raise InvalidInput(
            f"{name} = ({lo:g}, {hi:g}): the lower bound must be > 0 [1/s] "
            f"(the model t1/(s + t2) needs t1 > 0 and t2 > 0)",
            name=name, value=(lo, hi),
        )
    if lo > hi:
        raise InvalidInput(
            f"{name} = ({lo:g}, {hi:g}): lower bound > upper bound, expected lo <= hi",
            name=name, value=(lo, hi),
        )
    return lo, hi


def _c_max(c_max: float) -> float:
    try:
        c = float(c_max)
    except (TypeError, ValueError) as e:
        raise InvalidInput(f"c_max = {c_max!r} is not a number", name="c_max", value=c_max) from e
    if not (np.isfinite(c) and 0.0 <= c < 1.0):
        raise InvalidInput(
            f"c_max = {c_max!r}, expected 0 <= c_max < 1 (the coupled model of spec §5 is unstable "
            "for c >= 1, and ||T_c||_inf >= 1 so 1/c_max <= 1 cannot be met)",
            name="c_max", value=c_max,
        )
    return c


def _grid_shape(grid: Sequence[int], name: str) -> tuple[int, int]:
    if isinstance(grid, (str, bytes)) or not isinstance(grid, Sequence) or len(grid) != 2:
        raise InvalidInput(f"{name} = {grid!r}, expected a pair of integers (n_t1, n_t2) >= 2",
                           name=name, value=grid)
    return (positive_int(grid[0], f"{name}[0]", minimum=2),
            positive_int(grid[1], f"{name}[1]", minimum=2))


def _optional_positive(x: float | None, name: str) -> float | None:
    return None if x is None else positive(x, name)


def _model_grid(t1b: tuple[float, float], t2b: tuple[float, float],
                shape: tuple[int, int]) -> FloatArray:
    """(t1, t2) rows of the box grid (vertices included; a degenerate side collapses), (m, 2)."""
    t1 = np.unique(np.linspace(t1b[0], t1b[1], shape[0]))
    t2 = np.unique(np.linspace(t2b[0], t2b[1], shape[1]))
    return np.stack(np.meshgrid(t1, t2, indexing="ij"), axis=-1).reshape(-1, 2)


def _vertices(t1b: tuple[float, float], t2b: tuple[float, float]) -> FloatArray:
    return _model_grid(t1b, t2b, (2, 2))


def default_n_f(t2_bounds: ArrayLike, wd: float = DEFAULT_WD) -> float:
    """Default derivative filter of the PID [rad/s]: a decade above max(wd, t2_hi).

    Example
    -------
    >>> default_n_f((8.0, 12.0), 3.0)
    120.0
    """
    return 10.0 * max(positive(wd, "wd"), _bounds(t2_bounds, "t2_bounds")[1])


def default_frequencies(t2_bounds: ArrayLike, wd: float = DEFAULT_WD, n_f: float | None = None,
                        n_freq: int = 2000) -> FloatArray:
    """Log-spaced frequency grid [rad/s] for the sampled H-infinity evaluation, (n_freq,).

    From 1e-4 min(wd, t2_lo) to 1e3 max(wd, t2_hi, n_f): the template corner wd, the plant pole
    t2 and the derivative filter set the scale of every closed loop worth considering, so three
    decades above put the high-frequency asymptotes (S/S_des -> 1, T_c -> 0) on the grid, and
    four below reach the slow integral mode sqrt(t1 ki / t2) of the small-gain designs that a
    c_max close to 1 requires (T_c -> 1 at DC). With the default 2000 points (about 260 per
    decade for the PI) the grid maximum is within ~1e-4 of the true peak before refinement;
    peaks outside the grid are caught by the exact check of the final design.

    Example
    -------
    >>> w = default_frequencies((8.0, 12.0), 3.0)
    >>> w.shape, round(float(w[0]), 12), round(float(w[-1]), 6)
    ((2000,), 0.0003, 12000.0)
    """
    lo, hi = _bounds(t2_bounds, "t2_bounds")
    wd = positive(wd, "wd")
    top = max(wd, hi, 0.0 if n_f is None else positive(n_f, "n_f"))
    n = positive_int(n_freq, "n_freq", minimum=16)
    return np.geomspace(1e-4 * min(wd, lo), 1e3 * top, n)


def _resolve_structure(structure: str, n_f: float | None, t2b: tuple[float, float],
                       wd: float) -> ControllerStructure:
    if str(structure).lower() == "pid" and n_f is None:
        n_f = default_n_f(t2b, wd)
    return controller_structure(structure, n_f=n_f)


# --- exact evaluation (slycot) ---------------------------------------------------------------


def closed_loop_transfers(
    structure: ControllerStructure, gains: ArrayLike, t1: float, t2: float,
    xi: float = DEFAULT_XI, wd: float = DEFAULT_WD,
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
        perf, tc = closed_loop_transfers(structure, gains, t1, t2, xi, wd)
        maxre[i] = np.roots(perf.den[0][0]).real.max()
        if maxre[i] < 0.0:
            gam[i] = _hinf_norm(perf, "S/S_des", low_g[i])
            tau[i] = _hinf_norm(tc, "T_c", low_t[i])
    return gam, tau, maxre


# --- the result ------------------------------------------------------------------------------


@dataclass(frozen=True)
class PIDesign:
    """A robust PI / PID design of the outer loop and its exact worst-case check.

    Units: t1, t2 [1/s]; kp [1/s] (velocity command per metre of error), ki [1/s^2], kd [-];
    n_f, wd [rad/s]; c_max, xi, every gamma [-]. Norms are exact H-infinity norms (slycot
    ``ab13dd`` through :func:`control.norm`, after a stability check) over ``models``.

    Attributes
    ----------
    structure
        ``"pi"`` or ``"pid"`` (K = kp + ki/s + kd s / (1 + s/n_f)).
    kp, ki, kd
        Gains (kd = 0 for the PI).
    n_f
        Derivative filter [rad/s], ``None`` for the PI.
    t1_bounds, t2_bounds
        The uncertainty box.
    c_max
        Coupling bound; the hard constraint is ||T_c||_inf < 1/c_max.
    xi, wd
        Template S_des = s^2 / (s^2 + 2 xi wd s + wd^2).
    gamma_max
        Required performance level, or ``None``.
    gamma_perf, gamma_coupling
        Worst ||S/S_des||_inf and worst ||T_c||_inf over ``models`` (``inf`` if unstable).
    worst_perf_model, worst_coupling_model
        The (t1, t2) where each worst case occurs.
    feasible
        Stable at every model, ||T_c||_inf < 1/c_max and (if set) gamma_perf <= gamma_max.
    models
        (m, 2) validation grid (t1, t2), vertices included.
    gamma_perf_models, gamma_coupling_models
        (m,) exact norms per model.
    pole_real_max
        (m,) largest real part of the closed-loop poles per model [rad/s].
    vertices
        (v, 2) distinct vertices of the box.
    vertex_poles
        (v, order) closed-loop poles at each vertex [rad/s], sorted by real then imaginary part.

    Notes
    -----
    The paper's K = 6.56 + 13.74/s (c_max = 0.66, 1/c_max = 1.515) on two assumed boxes (the
    paper's identified box is not printed; static gain t1/t2 ~ 1 and time constant 1/t2 ~ 0.1 s):

    - t1, t2 in [8, 12]^2: gamma = 2.036, ||T_c|| = 1.981 (at t1 = 12, t2 = 8): the paper's
      controller violates ||T_c|| < 1.515 there; the optimum PI that meets it (kp = 3.52,
      ki = 4.51) has gamma = 3.017.
    - t1 in [8, 12], t2 in [12, 16]: gamma = 1.524, ||T_c|| = 1.479 (feasible); the optimum PI
      (kp = 6.97, ki = 12.19, close to the paper's gains) has gamma = 1.477.

    Example
    -------
    >>> d = evaluate_design([6.56, 13.74], (8.0, 12.0), (12.0, 16.0), c_max=0.66)
    >>> round(d.gamma_perf, 3), round(d.gamma_coupling, 3), d.feasible
    (1.524, 1.479, True)
    """

    structure: str
    kp: float
    ki: float
    kd: float
    n_f: float | None
    t1_bounds: tuple[float, float]
    t2_bounds: tuple[float, float]
    c_max: float
    xi: float
    wd: float
    gamma_max: float | None
    gamma_perf: float
    gamma_coupling: float
    worst_perf_model: tuple[float, float]
    worst_coupling_model: tuple[float, float]
    feasible: bool
    models: FloatArray
    gamma_perf_models: FloatArray
    gamma_coupling_models: FloatArray
    pole_real_max: FloatArray
    vertices: FloatArray
    vertex_poles: NDArray[np.complex128]

    def __post_init__(self) -> None:
        # Normalise what JSON round trips turn into lists / strings ("inf").
        fix = object.__setattr__
        for name in ("kp", "ki", "kd", "c_max", "xi", "wd", "gamma_perf", "gamma_coupling"):
            fix(self, name, float(getattr(self, name)))
        for name in ("n_f", "gamma_max"):
            if getattr(self, name) is not None:
                fix(self, name, float(getattr(self, name)))
        for name in ("t1_bounds", "t2_bounds", "worst_perf_model", "worst_coupling_model"):
            fix(self, name, tuple(float(v) for v in getattr(self, name)))
        fix(self, "feasible", bool(self.feasible))
        for name in ("models", "gamma_perf_models", "gamma_coupling_models", "pole_real_max",
                     "vertices"):
            fix(self, name, np.asarray(getattr(self, name), dtype=np.float64))
        fix(self, "vertex_poles", np.asarray(self.vertex_poles, dtype=np.complex128))

    # derived quantities
    @property
    def controller_structure(self) -> ControllerStructure:
        """The :class:`ControllerStructure` of this design."""
        return controller_structure(self.structure, n_f=self.n_f)

    @property
    def gains(self) -> FloatArray:
        """(p,) gains in ``controller_structure.gain_names`` order."""
        return np.array([self.kp, self.ki, self.kd][: self.controller_structure.n_gains])

    @property
    def controller(self) -> control.TransferFunction:
        """K(s) as a python-control ``TransferFunction``."""
        return self.controller_structure.transfer_function(self.gains)

    @property
    def coupling_bound(self) -> float:
        """1 / c_max, the bound on ||T_c||_inf (``inf`` if c_max = 0)."""
        return math.inf if self.c_max == 0.0 else 1.0 / self.c_max

    @property
    def coupling_margin(self) -> float:
        """1/c_max - worst ||T_c||_inf (> 0 when the hard constraint holds)."""
        return self.coupling_bound - self.gamma_coupling

    @property
    def coupling_margin_rel(self) -> float:
        """Relative margin 1 - c_max * worst ||T_c||_inf."""
        return 1.0 - self.c_max * self.gamma_coupling

    @property
    def stable(self) -> bool:
        """True when the closed loop is stable at every model of ``models``."""
        return bool(np.all(self.pole_real_max < 0.0))

    def transfer_functions(self, t1: float,
                           t2: float) -> tuple[control.TransferFunction, control.TransferFunction]:
        """(S/S_des, T_c) at the model (t1, t2), see :func:`closed_loop_transfers`."""
        return closed_loop_transfers(self.controller_structure, self.gains, t1, t2, self.xi,
                                     self.wd)

    def frequency_response(
        self, omega: ArrayLike | None = None, models: ArrayLike | None = None
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """``|S/S_des|`` and ``|T_c|`` of a family of realisations.

        Parameters
        ----------
        omega
            (F,) frequencies [rad/s]; default 800 points of :func:`default_frequencies`.
        models
            (m, 2) (t1, t2) rows; default ``self.models``.

        Returns
        -------
        omega, models, perf, coupling
            perf and coupling are (m, F) magnitudes [-].
        """
        w = (default_frequencies(self.t2_bounds, self.wd, self.n_f, 800) if omega is None
             else as_array(omega, "omega", (None,)))
        mods = self.models if models is None else as_array(models, "models", (None, 2))
        fam = _Family(self.controller_structure, mods, self.xi, self.wd, w)
        perf, tc = fam.magnitudes(self.gains[None])
        return w, mods, perf[0], tc[0]

    def plot(self, **kwargs: Any) -> Figure:
        """Draw the paper's Fig 11 (see :func:`overact_pin.plots.plot_hinf_design`)."""
        from .plots import plot_hinf_design

        return plot_hinf_design(self, **kwargs)

    # persistence
    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-compatible dict, including the derived margins and the controller."""
        out = to_jsonable({f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                           if f.name != "vertex_poles"})
        out["vertex_poles"] = {"real": self.vertex_poles.real.tolist(),
                               "imag": self.vertex_poles.imag.tolist()}
        out["coupling_bound"] = to_jsonable(self.coupling_bound)
        out["coupling_margin"] = to_jsonable(self.coupling_margin)
        out["coupling_margin_rel"] = to_jsonable(self.coupling_margin_rel)
        k = self.controller
        out["controller"] = {"num": k.num[0][0].tolist(), "den": k.den[0][0].tolist()}
        return out

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Save as ``path.json`` + ``path.npz`` (atomic); return the JSON path."""
        return save_dataclass(self, path, kind="PIDesign")

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> PIDesign:
        """Load what :meth:`save` wrote; raise :class:`~overact_pin.exceptions.CheckpointError`."""
        obj: PIDesign = load_dataclass(path, {"PIDesign": cls}, kind="PIDesign")
        return obj


def evaluate_design(
    gains: ArrayLike,
    t1_bounds: ArrayLike,
    t2_bounds: ArrayLike,
    c_max: float,
    *,
    xi: float = DEFAULT_XI,
    wd: float = DEFAULT_WD,
    structure: str = "pi",
    n_f: float | None = None,
    grid: Sequence[int] = (7, 7),
    gamma_max: float | None = None,
) -> PIDesign:
    """Check given gains on the box with exact H-infinity norms (slycot).

    Parameters
    ----------
    gains
        (p,) gains in the structure's order: (kp, ki) for ``"pi"``, (kp, ki, kd) for ``"pid"``.
    t1_bounds, t2_bounds
        (lo, hi) of the box [1/s], 0 < lo <= hi.
    c_max
        Coupling bound, 0 <= c_max < 1.
    xi, wd
        Template damping [-] and bandwidth [rad/s].
    structure
        ``"pi"`` or ``"pid"``.
    n_f
        PID derivative filter [rad/s]; default :func:`default_n_f`.
    grid
        (n_t1, n_t2) >= 2 points of the validation grid (vertices included).
    gamma_max
        Optional required level on gamma (only sets ``feasible``).

    Returns
    -------
    PIDesign
        With ``feasible`` False if the gains fail any requirement (nothing is raised).

    Example
    -------
    >>> d = evaluate_design([6.56, 13.74], (8.0, 12.0), (8.0, 12.0), c_max=0.66)
    >>> d.feasible, round(d.gamma_coupling, 3), d.worst_coupling_model
    (False, 1.981, (12.0, 8.0))
    """
    t1b, t2b = _bounds(t1_bounds, "t1_bounds"), _bounds(t2_bounds, "t2_bounds")
    c = _c_max(c_max)
    xi, wd = positive(xi, "xi"), positive(wd, "wd")
    gmax = _optional_positive(gamma_max, "gamma_max")
    struct = _resolve_structure(structure, _optional_positive(n_f, "n_f"), t2b, wd)
    g = as_array(gains, "gains", (struct.n_gains,))
    return _design_from(struct, g, t1b, t2b, c, xi, wd, _grid_shape(grid, "grid"), gmax)


def _design_from(struct: ControllerStructure, g: FloatArray, t1b: tuple[float, float],
                 t2b: tuple[float, float], c: float, xi: float, wd: float,
                 shape: tuple[int, int], gmax: float | None) -> PIDesign:
    models = _model_grid(t1b, t2b, shape)
    omega = default_frequencies(t2b, wd, struct.n_f)
    gam, tau, maxre = _exact(struct, g, models, xi, wd, omega)
    verts = _vertices(t1b, t2b)
    poles = []
    for t1, t2 in verts:
        perf, _ = closed_loop_transfers(struct, g, t1, t2, xi, wd)
        r = np.roots(perf.den[0][0])
        poles.append(r[np.lexsort((r.imag, r.real))])
    ip, ic = int(np.argmax(gam)), int(np.argmax(tau))
    bound = math.inf if c == 0.0 else 1.0 / c
    feasible = (bool(np.all(maxre < 0.0)) and bool(tau[ic] < bound)
                and (gmax is None or bool(gam[ip] <= gmax)))
    kd = float(g[2]) if struct.n_gains > 2 else 0.0
    return PIDesign(
        structure=struct.name, kp=float(g[0]), ki=float(g[1]), kd=kd, n_f=struct.n_f,
        t1_bounds=t1b, t2_bounds=t2b, c_max=c, xi=xi, wd=wd, gamma_max=gmax,
        gamma_perf=float(gam[ip]), gamma_coupling=float(tau[ic]),
        worst_perf_model=tuple(models[ip]), worst_coupling_model=tuple(models[ic]),
        feasible=feasible, models=models, gamma_perf_models=gam, gamma_coupling_models=tau,
        pole_real_max=maxre, vertices=verts, vertex_poles=np.array(poles),
    )


# --- synthesis -------------------------------------------------------------------------------


class _Objective:
    """Exact-penalty objective on log-gains; remembers the best strictly feasible point seen.

    f(x) = max_m gamma_m + penalty * max(0, max_m ||T_c||_m - bound) for candidates stable at
    every model, and _UNSTABLE (1 + largest pole real part) otherwise.
    """

    def __init__(self, family: _Family, bound: float) -> None:
        self.family = family
        self.bound = bound
        self.penalty = _PENALTY
        self.violation = 0.0  # max(0, worst ||T_c|| - bound) of the last candidate evaluated
        self.best_x: FloatArray | None = None
        self.best_gamma = math.inf
        self.min_coupling = math.inf  # smallest worst-case ||T_c|| among stable candidates

    def batch(self, X: FloatArray) -> FloatArray:
        """Objective of the log-gain rows of X (c, p), evaluated together; (c,)."""
        gains = np.exp(X)
        maxre = self.family.stability(gains).max(axis=1)
        gam, tau = self.family.peaks(gains)
        gw, tw = gam.max(axis=1), tau.max(axis=1)
        stable = (maxre < 0.0) & np.isfinite(gw) & np.isfinite(tw)
        viol = np.maximum(tw - self.bound, 0.0)
        self.violation = float(viol[-1]) if stable[-1] else math.inf
        f = np.where(stable, gw + self.penalty * viol, _UNSTABLE * (1.0 + np.maximum(maxre, 0.0)))
        for i in np.flatnonzero(stable):
            self.min_coupling = min(self.min_coupling, float(tw[i]))
            if tw[i] <= self.bound and gw[i] < self.best_gamma:
                self.best_gamma, self.best_x = float(gw[i]), X[i].copy()
        return f

    def __call__(self, x: FloatArray) -> float:
        return float(self.batch(x[None, :])[0])


def _search_box(struct: ControllerStructure, t1b: tuple[float, float],
                t2b: tuple[float, float], wd: float) -> FloatArray:
    """Return reference log-gains: crossover near wd on the mean model, PI zero below it."""
    t1c, t2c = math.sqrt(t1b[0] * t1b[1]), math.sqrt(t2b[0] * t2b[1])
    kp = wd * max(wd, t2c) / t1c  # |L(j wd)| ~ 1 with L ~ t1 kp / (s (s + t2))
    ref = [kp, kp * min(wd, t2b[0]) / 2.0, 0.1 * kp / wd]  # ki / kp < t2_lo (Routh)
    return np.log(np.array(ref[: struct.n_gains]))


def _nelder_mead(obj: _Objective, x0: FloatArray, lo: FloatArray, hi: FloatArray, *,
                 step: float, xatol: float, restarts: int = 0) -> tuple[FloatArray, float]:
    """Run Nelder-Mead from x0 (initial simplex of size ``step``).

    It is restarted from its result with a fresh, smaller simplex while that still improves (at
    most ``restarts`` times). Returns the last (x, f).
    """
    p = x0.size
    x, fbest = x0, math.inf
    for _ in range(restarts + 1):
        simplex = np.clip(np.vstack([x, x + step * np.eye(p)]), lo, hi)
        res = minimize(obj, x, method="Nelder-Mead", bounds=list(zip(lo, hi, strict=True)),
                       options={"initial_simplex": simplex, "xatol": xatol,
                                "fatol": 1e-3 * xatol, "maxfev": 300 * p, "adaptive": p > 2})
        if not res.fun < fbest - 1e-12:
            break
        x, fbest, step = res.x, float(res.fun), max(10.0 * xatol, 0.1 * step)
    return x, fbest


def _multistart(obj: _Objective, x_ref: FloatArray, gen: np.random.Generator, n_starts: int,
                extra: Sequence[FloatArray]) -> None:
    """Multi-start search; the result is ``obj.best_x``.

    Random log-gains are screened in one batch, a coarse Nelder-Mead runs from the best
    ``n_starts`` (and from ``extra``), and the best local solution is polished with restarts.
    """
    p = x_ref.size
    ln10 = math.log(10.0)
    # ki may go twice as far down: small-gain designs need ki / kp -> 0 (see the ray below).
    down = np.array([1.0, 2.0, 1.0])[:p]
    lo, hi = x_ref - down * _BOUND_DECADES * ln10, x_ref + _BOUND_DECADES * ln10
    X = x_ref + gen.uniform(-1.0, 1.0, (max(16 * n_starts, 32), p)) * _START_DECADES * ln10
    # Small gains with ki / kp -> 0 (kp ~ a, ki ~ a^2, kd ~ a): there ||T_c||_inf - 1 ~
    # ki / (t2 kp) + t1 kp / t2^2 -> 0, so some point of this curve meets any c_max < 1, a
    # feasible start even when the coupling constraint is tight.
    ray = x_ref - np.linspace(0.0, _BOUND_DECADES, 17)[:, None] * ln10 * down
    X = np.vstack([X, ray])
    f = np.concatenate([obj.batch(X[i:i + 16]) for i in range(0, len(X), 16)])
    starts = [*X[np.argsort(f, kind="stable")[:n_starts]], *extra]
    local = [_nelder_mead(obj, x0, lo, hi, step=0.3, xatol=1e-3) for x0 in starts]
    x = min(local, key=lambda r: r[1])[0]
    while True:  # exact-penalty continuation: raise the weight until the optimum is feasible
        x, _ = _nelder_mead(obj, x, lo, hi, step=0.05, xatol=1e-7, restarts=3)
        obj(x)
        if obj.violation <= 0.0 or obj.penalty >= _PENALTY_MAX:
            break
        obj.penalty *= 10.0


def _generator(rng: int | np.random.Generator | None) -> np.random.Generator:
    try:
        return np.random.default_rng(rng)
    except (TypeError, ValueError) as e:
        raise InvalidInput(f"rng = {rng!r}, expected an int seed, a numpy Generator or None",
                           name="rng", value=rng) from e


def synthesize_pi(
    t1_bounds: ArrayLike,
    t2_bounds: ArrayLike,
    c_max: float,
    xi: float = DEFAULT_XI,
    wd: float = DEFAULT_WD,
    grid: Sequence[int] = (3, 3),
    rng: int | np.random.Generator | None = 0,
    *,
    structure: str = "pi",
    n_f: float | None = None,
    gamma_max: float | None = None,
    n_freq: int = 2000,
    validation_grid: Sequence[int] = (7, 7),
    n_starts: int = 6,
    margin: float = 1e-4,
) -> PIDesign:
    """Robust structured H-infinity design of K(s) for the box of models (paper §5, spec §6).

    Minimises the worst-case gamma = ||S/S_des||_inf over the (t1, t2) box subject to the
    worst-case ||T_c||_inf < 1/c_max and closed-loop stability (method in the module docstring).
    The returned design is checked with exact norms on ``validation_grid`` and never violates
    the coupling constraint there.

    Parameters
    ----------
    t1_bounds, t2_bounds
        (lo, hi) of the box [1/s], 0 < lo <= hi (lo == hi: no uncertainty on that parameter).
    c_max
        Bound on the cross-coupling, 0 <= c_max < 1 (paper: 0.66).
    xi, wd
        Template damping [-] and bandwidth [rad/s] (paper: 0.7 and 3 rad/s).
    grid
        (n_t1, n_t2) >= 2 models per side used by the optimiser (vertices included).
    rng
        Seed or generator of the random starts; same seed, bit-identical result.
    structure
        ``"pi"`` (K = kp + ki/s) or ``"pid"`` (K = kp + ki/s + kd s / (1 + s/n_f)).
    n_f
        PID derivative filter [rad/s]; default :func:`default_n_f` (10 max(wd, t2_hi)).
    gamma_max
        Optional hard requirement gamma <= gamma_max.
    n_freq
        Points of the frequency grid (:func:`default_frequencies`).
    validation_grid
        (n_t1, n_t2) of the exact check; with the defaults it contains ``grid``.
    n_starts
        Number of Nelder-Mead starts (the best of 16 n_starts random candidates).
    margin
        Relative safety margin, 0 < margin < 0.5: the optimiser targets
        ||T_c|| <= (1 - margin) / c_max and the exact check accepts up to (1 - margin/2) / c_max.

    Returns
    -------
    PIDesign
        ``feasible`` is True; ``coupling_margin`` is the margin left on the hard constraint.

    Raises
    ------
    InvalidInput
        Bad bounds, c_max outside [0, 1), non-positive xi or wd, bad grid.
    UnknownName
        ``structure`` not in :data:`STRUCTURES`.
    InfeasibleSpecification
        ``gamma_max`` cannot be met (the message gives the best gamma reached), or no stable
        design meeting the coupling constraint was found.
    SolverError
        slycot failed, or the exact check kept finding violations.

    Example
    -------
    >>> d = synthesize_pi((10.0, 10.0), (10.0, 10.0), c_max=0.66)
    >>> round(d.kp, 2), round(d.ki, 2), round(d.gamma_perf, 3), d.coupling_margin > 0
    (5.1, 6.34, 1.42, True)
    """
    t1b, t2b = _bounds(t1_bounds, "t1_bounds"), _bounds(t2_bounds, "t2_bounds")
    c = _c_max(c_max)
    xi, wd = positive(xi, "xi"), positive(wd, "wd")
    shape, vshape = _grid_shape(grid, "grid"), _grid_shape(validation_grid, "validation_grid")
    gmax = _optional_positive(gamma_max, "gamma_max")
    n_starts = positive_int(n_starts, "n_starts")
    margin = float(margin)
    if not 0.0 < margin < 0.5:
        raise InvalidInput(f"margin = {margin!r}, expected 0 < margin < 0.5", name="margin",
                           value=margin)
    struct = _resolve_structure(structure, _optional_positive(n_f, "n_f"), t2b, wd)
    omega = default_frequencies(t2b, wd, struct.n_f, n_freq)
    gen = _generator(rng)
    bound = math.inf if c == 0.0 else 1.0 / c
    if gmax is not None and gmax <= 1.0:
        raise InfeasibleSpecification(
            f"performance requirement gamma_max = {gmax:g} cannot be met by any controller: "
            "||S/S_des||_inf >= 1 since S/S_des -> 1 at high frequency",
            requirement="gamma_max", best=1.0,
        )

    target = bound * (1.0 - margin)  # what the optimiser aims at (sampled models and norms)
    accept = bound * (1.0 - margin / 2.0)  # what the exact check accepts
    models = _model_grid(t1b, t2b, shape)
    x_ref = _search_box(struct, t1b, t2b, wd)
    extra: list[FloatArray] = []
    for _ in range(_MAX_ROUNDS):
        obj = _Objective(_Family(struct, models, xi, wd, omega), target)
        _multistart(obj, x_ref, gen, n_starts, extra)
        if obj.best_x is None:
            raise InfeasibleSpecification(
                f"coupling requirement ||T_c||_inf < 1/c_max = {bound:.6g} not met by any stable "
                f"{struct.name.upper()} found on t1 in {list(t1b)}, t2 in {list(t2b)}: the best "
                f"worst-case ||T_c||_inf reached is {obj.min_coupling:.6g}",
                requirement="coupling", best=obj.min_coupling,
            )
        design = _design_from(struct, np.exp(obj.best_x), t1b, t2b, c, xi, wd, vshape, gmax)
        bad = (design.pole_real_max >= 0.0) | (design.gamma_coupling_models > accept)
        if not bad.any():
            break
        # The sampled models or frequencies missed a worse (or unstable) model: add the offending
        # models, back the target off by the violation, and solve again from the last optimum.
        models = np.unique(np.vstack([models, design.models[bad]]), axis=0)
        if np.isfinite(design.gamma_coupling) and design.gamma_coupling > accept:
            target -= design.gamma_coupling - target
        extra = [obj.best_x]
    else:
        raise SolverError(
            f"the exact check on the {vshape[0]}x{vshape[1]} validation grid still finds "
            f"||T_c||_inf = {design.gamma_coupling:.6g} > {accept:.6g} or an unstable model "
            f"after {_MAX_ROUNDS} rounds; use a finer grid or more frequencies",
            design=design,
        )
    if gmax is not None and design.gamma_perf > gmax:
        raise InfeasibleSpecification(
            f"performance requirement ||S/S_des||_inf <= gamma_max = {gmax:g} cannot be met "
            f"together with ||T_c||_inf < 1/c_max = {bound:.4g} on t1 in {list(t1b)}, "
            f"t2 in {list(t2b)}: the best worst-case gamma reached is {design.gamma_perf:.4g} "
            f"({_gains_text(design)}, worst model t1 = {design.worst_perf_model[0]:g}, "
            f"t2 = {design.worst_perf_model[1]:g})",
            requirement="gamma_max", best=design.gamma_perf, design=design,
        )
    return design


def _gains_text(d: PIDesign) -> str:
    names = d.controller_structure.gain_names
    return ", ".join(f"{n} = {v:.4g}" for n, v in zip(names, d.gains, strict=True))
