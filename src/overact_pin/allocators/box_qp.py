"""Box-constrained strictly convex QPs, a stack of them at once: a batched primal active-set method.

For every row ``b`` of a stack it solves

    min_x ½ xᵀ P_b x + c_bᵀ x   s.t.  lo_b ≤ x ≤ hi_b

with ``P_b`` (n, n) symmetric positive definite (so the solution is unique) and bounds that may
be infinite or equal (a fixed variable). It is the QP of the ``"qp"`` allocator
(:mod:`overact_pin.allocators.qp`), written for its shape: n is small (the robot's joints),
the stack is large (every manoeuvre of a tuning generation), and most rows have no or few
active bounds. All rows advance together; a row leaves the loop when it is optimal.

The method (Nocedal & Wright, *Numerical Optimization*, 2nd ed., Algorithm 16.3, for bound
constraints):

1. Unconstrained minimiser ``z = −P⁻¹c``; ``x = clip(z)`` is feasible, and the bounds it was
   clipped to form the working set ``W`` (at their bound). A row whose ``z`` was inside the box
   is done.
2. Repeat for the rows not done: the minimiser ``z`` of the objective with the variables of
   ``W`` fixed (one linear solve: ``P`` restricted to the free variables, written as an (n, n)
   matrix with identity rows and columns for the fixed ones, so that the stack is one call of
   :func:`numpy.linalg.solve`).

   - ``z`` inside the box: move to it, then read the multipliers of ``W`` from the gradient
     ``g = P x + c`` (``g_i`` at a lower bound, ``−g_i`` at an upper one). All ≥ −tol: optimal.
     Else free the bound of the most negative multiplier.
   - ``z`` outside: step from ``x`` towards ``z`` up to the first bound met, and add it to ``W``.

Each step strictly lowers the objective or adds a bound, so a row ends after finitely many
iterations; with n variables it typically takes one to three. Rows still running after
``max_iter`` iterations are reported (``converged`` False) for the caller to solve otherwise.

Example
-------
>>> import numpy as np
>>> P = np.array([[[2.0, 0.0], [0.0, 2.0]]])
>>> c = np.array([[-4.0, 1.0]])                 # unconstrained minimiser (2, −0.5)
>>> res = solve_box_qp(P, c, np.array([[-1.0, -1.0]]), np.array([[1.0, 1.0]]))
>>> res.x.tolist(), res.converged.tolist()
([[1.0, -0.5]], [True])
"""

from __future__ import annotations

from typing import NamedTuple, cast

import numpy as np

from .._validation import FloatArray

#: Multipliers above ``−MULTIPLIER_RTOL × scale`` count as ≥ 0 (scale: the size of the gradient's
#: terms in the row, ``|c| + |P| |x|``).
MULTIPLIER_RTOL = 1e-12


class BoxQPResult(NamedTuple):
    """Solutions of a stack of box QPs (:func:`solve_box_qp`).

    Attributes
    ----------
    x
        (B, n) the minimisers, within ``[lo, hi]`` exactly.
    converged
        (B,) bool: the row was proven optimal (its multipliers ≥ −tol) within ``max_iter``;
        False also for a row whose ``P`` or ``c`` is not finite (its ``x`` is then NaN).
    iterations
        (B,) int: active-set iterations after the unconstrained solve (0: no bound active).
    at_lower, at_upper
        (B, n) bool: the working set at the end (the active bounds of an optimal row).
    """

    x: FloatArray
    converged: np.ndarray
    iterations: np.ndarray
    at_lower: np.ndarray
    at_upper: np.ndarray


def _matvec(P: FloatArray, x: FloatArray) -> FloatArray:
    """``P x`` row by row, (B, n, n) × (B, n) → (B, n), the same for a row in any stack."""
    out: FloatArray = np.einsum("bij,bj->bi", P, x)
    return out


def _restricted_solve(P: FloatArray, rhs: FloatArray, free: np.ndarray) -> FloatArray:
    """Solve ``P_FF z_F = rhs_F`` (z = rhs on the fixed variables) for every row at once."""
    both = free[:, :, None] & free[:, None, :]
    n = P.shape[-1]
    M = np.where(both, P, np.eye(n))
    return cast(FloatArray, np.linalg.solve(M, rhs[..., None])[..., 0])


def kkt_residual(P: FloatArray, c: FloatArray, lo: FloatArray, hi: FloatArray,
                 x: FloatArray) -> FloatArray:
    """Return each row's first-order optimality residual of ``x`` (B,) (0 at the optimum).

    The largest of: the bound violation, and per variable the part of the gradient
    ``g = P x + c`` that a bound cannot hold — ``|g_i|`` strictly inside the box, ``max(0, −g_i)``
    at a lower bound, ``max(0, g_i)`` at an upper one (both allowed when ``lo_i = hi_i``).

    Example
    -------
    >>> import numpy as np
    >>> P, c = np.eye(2)[None], np.array([[-2.0, 0.5]])
    >>> lo, hi = np.full((1, 2), -1.0), np.full((1, 2), 1.0)
    >>> kkt_residual(P, c, lo, hi, np.array([[1.0, -0.5]])).tolist()
    [0.0]
    """
    g = _matvec(P, x) + c
    at_lo, at_hi = x <= lo, x >= hi
    r = np.where(at_lo & at_hi, 0.0,
                 np.where(at_lo, np.maximum(-g, 0.0),
                          np.where(at_hi, np.maximum(g, 0.0), np.abs(g))))
    viol = np.maximum(np.maximum(lo - x, x - hi), 0.0)
    out: FloatArray = np.max(np.maximum(r, viol), axis=-1)
    return out


def solve_box_qp(P: FloatArray, c: FloatArray, lo: FloatArray, hi: FloatArray, *,
                 max_iter: int | None = None) -> BoxQPResult:
    """Solve ``min ½ xᵀPx + cᵀx, lo ≤ x ≤ hi`` for a stack of B problems (module docstring).

    Parameters
    ----------
    P
        (B, n, n) symmetric positive definite matrices (not checked: a singular one raises
        :class:`numpy.linalg.LinAlgError`).
    c
        (B, n) linear terms.
    lo, hi
        (B, n) bounds, ``lo ≤ hi``; ``±inf`` allowed, ``lo = hi`` fixes a variable.
    max_iter
        Active-set iterations at most (default ``4 n + 10``).

    Returns
    -------
    BoxQPResult
        The minimisers and, per row, whether it was proven optimal.
    """
    B, n = c.shape
    x = np.empty((B, n))
    converged = np.zeros(B, dtype=bool)
    iterations = np.zeros(B, dtype=int)
    at_lo = np.zeros((B, n), dtype=bool)
    at_hi = np.zeros((B, n), dtype=bool)
    if B == 0:
        return BoxQPResult(x, converged, iterations, at_lo, at_hi)
    limit = 4 * n + 10 if max_iter is None else max_iter
    z = np.linalg.solve(P, -c[..., None])[..., 0]
    finite = np.isfinite(z).all(axis=1)  # a non-finite P or c: not solved, reported
    x[:] = np.minimum(np.maximum(z, lo), hi)
    at_lo[:] = z <= lo
    at_hi[:] = (z >= hi) & ~at_lo
    fixed = lo == hi
    at_lo |= fixed
    converged[:] = ~(at_lo | at_hi).any(axis=1) & finite
    rows = np.flatnonzero(~converged & finite)
    for _ in range(limit):
        if rows.size == 0:
            break
        Pr, cr, lor, hir, xr = P[rows], c[rows], lo[rows], hi[rows], x[rows]
        lw, uw, fx = at_lo[rows], at_hi[rows], fixed[rows]
        work = lw | uw
        free = ~work
        xw = np.where(work, xr, 0.0)
        rhs = np.where(free, -(cr + _matvec(Pr, xw)), xr)
        z = _restricted_solve(Pr, rhs, free)
        below, above = free & (z < lor), free & (z > hir)
        blocked = (below | above).any(axis=1)
        iterations[rows] += 1
        # rows whose subspace minimiser is feasible: move there, check the multipliers
        ok = ~blocked
        if ok.any():
            xo = z[ok]
            g = _matvec(Pr[ok], xo) + cr[ok]
            mult = np.where(lw[ok], g, np.where(uw[ok], -g, np.inf))
            mult = np.where(fx[ok], np.inf, mult)
            scale = np.abs(cr[ok]).max(axis=1) + np.abs(Pr[ok]).max(axis=(1, 2)) \
                * np.abs(xo).sum(axis=1)
            worst = np.argmin(mult, axis=1)
            low = mult[np.arange(len(worst)), worst] < -MULTIPLIER_RTOL * np.maximum(scale, 1.0)
            idx = rows[ok]
            x[idx] = xo
            converged[idx[~low]] = True
            drop = idx[low]
            at_lo[drop, worst[low]] = False
            at_hi[drop, worst[low]] = False
        # rows whose minimiser leaves the box: step to the first bound met, add it to W
        if blocked.any():
            xb, zb = xr[blocked], z[blocked]
            d = zb - xb
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(below[blocked], (lor[blocked] - xb) / d,
                                 np.where(above[blocked], (hir[blocked] - xb) / d, np.inf))
            ratio = np.maximum(ratio, 0.0)  # a free variable sitting on its bound: a zero step
            first = np.argmin(ratio, axis=1)
            k = np.arange(len(first))
            alpha = np.minimum(ratio[k, first], 1.0)
            xn = np.minimum(np.maximum(xb + alpha[:, None] * d, lor[blocked]), hir[blocked])
            lower_hit = below[blocked][k, first]
            xn[k, first] = np.where(lower_hit, lor[blocked][k, first], hir[blocked][k, first])
            idx = rows[blocked]
            x[idx] = xn
            at_lo[idx[lower_hit], first[lower_hit]] = True
            at_hi[idx[~lower_hit], first[~lower_hit]] = True
        rows = np.flatnonzero(~converged & finite)
    return BoxQPResult(x, converged, iterations, at_lo, at_hi)


__all__ = ["MULTIPLIER_RTOL", "BoxQPResult", "kkt_residual", "solve_box_qp"]
