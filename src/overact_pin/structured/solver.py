"""Nonsmooth local solver: BFGS on the max function with a weak Wolfe line search, multi-start.

The problem is min_x max_soft f_i(x) subject to max_hard f_i(x) <= 1 and every closed loop
stable (spectral abscissa <= -eps), over all models. It is solved as the exact penalty

    Phi(x) = max_soft f(x) + mu * max(0, max_hard f(x) - target),   target = 1 - margin,

with Phi = +inf for an unstable candidate (the line search backs off), and mu raised tenfold
while the optimum still violates the hard requirements (the continuation ``synthesize_pi``
uses).

Why BFGS rather than the Apkarian–Noll bundle QP: the objective is a max of smooth pieces
(one per requirement, model and peak); its gradient exists almost everywhere and is given by
the peak singular vectors (:meth:`~.engine.Engine.gradient`). BFGS with a weak Wolfe line
search (Lewis & Overton, "Nonsmooth optimization via quasi-Newton methods", Math. Prog. 2013;
the engine of HIFOO and GRANSO) builds up the ill-conditioning of the kink automatically and
converges to nonsmooth minimisers (two equal peaks, a peak equal to a hard bound) without
identifying the active set; the bundle QP needs that identification and a trust region. The
final *polish* restarts BFGS from its result with a fresh Hessian until the value stops
improving (a stalled BFGS usually resumes), which removes the early stops of the inexact
line search at kinks.

Unstable starts are first stabilised by minimising the worst spectral abscissa (same BFGS,
central-difference gradient).

Example
-------
>>> import numpy as np
>>> res = bfgs(lambda x: (abs(x[0]) + 2 * abs(x[1]), np.sign(x) * [1, 2]),
...            np.array([1.3, -0.7]), np.full(2, -10.0), np.full(2, 10.0))
>>> bool(res.f < 1e-6)
True
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
#: A gradient, or a function that computes it when the solver needs it (a line search
#: rejects most trial points on their value alone).
Gradient = FloatArray | Callable[[], FloatArray]
Oracle = Callable[[FloatArray], tuple[float, Gradient | None]]


def _grad(g: Gradient | None) -> FloatArray | None:
    return g() if callable(g) else g


class LocalResult(NamedTuple):
    """Result of one local BFGS run.

    Attributes
    ----------
    x
        Best point (p,).
    f
        Objective there.
    history
        Objective after every iteration.
    evaluations
        Number of oracle calls.
    """

    x: FloatArray
    f: float
    history: list[float]
    evaluations: int


def _line_search(oracle: Oracle, x: FloatArray, f: float, g: FloatArray, d: FloatArray,
                 lo_b: FloatArray, hi_b: FloatArray, c1: float = 1e-4, c2: float = 0.9,
                 max_iter: int = 40) -> tuple[float, FloatArray, float, FloatArray | None, int]:
    """Weak Wolfe bracketing / bisection (Lewis–Overton); projected on the bounds.

    Returns (t, x_t, f_t, g_t, calls); t = 0 when no decrease was found.
    """
    lo, hi, t = 0.0, math.inf, 1.0
    gd = float(g @ d)
    # the best point so far; its gradient is computed if it is returned
    lazy: tuple[float, FloatArray, float, Gradient | None] = (0.0, x, f, g)
    calls = 0
    for _ in range(max_iter):
        xt = np.clip(x + t * d, lo_b, hi_b)
        ft, g_or_fn = oracle(xt)
        calls += 1
        if np.isfinite(ft) and ft < lazy[2]:
            lazy = (t, xt, ft, g_or_fn)
        gt = None if not np.isfinite(ft) or ft > f + c1 * t * gd else _grad(g_or_fn)
        if gt is None:
            hi = t
        elif float(gt @ d) < c2 * gd:
            lo = t
            if lazy[1] is xt:
                lazy = (t, xt, ft, gt)
        else:
            return t, xt, ft, gt, calls
        t = 0.5 * (lo + hi) if np.isfinite(hi) else 2.0 * lo
        if hi - lo < 1e-14 * max(1.0, lo):
            break
    return lazy[0], lazy[1], lazy[2], _grad(lazy[3]), calls


def bfgs(oracle: Oracle, x0: FloatArray, lower: FloatArray, upper: FloatArray, *,
         max_iter: int = 200, ftol: float = 1e-10, stop: float = -math.inf,
         line_iter: int = 40) -> LocalResult:
    """BFGS with a weak Wolfe line search on a nonsmooth function, within box bounds.

    Parameters
    ----------
    oracle
        ``x -> (f, grad)``; ``f = inf`` (grad ``None``) outside the domain. ``grad`` may be
        a function of no argument that returns it (called only where it is needed).
    x0
        (p,) start, with a finite value.
    lower, upper
        (p,) bounds (the line search projects on them).
    max_iter
        Iterations.
    ftol
        Stop when 5 successive iterations improve by less than ``ftol * (1 + |f|)`` in total.
    stop
        Stop as soon as ``f <= stop``.
    line_iter
        Oracle calls per line search (at a kink the weak Wolfe bisection may use them all;
        the best decrease found is then taken).

    Returns
    -------
    LocalResult
    """
    x = np.clip(np.asarray(x0, dtype=float), lower, upper)
    f, g0 = oracle(x)
    g = _grad(g0)
    calls = 1
    hist = [f]
    if not np.isfinite(f) or g is None:
        return LocalResult(x, f, hist, calls)
    p = x.size
    H = np.eye(p)
    first = True
    for _ in range(max_iter):
        if f <= stop:
            break
        # projected direction: free the coordinates that sit on a bound and push outward
        d = -H @ g
        at_lo, at_hi = (x <= lower) & (d < 0), (x >= upper) & (d > 0)
        d[at_lo | at_hi] = 0.0
        if float(g @ d) >= 0.0 or not np.all(np.isfinite(d)):
            H = np.eye(p)
            d = -g.copy()
            d[((x <= lower) & (d < 0)) | ((x >= upper) & (d > 0))] = 0.0
            if float(g @ d) >= 0.0:
                break
        t, xn, fn, gn, c = _line_search(oracle, x, f, g, d, lower, upper, max_iter=line_iter)
        calls += c
        if t == 0.0 or gn is None:
            break
        s, y = xn - x, gn - g
        sy = float(s @ y)
        if sy > 1e-12 * float(np.linalg.norm(s) * np.linalg.norm(y)):
            if first:
                H = (sy / float(y @ y)) * np.eye(p)
                first = False
            rho = 1.0 / sy
            V = np.eye(p) - rho * np.outer(s, y)
            H = V @ H @ V.T + rho * np.outer(s, s)
        x, f, g = xn, fn, gn
        hist.append(f)
        if len(hist) > 5 and hist[-6] - hist[-1] < ftol * (1.0 + abs(hist[-1])):
            break
        if float(np.linalg.norm(s)) < 1e-14 * (1.0 + float(np.linalg.norm(x))):
            break
    return LocalResult(x, f, hist, calls)


def polish(oracle: Oracle, res: LocalResult, lower: FloatArray, upper: FloatArray, *,
           rounds: int = 3, max_iter: int = 200) -> LocalResult:
    """Restart :func:`bfgs` from ``res`` with a fresh Hessian while it still improves."""
    hist, calls = list(res.history), res.evaluations
    x, f = res.x, res.f
    for _ in range(rounds):
        r = bfgs(oracle, x, lower, upper, max_iter=max_iter)
        hist.extend(r.history[1:])
        calls += r.evaluations
        if not r.f < f - 1e-8 * (1.0 + abs(f)):
            break
        x, f = r.x, r.f
    return LocalResult(x, f, hist, calls)


Piece = tuple[float, FloatArray]


def standard_qp(Q: FloatArray, f: FloatArray, E: FloatArray, e: FloatArray,
                z0: FloatArray, max_iter: int = 200) -> FloatArray:
    """Minimise 1/2 z^T Q z - f^T z subject to E z = e, z >= 0 (Q positive semidefinite).

    A primal active-set method from the feasible ``z0``: solve the equality-constrained
    problem on the free variables (least squares: Q may be singular), step to it or to the
    first bound met, and free the fixed variable of most negative multiplier when the
    subproblem is solved. Finite for these small problems (tens of variables).
    """
    n = f.size
    # a tiny ridge makes every subproblem's solution unique (Q is often singular: rank <= p)
    Q = Q + 1e-12 * max(float(np.trace(Q)), 1e-300) * np.eye(n)
    z = z0.astype(float).copy()
    free = z > 0
    for _ in range(max_iter):
        F = np.flatnonzero(free)
        k, m = F.size, E.shape[0]
        K = np.zeros((k + m, k + m))
        K[:k, :k] = Q[np.ix_(F, F)]
        K[:k, k:] = -E[:, F].T
        K[k:, :k] = E[:, F]
        rhs = np.r_[f[F], e]
        sol = np.linalg.lstsq(K, rhs, rcond=None)[0]
        target = np.zeros(n)
        target[F] = sol[:k]
        step = target - z
        neg = (step < 0) & free
        alpha, hit = 1.0, -1
        if np.any(neg):
            ratios = -z[neg] / step[neg]
            if float(ratios.min()) < 1.0:
                alpha, hit = float(ratios.min()), int(np.flatnonzero(neg)[np.argmin(ratios)])
        z = z + alpha * step
        if hit >= 0:  # a bound became active: fix it
            z[hit] = 0.0
            free[hit] = False
            continue
        y = sol[k:]
        w = Q @ z - f - E.T @ y  # multipliers of z >= 0 (>= 0 at the optimum)
        w[free] = 0.0
        j = int(np.argmin(w))
        if w[j] >= -1e-14 * (1.0 + float(np.abs(f).max())):
            break
        free[j] = True
    return np.maximum(z, 0.0)


def proximal_step(soft: list[Piece], hard: list[Piece], mu: float, target: float,
                  tau: float, x: FloatArray, scale: FloatArray, lower: FloatArray,
                  upper: FloatArray) -> tuple[FloatArray, float]:
    """Step of the proximal bundle method on the exact penalty (Apkarian & Noll 2006).

    The cuts ``(value at x, gradient)`` give the model
    ``max_k (f_k + g_k d) + mu max(0, max_l (h_l - target + g_l d))``; the step minimises it
    plus ``|d / scale|^2 / (2 tau)``. Solved exactly in the dual (weights lam on the simplex
    for the soft cuts, nu >= 0 with sum nu <= mu for the hard ones; d = -tau scale^2 (G^T lam
    + H^T nu)) by :func:`standard_qp`, then clipped to the bounds. At a kink where
    two models or two peaks of one model are equal, the step moves along the valley (the
    min-norm element of the cuts' convex hull) where BFGS line searches only meet the kink.
    Returns ``(d, predicted decrease of the model)``.
    """
    p = x.size
    f0 = max(v for v, _ in soft)
    fs = np.array([v for v, _ in soft]) - f0
    Gs = np.array([g * scale for _, g in soft]).reshape(len(soft), p)
    fh = np.array([v - target for v, _ in hard])
    Gh = np.array([g * scale for _, g in hard]).reshape(len(hard), p)
    ns, nh = fs.size, fh.size
    f = np.r_[fs, fh]
    G = np.vstack([Gs, Gh])
    # dual variables: soft weights (sum 1), hard weights and a slack (sum mu), all >= 0
    Q = np.zeros((ns + nh + 1, ns + nh + 1))
    Q[: ns + nh, : ns + nh] = tau * (G @ G.T)
    E = np.zeros((2, ns + nh + 1))
    E[0, :ns] = 1.0
    E[1, ns:] = 1.0
    z0 = np.zeros(ns + nh + 1)
    z0[int(np.argmax(fs))] = 1.0
    z0[-1] = mu
    z = standard_qp(Q, np.r_[f, 0.0], E, np.array([1.0, mu]), z0)
    lam = z[: ns + nh]
    dz = -tau * (G.T @ lam)
    d = np.clip(x + dz * scale, lower, upper) - x
    dz = d / scale
    phi = mu * max(0.0, float(fh.max()) if fh.size else 0.0)  # minus f0, like the model
    model = float(np.max(fs + Gs @ dz))
    if fh.size:
        model += mu * max(0.0, float(np.max(fh + Gh @ dz)))
    return d, phi - model


@dataclass
class StartResult:
    """One start of the multi-start search (internal, picklable)."""

    index: int
    x: FloatArray
    stable: bool
    soft: float
    hard: float
    phi: float
    alpha: float
    history: list[float] = field(default_factory=list)
    evaluations: int = 0


__all__ = ["LocalResult", "StartResult", "bfgs", "polish", "proximal_step"]
