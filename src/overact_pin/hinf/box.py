"""Input checks of the design problem, the model grids of the (t1, t2) box and the frequencies.

:func:`_pi_setup` is the set-up both syntheses of the PI / PID share (the structured tuner's
:func:`~.synthesis.synthesize_pi` and the Nelder–Mead :func:`~.reference.synthesize_pi_reference`):
the checked inputs and what follows from them, not the algorithm either one is.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, positive, positive_int
from ..exceptions import InfeasibleSpecification, InvalidInput
from ..paper import TEMPLATE_WD
from .structure import ControllerStructure, controller_structure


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


def default_n_f(t2_bounds: ArrayLike, wd: float = TEMPLATE_WD) -> float:
    """Default derivative filter of the PID [rad/s]: a decade above max(wd, t2_hi).

    Example
    -------
    >>> default_n_f((8.0, 12.0), 3.0)
    120.0
    """
    return 10.0 * max(positive(wd, "wd"), _bounds(t2_bounds, "t2_bounds")[1])


def default_frequencies(t2_bounds: ArrayLike, wd: float = TEMPLATE_WD, *,
                        n_f: float | None = None, n_freq: int = 2000) -> FloatArray:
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


def _generator(rng: int | np.random.Generator | None) -> np.random.Generator:
    try:
        return np.random.default_rng(rng)
    except (TypeError, ValueError) as e:
        raise InvalidInput(f"rng = {rng!r}, expected an int seed, a numpy Generator or None",
                           name="rng", value=rng) from e


class PISetup(NamedTuple):
    """The checked inputs of a PI / PID synthesis on the box and what follows from them.

    ``bound`` is 1/c_max (``inf`` for c_max = 0), ``target`` = bound (1 - margin) what the
    optimiser aims at and ``accept`` = bound (1 - margin / 2) what the exact check accepts.
    """

    t1b: tuple[float, float]
    t2b: tuple[float, float]
    c: float
    xi: float
    wd: float
    shape: tuple[int, int]
    vshape: tuple[int, int]
    gmax: float | None
    n_starts: int
    margin: float
    struct: ControllerStructure
    omega: FloatArray
    gen: np.random.Generator
    bound: float
    target: float
    accept: float


def _pi_setup(t1_bounds: ArrayLike, t2_bounds: ArrayLike, c_max: float, *, xi: float,
              wd: float, grid: Sequence[int], validation_grid: Sequence[int],
              gamma_max: float | None, n_starts: int, margin: float, structure: str,
              n_f: float | None, n_freq: int,
              rng: int | np.random.Generator | None) -> PISetup:
    """Check the inputs of ``synthesize_pi`` (and its reference); see its docstring."""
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
    omega = default_frequencies(t2b, wd, n_f=struct.n_f, n_freq=n_freq)
    gen = _generator(rng)
    bound = math.inf if c == 0.0 else 1.0 / c
    if gmax is not None and gmax <= 1.0:
        raise InfeasibleSpecification(
            f"performance requirement gamma_max = {gmax:g} cannot be met by any controller: "
            "||S/S_des||_inf >= 1 since S/S_des -> 1 at high frequency",
            requirement="gamma_max", best=1.0,
        )
    return PISetup(t1b, t2b, c, xi, wd, shape, vshape, gmax, n_starts, margin, struct, omega,
                   gen, bound, bound * (1.0 - margin), bound * (1.0 - margin / 2.0))
