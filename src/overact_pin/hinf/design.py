"""The result of a structured H∞ design (:class:`PIDesign`) and its evaluation on a box."""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._io import load_dataclass, save_dataclass, to_jsonable
from .._validation import FloatArray, as_array, positive
from ..paper import TEMPLATE_WD, TEMPLATE_XI
from .box import (
    _bounds,
    _c_max,
    _grid_shape,
    _model_grid,
    _optional_positive,
    _resolve_structure,
    _vertices,
    default_frequencies,
)
from .exact import _exact, closed_loop_transfers
from .frequency import _Family
from .structure import ControllerStructure, controller_structure

if TYPE_CHECKING:
    from matplotlib.figure import Figure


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
        return closed_loop_transfers(self.controller_structure, self.gains, t1, t2, xi=self.xi,
                                     wd=self.wd)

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
        w = (default_frequencies(self.t2_bounds, self.wd, n_f=self.n_f, n_freq=800)
             if omega is None
             else as_array(omega, "omega", (None,)))
        mods = self.models if models is None else as_array(models, "models", (None, 2))
        fam = _Family(self.controller_structure, mods, self.xi, self.wd, w)
        perf, tc = fam.magnitudes(self.gains[None])
        return w, mods, perf[0], tc[0]

    def plot(self, **kwargs: Any) -> Figure:
        """Draw the paper's Fig 11 (see :func:`overact_pin.plots.plot_hinf_design`)."""
        from ..plots import plot_hinf_design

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
    xi: float = TEMPLATE_XI,
    wd: float = TEMPLATE_WD,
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
    omega = default_frequencies(t2b, wd, n_f=struct.n_f)
    gam, tau, maxre = _exact(struct, g, models, xi, wd, omega)
    verts = _vertices(t1b, t2b)
    poles = []
    for t1, t2 in verts:
        perf, _ = closed_loop_transfers(struct, g, t1, t2, xi=xi, wd=wd)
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


