"""The result of an identification: :class:`Identification`, frozen, saved as JSON + NPZ.

Per-direction (t1, t2, c), the nominal values and bounds handed to the H∞ design (spec §6), the
worst-deviation manoeuvre's rates (paper Fig 9), python-control models, and a ``.plot()`` that
delegates to :mod:`overact_pin.plots`.

Example
-------
>>> from overact_pin.identification import Identification
>>> Identification.load("run/identification").c_max  # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import math
import os
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .._io import save_dataclass, to_jsonable
from .._validation import FloatArray, as_array, positive
from ..exceptions import InvalidInput, SolverError
from .model import coupled_model, model_step_response
from .window import validate_window

if TYPE_CHECKING:
    import control
    from matplotlib.figure import Figure

__all__ = ["Identification"]


@dataclasses.dataclass(frozen=True)
class Identification:
    """The identified model of the block "allocator + robot" (paper §4, spec §5).

    Attributes
    ----------
    directions
        ``(N, m)`` commanded unit directions.
    t1, t2
        ``(N,)`` per-direction model parameters [1/s] (paper Fig 8).
    c
        ``(N,)`` per-direction coupling coefficient [-] (signed for m = 2, ≥ 0 for m ≥ 3).
    residual
        ``(N,)`` RMS fit error [m/s]: sqrt of the mean over the window of ‖ẏ_model − ẏ‖².
    residual_rel
        ``(N,)`` ``residual`` divided by the RMS measured speed over the window [-].
    n_fit
        ``(N,)`` number of samples (steps) in each fit window.
    window_end
        ``(N,)`` end time of each fit window [s].
    window
        The window rule used: a fraction ρ of the peak speed, or a span (t_start, t_end) [s].
    deviation_deg
        ``(N,)`` open-loop deviation of each manoeuvre [deg] (spec §3).
    speed
        Step size V of the manoeuvres [m/s].
    ts
        Sampling period [s].
    t1_nominal, t2_nominal
        Nominal parameters [1/s]: means over directions (paper §4).
    t1_bounds, t2_bounds
        ``(lo, hi)`` [1/s]: min and max over directions (paper §4).
    c_max
        ``|c|`` of the worst-deviation manoeuvre [-] (paper §4, Fig 9).
    worst_direction
        Index of the worst-deviation manoeuvre.
    worst_t
        ``(K,)`` start times t_k of the worst manoeuvre's steps [s].
    worst_along, worst_cross
        ``(K,)`` measured along-track and cross-track rates Δy_k/Ts of the worst manoeuvre
        [m/s] (whole manoeuvre, beyond the fit window too).
    allocator
        Name of the identified allocator ("" if unknown).
    allocator_params
        Its parameters as plain data (``{}`` if unknown).

    Notes
    -----
    Built by :func:`identify`; the H∞ design (spec §6) takes ``t1_bounds``, ``t2_bounds`` and
    ``c_max``. Variants (e.g. another nominal) with :func:`dataclasses.replace`.

    Example
    -------
    >>> ident = identify(open_loop_result)  # doctest: +SKIP
    >>> ident.t1_bounds, ident.t2_bounds, ident.c_max  # doctest: +SKIP
    >>> ident.model().dcgain()  # doctest: +SKIP
    """

    directions: np.ndarray
    t1: np.ndarray
    t2: np.ndarray
    c: np.ndarray
    residual: np.ndarray
    residual_rel: np.ndarray
    n_fit: np.ndarray
    window_end: np.ndarray
    window: float | tuple[float, float]
    deviation_deg: np.ndarray
    speed: float
    ts: float
    t1_nominal: float
    t2_nominal: float
    t1_bounds: tuple[float, float]
    t2_bounds: tuple[float, float]
    c_max: float
    worst_direction: int
    worst_t: np.ndarray
    worst_along: np.ndarray
    worst_cross: np.ndarray
    allocator: str = ""
    allocator_params: dict[str, Any] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        d = as_array(self.directions, "directions", (None, None))
        n = d.shape[0]
        if n < 1:
            raise InvalidInput("directions is empty, expected at least one direction",
                               name="directions", value=d.shape)
        object.__setattr__(self, "directions", d)
        for name in ("t1", "t2", "c", "residual", "residual_rel", "window_end",
                     "deviation_deg"):
            object.__setattr__(self, name, as_array(getattr(self, name), name, (n,)))
        for name in ("t1", "t2"):
            arr = getattr(self, name)
            if np.any(arr <= 0):
                raise InvalidInput(f"{name} = {arr!r}, expected every entry > 0",
                                   name=name, value=arr)
        if np.any(np.abs(self.c) >= 1):
            raise InvalidInput(f"c = {self.c!r}, expected every |c| < 1 (spec §5 stability)",
                               name="c", value=self.c)
        n_fit = np.asarray(self.n_fit)
        if n_fit.shape != (n,) or not np.issubdtype(n_fit.dtype, np.integer):
            raise InvalidInput(f"n_fit has shape {n_fit.shape} and dtype {n_fit.dtype}, "
                               f"expected ({n},) integers", name="n_fit", value=n_fit)
        object.__setattr__(self, "n_fit", n_fit.astype(np.int64))
        object.__setattr__(self, "window", validate_window(self.window))
        object.__setattr__(self, "speed", positive(self.speed, "speed"))
        object.__setattr__(self, "ts", positive(self.ts, "ts"))
        for name in ("t1", "t2"):
            nom = positive(getattr(self, f"{name}_nominal"), f"{name}_nominal")
            b = as_array(getattr(self, f"{name}_bounds"), f"{name}_bounds", (2,))
            if not 0 < b[0] <= b[1]:
                lo_hi = (float(b[0]), float(b[1]))
                raise InvalidInput(f"{name}_bounds = {lo_hi}, expected 0 < lo <= hi",
                                   name=f"{name}_bounds", value=lo_hi)
            object.__setattr__(self, f"{name}_nominal", nom)
            object.__setattr__(self, f"{name}_bounds", (float(b[0]), float(b[1])))
        c_max = positive(self.c_max, "c_max", strict=False)
        if c_max >= 1:
            raise InvalidInput(f"c_max = {c_max!r}, expected a value in [0, 1)",
                               name="c_max", value=c_max)
        object.__setattr__(self, "c_max", c_max)
        w = self.worst_direction
        if isinstance(w, bool) or not isinstance(w, (int, np.integer)) or not 0 <= w < n:
            raise InvalidInput(f"worst_direction = {w!r}, expected an index in [0, {n})",
                               name="worst_direction", value=w)
        object.__setattr__(self, "worst_direction", int(w))
        wt = as_array(self.worst_t, "worst_t", (None,))
        object.__setattr__(self, "worst_t", wt)
        for name in ("worst_along", "worst_cross"):
            object.__setattr__(self, name, as_array(getattr(self, name), name, (wt.size,)))
        object.__setattr__(self, "allocator", str(self.allocator))
        object.__setattr__(self, "allocator_params", dict(self.allocator_params))

    # -------------------------------------------------------------- derived values
    @property
    def n_directions(self) -> int:
        """Number of directions N."""
        return int(self.directions.shape[0])

    @property
    def m(self) -> int:
        """Number of outputs."""
        return int(self.directions.shape[1])

    @property
    def static_gain(self) -> float:
        """Nominal DC gain t1/t2 of the model [-] (≈ 1 for an allocator that tracks ẏ_d)."""
        return self.t1_nominal / self.t2_nominal

    @property
    def c_max_all(self) -> float:
        """Maximum ``|c|`` over all directions [-] (≥ :attr:`c_max`)."""
        return float(np.max(np.abs(self.c)))

    @property
    def worst_cross_peak(self) -> float:
        """Peak ``|cross-track rate| / V`` over the whole worst manoeuvre [-] (diagnostic).

        Unlike :attr:`c_max` it includes what happens beyond the fit window (e.g. a singular
        crossing mid-course); for the model's own step response it is below (t1/t2)·``|c|``/2.
        """
        return float(np.max(np.abs(self.worst_cross))) / self.speed

    @property
    def worst_c(self) -> float:
        """Signed c of the worst-deviation manoeuvre [-]."""
        return float(self.c[self.worst_direction])

    # -------------------------------------------------------------- models
    def model(self, t1: float | None = None, t2: float | None = None,
              c: float | None = None) -> control.StateSpace:
        """Return the identified model (m, m) as a python-control ``StateSpace``.

        Defaults: ``t1_nominal``, ``t2_nominal`` and ``c_max`` (see :func:`coupled_model`).

        Example
        -------
        >>> ident.model().dcgain()  # doctest: +SKIP
        """
        return coupled_model(self.t1_nominal if t1 is None else t1,
                             self.t2_nominal if t2 is None else t2,
                             self.c_max if c is None else c, m=self.m)

    def transfer_function(self, t1: float | None = None, t2: float | None = None,
                          c: float | None = None) -> control.TransferFunction:
        """:meth:`model` as a python-control ``TransferFunction`` matrix (m, m)."""
        import control

        try:
            return control.ss2tf(self.model(t1, t2, c))
        except Exception as e:  # noqa: BLE001 - slycot/python-control raise assorted types
            raise SolverError(f"conversion of the identified model to a transfer function "
                              f"failed: {e}") from e

    def worst_response(self, t: ArrayLike, *, nominal: bool = False
                       ) -> tuple[FloatArray, FloatArray]:
        """Simulate the (along, cross) rates [m/s] of the model for the worst manoeuvre on ``t``.

        ``nominal=False``: that direction's own fit (t1_i, t2_i, c_i); ``True``: the nominal
        model with ``c_max`` (signed as c_i), the one handed to the H∞ design.
        """
        i = self.worst_direction
        if nominal:
            c = math.copysign(self.c_max, self.c[i]) if self.m > 1 else 0.0
            return model_step_response(self.t1_nominal, self.t2_nominal, c, speed=self.speed, t=t)
        return model_step_response(self.t1[i], self.t2[i], self.c[i], speed=self.speed, t=t)

    # -------------------------------------------------------------- output
    def summary(self) -> str:
        """Return a few lines of text: nominal, bounds, c_max, residuals."""
        return (
            f"t1 nominal {self.t1_nominal:.4g} 1/s, bounds [{self.t1_bounds[0]:.4g}, "
            f"{self.t1_bounds[1]:.4g}]\n"
            f"t2 nominal {self.t2_nominal:.4g} 1/s, bounds [{self.t2_bounds[0]:.4g}, "
            f"{self.t2_bounds[1]:.4g}]\n"
            f"static gain t1/t2 {self.static_gain:.4g}\n"
            f"c_max {self.c_max:.4g} (worst-deviation direction {self.worst_direction}, "
            f"{self.deviation_deg[self.worst_direction]:.3g} deg); max |c| over directions "
            f"{self.c_max_all:.4g}; worst manoeuvre's peak cross-track rate / V "
            f"{self.worst_cross_peak:.4g}\n"
            f"fit residual RMS max {np.max(self.residual):.3g} m/s, relative max "
            f"{np.max(self.residual_rel):.3g} (window {self.window})"
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain data (JSON-compatible), with the derived ``static_gain`` and ``c_max_all``."""
        out = to_jsonable(self)
        out["static_gain"] = self.static_gain
        out["c_max_all"] = self.c_max_all
        return out

    def save(self, path: str | os.PathLike[str]) -> os.PathLike[str]:
        """Save as ``path.json`` + ``path.npz`` (:mod:`overact_pin._io`); returns the JSON path."""
        return save_dataclass(self, path, kind="Identification")

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Identification:
        """Load what :meth:`save` wrote (raises :class:`~overact_pin.exceptions.CheckpointError`).

        Example
        -------
        >>> Identification.load("run/identification")  # doctest: +SKIP
        """
        from .._io import load_dataclass

        return load_dataclass(path, {"Identification": cls}, kind="Identification")

    def plot(self, kind: str = "params", fig: Figure | None = None) -> Figure:
        """Draw paper Fig 8 or Fig 9 and return the figure.

        ``kind="params"``: t1, t2 (and c) per direction (Fig 8); ``kind="worst"``: the
        worst-deviation manoeuvre, measured vs model (Fig 9).
        """
        from .. import plots

        if kind == "params":
            return plots.plot_identification_params(self, fig=fig)
        if kind == "worst":
            return plots.plot_identification_worst(self, fig=fig)
        from ..exceptions import UnknownName

        raise UnknownName(f"plot kind {kind!r} is not one of 'params', 'worst'",
                          name=kind, valid=["params", "worst"])
