"""The paper's PI design (§5, spec §6) stated on the general structured tool.

Per axis the outer-loop plant seen by the controller is G = t1 / (s (s + t2)) with the
coupling of the other axis entering at the velocity integrator (spec §5): states (v, y),

    v' = -t2 v + t1 u + w,   y' = v,   z = t1 u - t2 v,

so that the transfer w -> z is (up to sign) T_c = (t1 K + t2 s) / (s (s + t2) + t1 K). The
problem of :func:`overact_pin.hinf.synthesize_pi` is then

- soft: the sensitivity at the output y below the template S_des = s^2/(s^2 + 2 xi wd s + wd^2)
  (value ||S / S_des||_inf = gamma);
- hard: the gain w -> z below 1 / c_max (small gain on the coupling);

on the (t1, t2) grid (vertices included), certified on the denser validation grid.

Example
-------
>>> d = synthesize_pi_structured((10.0, 10.0), (10.0, 10.0), 0.66)
>>> round(d.parameters["K.kp"], 2), round(d.parameters["K.ki"], 2), round(d.soft_value, 3)
(5.1, 6.34, 1.42)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike

from .._validation import as_array
from ..exceptions import InvalidInput
from .blocks import PI
from .models import ModelSet
from .requirements import Requirement, Sensitivity, WeightedGain
from .result import StructuredResult
from .tune import tune_structured


def axis_plant(t1: float, t2: float) -> control.StateSpace:
    """Return the per-axis plant with inputs (u, w) and outputs (y, z) (module docstring).

    Example
    -------
    >>> axis_plant(10.0, 10.0).output_labels
    ['y', 'z']
    """
    A = [[-t2, 0.0], [1.0, 0.0]]
    B = [[t1, 1.0], [0.0, 0.0]]
    C = [[0.0, 1.0], [-t2, 0.0]]
    D = [[0.0, 0.0], [t1, 0.0]]
    return control.ss(A, B, C, D, inputs=["u", "w"], outputs=["y", "z"], name="G")


def _box(x: ArrayLike, name: str) -> tuple[float, float]:
    arr = as_array(x, name, (2,))
    if not 0.0 < arr[0] <= arr[1]:
        raise InvalidInput(f"{name} = {tuple(arr.tolist())}, expected 0 < lo <= hi", name=name,
                           value=tuple(arr.tolist()))
    return float(arr[0]), float(arr[1])


def pi_problem(t1_bounds: ArrayLike, t2_bounds: ArrayLike, c_max: float, *, xi: float = 0.7,
               wd: float = 3.0, grid: Sequence[int] = (3, 3),
               validation_grid: int = 7) -> tuple[list[Any], list[Requirement], dict[str, Any]]:
    """Systems, requirements and keyword arguments of the paper's problem for tune_structured.

    Parameters
    ----------
    t1_bounds, t2_bounds
        (lo, hi) of the box [1/s].
    c_max
        Coupling bound, 0 <= c_max < 1.
    xi, wd
        Template damping [-] and bandwidth [rad/s].
    grid
        Points per side of the optimisation grid (the same on both sides here: ``grid[0]``).
    validation_grid
        Points per side of the certification grid.

    Returns
    -------
    systems, requirements, kwargs
        ``tune_structured(systems, requirements, **kwargs)`` states the problem.

    Example
    -------
    >>> systems, reqs, kw = pi_problem((8.0, 12.0), (8.0, 12.0), 0.66)
    >>> [r.label for r in reqs], kw["inputs"]
    (['S at y', 'coupling'], ['r', 'w'])
    """
    t1b, t2b = _box(t1_bounds, "t1_bounds"), _box(t2_bounds, "t2_bounds")
    c = float(c_max)
    if not (math.isfinite(c) and 0.0 <= c < 1.0):
        raise InvalidInput(f"c_max = {c_max!r}, expected 0 <= c_max < 1", name="c_max",
                           value=c_max)
    plants = ModelSet.grid(axis_plant, {"t1": t1b, "t2": t2b}, points=int(grid[0]),
                           certify_points=int(validation_grid))
    t1c, t2c = math.sqrt(t1b[0] * t1b[1]), math.sqrt(t2b[0] * t2b[1])
    kp = wd * max(wd, t2c) / t1c  # crossover near wd on the mean model (as synthesize_pi)
    ki = kp * min(wd, t2b[0]) / 2.0
    K = PI("K", "e", "u", kp=kp, ki=ki)
    err = control.summing_junction(["r", "-y"], "e", name="err")
    s = control.tf("s")
    reqs: list[Requirement] = [Sensitivity("y", max_gain=s**2 / (s**2 + 2 * xi * wd * s + wd**2))]
    if c > 0.0:
        reqs.append(WeightedGain("w", "z", bound=1.0 / c, hard=True, name="coupling"))
    return [plants, err, K], reqs, {"inputs": ["r", "w"], "points": ["y"]}


def synthesize_pi_structured(t1_bounds: ArrayLike, t2_bounds: ArrayLike, c_max: float, *,
                             xi: float = 0.7, wd: float = 3.0, grid: Sequence[int] = (3, 3),
                             validation_grid: int = 7, rng: int = 0, n_starts: int = 4,
                             workers: int = 1) -> StructuredResult:
    """Solve the paper's problem with :func:`~.tune.tune_structured` (module docstring).

    Parameters are those of :func:`pi_problem` plus ``rng``, ``n_starts`` and ``workers`` of
    :func:`~.tune.tune_structured`. The result's ``parameters["K.kp"]``,
    ``parameters["K.ki"]`` are the gains, ``soft_value`` is gamma and
    ``value("coupling") / c_max`` the worst ||T_c||_inf.

    Example
    -------
    >>> d = synthesize_pi_structured((10.0, 10.0), (10.0, 10.0), 0.8, n_starts=2)
    >>> d.feasible, round(d.value("coupling"), 4)
    (True, 0.9999)
    """
    systems, reqs, kw = pi_problem(t1_bounds, t2_bounds, c_max, xi=xi, wd=wd, grid=grid,
                                   validation_grid=validation_grid)
    return tune_structured(systems, reqs, rng=rng, n_starts=n_starts, workers=workers, **kw)


def gains(result: StructuredResult) -> np.ndarray:
    """(kp, ki) of a result of :func:`synthesize_pi_structured`."""
    return np.array([result.parameters["K.kp"], result.parameters["K.ki"]])


__all__ = ["axis_plant", "gains", "pi_problem", "synthesize_pi_structured"]
