"""The dedicated structured H∞ synthesis of the PI / PID: Nelder–Mead on an exact penalty.

This is the implementation :func:`~overact_pin.hinf.synthesize_pi` had before it became a thin
case of the general tuner (:func:`overact_pin.structured.tune_structured`, issue 12). It is
kept as the independent reference the general tool is tested and benchmarked against
(``tests/test_hinf.py``, ``benchmarks/bench_structured.py``): a different evaluation (squared
magnitudes as polynomials in omega^2, exact analytic limits at 0 and infinity), a different
optimiser (multi-start Nelder-Mead) and the same exact check (:func:`~.design._design_from`).
Both solve the same problem; the general tool's optimum is equal or slightly better (see
``synthesize_pi``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import minimize

from .._validation import FloatArray
from ..exceptions import InfeasibleSpecification, SolverError
from ..paper import TEMPLATE_WD, TEMPLATE_XI
from .box import (
    _model_grid,
    _pi_setup,
)
from .design import PIDesign, _design_from
from .frequency import _Family
from .structure import ControllerStructure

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
# Rounds of "add violating models, back off, re-solve" before giving up.
_MAX_ROUNDS = 5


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


def synthesize_pi_reference(
    t1_bounds: ArrayLike,
    t2_bounds: ArrayLike,
    c_max: float,
    *,
    xi: float = TEMPLATE_XI,
    wd: float = TEMPLATE_WD,
    grid: Sequence[int] = (3, 3),
    rng: int | np.random.Generator | None = 0,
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
    >>> d = synthesize_pi_reference((10.0, 10.0), (10.0, 10.0), c_max=0.66)
    >>> round(d.kp, 2), round(d.ki, 2), round(d.gamma_perf, 3), d.coupling_margin > 0
    (5.1, 6.34, 1.42, True)
    """
    t1b, t2b, c, xi, wd, shape, vshape, gmax, n_starts, margin, struct, omega, gen, bound, \
        target, accept = _pi_setup(
            t1_bounds, t2_bounds, c_max, xi=xi, wd=wd, grid=grid,
            validation_grid=validation_grid, gamma_max=gamma_max, n_starts=n_starts,
            margin=margin, structure=structure, n_f=n_f, n_freq=n_freq, rng=rng)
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
