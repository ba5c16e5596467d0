"""The hypervolume of a two-criterion Pareto front: the area it dominates below a reference.

Both criteria are minimised. With the front's points sorted by the first criterion
(f1 ascending, hence f2 descending on a front), the dominated region below the reference point
``r = (r1, r2)`` is a staircase of rectangles:

    HV = Σ_i (r1 − f1_i) · (f2_{i−1} − f2_i),   f2_0 = r2,

over the non-dominated points with ``f < r`` in both criteria (points not strictly better than
the reference in both add nothing). Comparing fronts needs one reference for all of them
(:func:`common_reference`).

Example
-------
>>> hypervolume([[1.0, 3.0], [2.0, 1.0]], (4.0, 4.0))
7.0
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array
from ..exceptions import InvalidInput
from .result import pareto_front


def hypervolume(points: ArrayLike, reference: ArrayLike) -> float:
    """Area [deg·s] dominated by ``points`` (k, 2) below ``reference`` (2,).

    Points need not be a front (dominated ones add nothing); an empty set has 0.

    Raises
    ------
    InvalidInput
        ``points`` not (k, 2) finite, or ``reference`` not two finite numbers.
    """
    r = as_array(reference, "reference", (2,))
    if np.size(points) == 0:
        return 0.0
    P = as_array(points, "points", (None, 2))
    inside = P[np.all(P < r, axis=1)]
    if not inside.size:
        return 0.0
    front = inside[pareto_front(inside, np.ones(len(inside), dtype=bool))]
    # distinct points sorted by f1 ascending: f2 strictly decreasing
    f2_prev = np.concatenate([[r[1]], front[:-1, 1]])
    return float(np.sum((r[0] - front[:, 0]) * (f2_prev - front[:, 1])))


def common_reference(fronts: list[ArrayLike] | tuple[ArrayLike, ...], *,
                     margin: float = 0.1) -> FloatArray:
    """One reference point (2,) for several fronts: their worst values, ``margin`` beyond.

    Per criterion, ``worst + margin × (worst − best)`` over every point of every front (a
    span of 0 gives ``worst + margin × max(|worst|, 1)``), so every front point lies strictly
    inside and contributes.

    Raises
    ------
    InvalidInput
        No point at all, or a negative margin.

    Example
    -------
    >>> common_reference([[[1.0, 3.0]], [[2.0, 1.0]]]).tolist()
    [2.1, 3.2]
    """
    arrays = [np.asarray(f, dtype=np.float64).reshape(-1, 2) for f in fronts]
    allp = np.concatenate(arrays) if arrays else np.empty((0, 2))
    if not allp.size:
        raise InvalidInput("no front point to place a reference point beyond",
                           name="fronts", value=len(arrays))
    if not margin >= 0:
        raise InvalidInput(f"margin = {margin!r}, expected >= 0", name="margin", value=margin)
    worst, best = allp.max(axis=0), allp.min(axis=0)
    span = worst - best
    span = np.where(span > 0, span, np.maximum(np.abs(worst), 1.0))
    return np.asarray(worst + margin * span, dtype=np.float64)


__all__ = ["common_reference", "hypervolume"]
