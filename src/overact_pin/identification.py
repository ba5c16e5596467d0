"""Identification of the block "allocator + robot" as the coupled first-order model (paper §4).

Model (spec §5, eq 10 [resolved]): the output rate follows

    ẏ = (1/s) C_c (t1 ẏ_d − t2 ẏ),   C_c = [[1, c], [c, 1]],

i.e. per axis t1/(s + t2) from ẏ_d to ẏ, coupled through c; the 2×2 transfer is

    ẏ(s) = t1 / (s² + 2 t2 s + t2²(1 − c²)) · [[s + t2(1 − c²), c s], [c s, s + t2(1 − c²)]] ẏ_d(s)

with DC gain (t1/t2)·I, stable iff ``|c|`` < 1. Units: t1, t2 [1/s], c dimensionless.

**m outputs** (documented choice): ``C_c = I + c/(m − 1)·(11ᵀ − I)`` (:func:`coupling_matrix`).
It is the spec's matrix for m = 2 and keeps ``‖C_c − I‖₂ = |c|`` for every m, so the small-gain
constraint of the H∞ design (spec §6: ‖T_c‖∞ < 1/c_max, c entering as w2 = c·z2) keeps its
meaning; it is stable for ``|c|`` < 1 (eigenvalues 1 + c and 1 − c/(m − 1)). For m = 1 there is no
coupling (c = 0).

**Per-direction fit.** Manoeuvre i is a step command ẏ_d = V d_i from t = 0 (spec §3). In the
direction-aligned frame (along-track e_a = d_i, cross-track e_c) the spec's 2×2 model holds with
input V e_a. With the modes λ± = t2(1 ± c) of C_c and G = t1/t2 (static gain), the continuous
response from rest is

    along(t) = G V [1 − (e^{−λ+ t} + e^{−λ− t})/2],   cross(t) = G V (e^{−λ− t} − e^{−λ+ t})/2.

The open loop records positions y_k at t_k = k Ts, and the measured rate of step k is
z_k = (y_{k+1} − y_k)/Ts, the **average** of ẏ over [t_k, t_{k+1}] (not a point sample). With
φ(λ) = (1 − e^{−λ Ts})/(λ Ts), (1/Ts)∫_{t_k}^{t_{k+1}} e^{−λ t} dt = φ(λ) e^{−λ t_k}, so the
model of sample k is, in closed form (:func:`averaged_step_response`),

    along_k = G V [1 − (φ(λ+) e^{−λ+ t_k} + φ(λ−) e^{−λ− t_k})/2]
    cross_k = G V (φ(λ−) e^{−λ− t_k} − φ(λ+) e^{−λ+ t_k})/2.

For c = 0, along_k = G V (1 − φ aᵏ) with a = e^{−t2 Ts}: it obeys the zero-order-hold recursion
z_{k+1} = a z_k + G V (1 − a) of the point-sampled response, but starts from
z_0 = G V (1 − φ) > 0 instead of 0, i.e. it leads the point samples by a fraction δ = ln φ / ln a
of a sample (δ → ½ as t2 Ts → 0). Fitting point samples to averaged data would bias t2. The
recursion is used only for the initial guess; (G, t2, c) are then fitted jointly by
:func:`scipy.optimize.least_squares` to both channels with the closed form above (analytic
Jacobian), so with c ≠ 0 the along-track channel is the coupled model's, not t1/(s + t2).
t1 = G t2.

**c** is the coupling the model needs to reproduce the cross-track transient: small-time
expansion gives cross/along → c as t → 0 (both rates start as t1 V t and t1 c V t), and the
cross-track rate decays to 0 (zero DC gain). For m = 2 the cross-track axis is e_a rotated by
+90° and c is signed; for m ≥ 3 the cross-track rate is a vector in the (m − 1)-dimensional
complement of d_i, projected on its principal axis (first right singular vector over the fit
window, oriented so that c ≥ 0); the remaining component is unexplained by the model and counted
in the residual. c_max = ``|c|`` of the worst-deviation manoeuvre (paper §4, Fig 9);
:attr:`Identification.c_max_all` is the maximum over all directions.

**Fit window** (the part of the manoeuvre before the speed collapses near saturation, spec §5):
``window = ρ`` in (0, 1] (default 0.9) fits the samples from t = 0 up to (excluding) the first
sample whose along-track rate is below ρ × its running peak: the step transient and the cruise,
not the deceleration at the workspace boundary (where the stretched arm's Jacobian loses its
radial rank and the speed collapses, a nonlinearity the linear model does not describe). This
rule needs neither the reach nor the saturation radius, so it applies to every robot. A drop of
more than 1 − ρ in mid-course (another singularity) also ends the window; the transient that
determines t1, t2 and c is always inside. ``window = (t_start, t_end)`` [s] fits the samples whose
interval [t_k, t_{k+1}] lies in that span instead.

Example
-------
>>> from types import SimpleNamespace
>>> import numpy as np
>>> from overact_pin.identification import averaged_step_response, identify
>>> ts, V, K = 0.01, 1.0, 100
>>> d = np.array([[1.0, 0.0], [0.0, 1.0]])
>>> a, c = averaged_step_response(9.0, 10.0, 0.3, V, ts, K)          # aligned-frame rates
>>> rates = np.stack([a[:, None] * u + c[:, None] * np.array([-u[1], u[0]]) for u in d])
>>> y = np.concatenate([np.zeros((2, 1, 2)), np.cumsum(rates * ts, axis=1)], axis=1)
>>> res = SimpleNamespace(directions=d, t=ts * np.arange(K + 1), y=y, n_steps=np.array([K, K]),
...                       deviation_deg=np.array([10.0, 12.0]),
...                       suite=SimpleNamespace(speed=V, ts=ts))
>>> ident = identify(res)
>>> print(f"{ident.t1_nominal:.4f} {ident.t2_nominal:.4f} {ident.c_max:.4f}")
9.0000 10.0000 0.3000
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import least_squares

from ._io import save_dataclass, to_jsonable
from ._validation import FloatArray, as_array, positive
from .exceptions import InvalidInput, SolverError

if TYPE_CHECKING:
    import control
    from matplotlib.figure import Figure

#: Default fit window: fraction ρ of the running peak along-track speed below which the
#: manoeuvre's speed is considered collapsed (spec §5: fit "before the speed collapses near
#: saturation"; 0.9 keeps the transient and the cruise, see the module docstring).
DEFAULT_WINDOW = 0.9

#: Fewest samples a fit window may hold (three parameters, two channels).
MIN_FIT_SAMPLES = 5

#: Bounds of the fit: t2·Ts (a time constant from 1e4 samples down to 1/50 of a sample, beyond
#: which the response is indistinguishable from an instantaneous step) and |c| (< 1 for
#: stability, spec §5).
_T2TS_BOUNDS = (1e-4, 50.0)
_C_BOUND = 0.995

#: Attributes `identify` reads from an open-loop result (duck typing).
REQUIRED_FIELDS = ("directions", "t", "y", "n_steps", "deviation_deg", "suite")


# ----------------------------------------------------------------------------- the model
def coupling_matrix(c: float, m: int = 2) -> FloatArray:
    """Return the coupling matrix ``C_c`` (m, m) of the identified model.

    ``C_c = I + c/(m − 1)·(11ᵀ − I)`` (m ≥ 2): the spec's [[1, c], [c, 1]] for m = 2, and
    ``‖C_c − I‖₂ = |c|`` for every m (module docstring). ``[[1]]`` for m = 1.

    Parameters
    ----------
    c
        Coupling coefficient, ``|c|`` < 1 [-].
    m
        Number of outputs.

    Example
    -------
    >>> coupling_matrix(0.3).tolist()
    [[1.0, 0.3], [0.3, 1.0]]
    """
    c = _check_c(c)
    if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 1:
        raise InvalidInput(f"m = {m!r}, expected an integer >= 1", name="m", value=m)
    m = int(m)
    if m == 1:
        return np.ones((1, 1))
    return np.eye(m) + c / (m - 1) * (np.ones((m, m)) - np.eye(m))


def coupled_model(t1: float, t2: float, c: float = 0.0, m: int = 2) -> control.StateSpace:
    """Return the identified model, a ``control.StateSpace`` from ẏ_d (m,) to ẏ (m,) [m/s].

    ẋ = C_c (t1 u − t2 x), y = x (spec §5 eq 10): ``A = −t2 C_c``, ``B = t1 C_c``, ``C = I``,
    ``D = 0``; its transfer matrix for m = 2 is the 2×2 of the module docstring.

    Parameters
    ----------
    t1, t2
        Model parameters [1/s] (> 0).
    c
        Coupling coefficient [-], ``|c|`` < 1.
    m
        Number of outputs.

    Example
    -------
    >>> sys = coupled_model(9.0, 10.0, 0.3)
    >>> np.round(sys.dcgain(), 12).tolist()
    [[0.9, 0.0], [0.0, 0.9]]
    """
    import control

    t1 = positive(t1, "t1")
    t2 = positive(t2, "t2")
    cc = coupling_matrix(c, m)
    k = cc.shape[0]
    return control.ss(
        -t2 * cc, t1 * cc, np.eye(k), np.zeros((k, k)),
        inputs=[f"ydot_d[{i}]" for i in range(k)],
        outputs=[f"ydot[{i}]" for i in range(k)],
        states=[f"x[{i}]" for i in range(k)],
        name="allocator_robot",
    )


def averaged_step_response(
    t1: float, t2: float, c: float, speed: float, ts: float, n: int
) -> tuple[FloatArray, FloatArray]:
    """Interval-averaged step response of the model in the direction-aligned frame.

    Sample k is ``(1/Ts)∫_{kTs}^{(k+1)Ts} ẏ dt`` for the step ẏ_d = V e_a at t = 0: exactly
    what an open loop's ``Δy_k/Ts`` measures (closed form in the module docstring).

    Parameters
    ----------
    t1, t2
        Model parameters [1/s].
    c
        Coupling coefficient [-].
    speed
        Step size V [m/s].
    ts
        Sampling period [s].
    n
        Number of samples.

    Returns
    -------
    along, cross
        ``(n,)`` along-track and cross-track rates [m/s].

    Example
    -------
    >>> a, c = averaged_step_response(9.0, 10.0, 0.0, 1.0, 0.01, 1000)
    >>> round(float(a[-1]), 9), float(np.abs(c).max())
    (0.9, 0.0)
    """
    t1, t2, speed, ts = (positive(v, name) for v, name in
                         ((t1, "t1"), (t2, "t2"), (speed, "speed"), (ts, "ts")))
    c = _check_c(c)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise InvalidInput(f"n = {n!r}, expected an integer >= 0", name="n", value=n)
    tk = ts * np.arange(int(n), dtype=np.float64)
    return _averaged(t1 / t2, t2, c, speed, ts, tk)


def model_step_response(
    t1: float, t2: float, c: float, speed: float, t: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Simulate the continuous response (along, cross) [m/s] of the 2×2 model to V e_a.

    Simulated with :func:`control.forced_response` of :func:`coupled_model` on the grid ``t``
    [s] (increasing, starting at the step time 0).

    Example
    -------
    >>> a, _ = model_step_response(9.0, 10.0, 0.3, 1.0, np.linspace(0.0, 3.0, 301))
    >>> round(float(a[-1]), 6)
    0.9
    """
    import control

    t = as_array(t, "t", (None,))
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise InvalidInput(f"t has {t.size} points, expected at least 2 increasing times",
                           name="t", value=t)
    sys = coupled_model(t1, t2, c, 2)
    u = np.zeros((2, t.size))
    u[0] = positive(speed, "speed")
    try:
        resp = control.forced_response(sys, T=t, U=u)
    except Exception as e:  # noqa: BLE001 - python-control raises assorted types
        raise SolverError(f"forced_response of the identified model failed: {e}") from e
    y = np.asarray(resp.outputs)
    return y[0], y[1]


# ----------------------------------------------------------------------------- the result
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
                             self.c_max if c is None else c, self.m)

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
            return model_step_response(self.t1_nominal, self.t2_nominal, c, self.speed, t)
        return model_step_response(self.t1[i], self.t2[i], self.c[i], self.speed, t)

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
        from ._io import load_dataclass

        return load_dataclass(path, {"Identification": cls}, kind="Identification")

    def plot(self, kind: str = "params", fig: Figure | None = None) -> Figure:
        """Draw paper Fig 8 or Fig 9 and return the figure.

        ``kind="params"``: t1, t2 (and c) per direction (Fig 8); ``kind="worst"``: the
        worst-deviation manoeuvre, measured vs model (Fig 9).
        """
        from . import plots

        if kind == "params":
            return plots.plot_identification_params(self, fig=fig)
        if kind == "worst":
            return plots.plot_identification_worst(self, fig=fig)
        from .exceptions import UnknownName

        raise UnknownName(f"plot kind {kind!r} is not one of 'params', 'worst'",
                          name=kind, valid=["params", "worst"])


# ----------------------------------------------------------------------------- identify
def validate_window(window: Any) -> float | tuple[float, float]:
    """Check a fit window: a fraction in (0, 1] or a time span (t_start, t_end) [s].

    Example
    -------
    >>> validate_window(0.9), validate_window([0.0, 0.5])
    (0.9, (0.0, 0.5))
    """
    if isinstance(window, bool):
        raise InvalidInput(f"window = {window!r}, expected a fraction in (0, 1] or a time span "
                           "(t_start, t_end) [s]", name="window", value=window)
    if isinstance(window, (int, float, np.integer, np.floating)):
        rho = float(window)
        if not (np.isfinite(rho) and 0.0 < rho <= 1.0):
            raise InvalidInput(f"window = {window!r}, expected a fraction of the peak speed in "
                               "(0, 1]", name="window", value=window)
        return rho
    if isinstance(window, Sequence) and not isinstance(window, str) and len(window) == 2:
        span = as_array(window, "window", (2,))
        if not (span[0] >= 0.0 and span[1] > span[0]):
            raise InvalidInput(f"window = {tuple(window)!r}, expected a time span "
                               "0 <= t_start < t_end [s]", name="window", value=window)
        return (float(span[0]), float(span[1]))
    raise InvalidInput(f"window = {window!r}, expected a fraction in (0, 1] or a time span "
                       "(t_start, t_end) [s]", name="window", value=window)


def identify(open_loop_result: Any, window: float | tuple[float, float] = DEFAULT_WINDOW
             ) -> Identification:
    """Identify (t1, t2, c) per direction from an open-loop evaluation (paper §4, spec §5).

    Parameters
    ----------
    open_loop_result
        Any object with ``directions`` (N, m) unit vectors, ``t`` (K+1,) [s], ``y`` (N, K+1, m)
        [m] (NaN beyond each manoeuvre's end), ``n_steps`` (N,), ``deviation_deg`` (N,) and
        ``suite`` with ``speed`` V [m/s] and ``ts`` [s] (an
        :class:`~overact_pin.open_loop.OpenLoopResult`). Optional: ``allocator`` (name) and
        ``params``. The rates are derived from ``y``: Δy_k/(t_{k+1} − t_k), the interval
        averages of ẏ over [t_k, t_{k+1}] (``OpenLoopResult.ydot[:, k + 1]``).
    window
        Fit window (module docstring): a fraction ρ in (0, 1] of the running peak along-track
        speed (default 0.9), or a span (t_start, t_end) [s].

    Returns
    -------
    Identification

    Raises
    ------
    InvalidInput
        Missing attributes, inconsistent shapes, a bad window, or a manoeuvre with fewer than
        ``MIN_FIT_SAMPLES`` steps in its window.
    SolverError
        The least-squares solver failed.

    Example
    -------
    See the module docstring for a synthetic example; on the planar arm::

        from overact_pin import Robot
        from overact_pin.allocators import make_allocator
        from overact_pin.maneuvers import ManeuverSuite
        from overact_pin.open_loop import evaluate_open_loop

        robot = Robot.planar_3r()
        res = evaluate_open_loop(robot, make_allocator("ekf", robot), ManeuverSuite())
        print(identify(res).summary())
    """
    window = validate_window(window)
    data = _read_result(open_loop_result)
    d, t, y, n_steps = data["directions"], data["t"], data["y"], data["n_steps"]
    speed, ts = data["speed"], data["ts"]
    n_dir, m = d.shape
    fits = []
    worst = data["worst"]
    worst_series: tuple[FloatArray, FloatArray, FloatArray] | None = None
    for i in range(n_dir):
        k_valid = int(n_steps[i])
        yi = y[i, : k_valid + 1]
        ti = t[: k_valid + 1]
        bad = ~np.all(np.isfinite(yi), axis=1)
        if bad.any():  # a non-finite position ends the usable part
            k_valid = int(np.argmax(bad)) - 1
            yi, ti = yi[: k_valid + 1], ti[: k_valid + 1]
        if k_valid < 1:
            raise InvalidInput(
                f"manoeuvre {i} (direction {np.round(d[i], 4).tolist()}) has {max(k_valid, 0)} "
                f"valid steps, expected at least {MIN_FIT_SAMPLES}",
                name="n_steps", value=int(n_steps[i]),
            )
        rates = np.diff(yi, axis=0) / np.diff(ti)[:, None]  # (K, m) interval averages
        tk = ti[:-1] - t[0]  # start of each interval, from the step at t[0]
        along = rates @ d[i]
        basis = _cross_basis(d[i])  # (m, m-1)
        cross_all = rates @ basis  # (K, m-1)
        sel = _window_mask(window, along, tk, ts)
        n_fit = int(sel.sum())
        if n_fit < MIN_FIT_SAMPLES:
            raise InvalidInput(
                f"manoeuvre {i} (direction {np.round(d[i], 4).tolist()}) has {n_fit} steps in "
                f"the fit window {window!r} ({k_valid} valid steps), expected at least "
                f"{MIN_FIT_SAMPLES}",
                name="window", value=window,
            )
        if not np.max(along[sel]) > 1e-9 * speed:
            raise InvalidInput(
                f"manoeuvre {i} (direction {np.round(d[i], 4).tolist()}) does not move along "
                f"its direction (peak along-track rate {np.max(along[sel]):.3g} m/s): a stuck "
                "manoeuvre cannot be identified",
                name="open_loop_result", value=i,
            )
        cross, ortho = _principal_cross(cross_all, sel)
        g, t2, c, rms, rel = _fit_one(along[sel], cross[sel] if cross is not None else None,
                                      ortho[sel] if ortho is not None else None,
                                      tk[sel], speed, ts)
        if m > 2 and c < 0 and cross is not None:  # the principal axis' sign is free: c >= 0
            c, cross = -c, -cross
        fits.append((g * t2, t2, c, rms, rel, n_fit, float(tk[sel][-1] + ts)))
        if i == worst:
            worst_series = (tk, along, cross if cross is not None else np.zeros_like(along))
    t1s, t2s, cs, rmss, rels, nfits, ends = (np.array(v) for v in zip(*fits, strict=True))
    if worst_series is None:  # pragma: no cover - worst is an index of the loop above
        raise InvalidInput(f"worst direction {worst} is out of range", name="deviation_deg")
    return Identification(
        directions=d, t1=t1s, t2=t2s, c=cs, residual=rmss, residual_rel=rels,
        n_fit=nfits.astype(np.int64), window_end=ends, window=window,
        deviation_deg=data["deviation_deg"], speed=speed, ts=ts,
        t1_nominal=float(np.mean(t1s)), t2_nominal=float(np.mean(t2s)),
        t1_bounds=(float(t1s.min()), float(t1s.max())),
        t2_bounds=(float(t2s.min()), float(t2s.max())),
        c_max=float(abs(cs[worst])), worst_direction=worst,
        worst_t=worst_series[0], worst_along=worst_series[1], worst_cross=worst_series[2],
        allocator=data["allocator"], allocator_params=data["allocator_params"],
    )


# ----------------------------------------------------------------------------- internals
def _check_c(c: Any) -> float:
    try:
        val = float(c)
    except (TypeError, ValueError) as e:
        raise InvalidInput(f"c = {c!r} is not a number", name="c", value=c) from e
    if not (np.isfinite(val) and abs(val) < 1.0):
        raise InvalidInput(f"c = {c!r}, expected |c| < 1 (spec §5: stable iff |c| < 1)",
                           name="c", value=c)
    return val


def _read_result(res: Any) -> dict[str, Any]:
    """Pull and check the fields `identify` needs from a duck-typed open-loop result."""
    missing = [f for f in REQUIRED_FIELDS if not hasattr(res, f)]
    suite = getattr(res, "suite", None)
    missing += [f"suite.{f}" for f in ("speed", "ts") if suite is not None
                and not hasattr(suite, f)]
    if missing:
        raise InvalidInput(
            f"open_loop_result ({type(res).__name__}) has no attribute(s) {', '.join(missing)}; "
            f"expected an OpenLoopResult with {', '.join(REQUIRED_FIELDS)} (suite.speed, "
            "suite.ts)", name="open_loop_result", value=missing,
        )
    d = as_array(res.directions, "directions", (None, None))
    n_dir, m = d.shape
    if n_dir < 1 or m < 1:
        raise InvalidInput(f"directions has shape {d.shape}, expected (N >= 1, m >= 1)",
                           name="directions", value=d.shape)
    norms = np.linalg.norm(d, axis=1)
    if not np.allclose(norms, 1.0, atol=1e-9):
        i = int(np.argmax(np.abs(norms - 1.0)))
        raise InvalidInput(f"directions[{i}] has norm {norms[i]!r}, expected unit vectors",
                           name="directions", value=d[i])
    t = as_array(res.t, "t", (None,))
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise InvalidInput(f"t has {t.size} samples, expected at least 2 increasing times [s]",
                           name="t", value=t)
    y = as_array(res.y, "y", (n_dir, t.size, m), finite=False)
    n_steps = np.asarray(res.n_steps)
    if n_steps.shape != (n_dir,) or not np.all(np.isfinite(n_steps)):
        raise InvalidInput(f"n_steps has shape {n_steps.shape}, expected ({n_dir},) finite",
                           name="n_steps", value=n_steps)
    n_steps = np.clip(n_steps.astype(np.int64), 0, t.size - 1)
    if not np.any(n_steps > 0):
        raise InvalidInput("the open-loop result has zero valid steps in every manoeuvre "
                           "(n_steps are all 0), nothing to identify",
                           name="n_steps", value=n_steps)
    dev = as_array(res.deviation_deg, "deviation_deg", (n_dir,), finite=False)
    if not np.any(np.isfinite(dev)):
        raise InvalidInput("deviation_deg has no finite value, cannot pick the worst manoeuvre",
                           name="deviation_deg", value=dev)
    speed = positive(res.suite.speed, "suite.speed")
    ts = positive(res.suite.ts, "suite.ts")
    if not np.allclose(np.diff(t), ts, rtol=1e-6, atol=1e-12):
        raise InvalidInput(f"t is not sampled every suite.ts = {ts} s (steps "
                           f"{np.diff(t)[:3].tolist()}...)", name="t", value=t)
    alloc = getattr(res, "allocator", "")
    params: Any = getattr(res, "params", None)
    if params is None:
        params = getattr(res, "allocator_params", None)
    if hasattr(params, "to_dict"):
        params = params.to_dict()
    return {
        "directions": d, "t": t, "y": y, "n_steps": n_steps, "deviation_deg": dev,
        "speed": speed, "ts": ts, "worst": int(np.nanargmax(dev)),
        "allocator": alloc if isinstance(alloc, str) else getattr(alloc, "name", str(alloc)),
        "allocator_params": to_jsonable(params) if isinstance(params, dict) else {},
    }


def _cross_basis(d: FloatArray) -> FloatArray:
    """Orthonormal basis (m, m−1) of the complement of d; for m = 2 the +90° rotation of d."""
    m = d.size
    if m == 1:
        return np.zeros((1, 0))
    if m == 2:
        return np.array([[-d[1]], [d[0]]])
    u, _, _ = np.linalg.svd(d[:, None], full_matrices=True)
    return u[:, 1:]


def _principal_cross(cross_all: FloatArray, sel: np.ndarray
                     ) -> tuple[FloatArray | None, FloatArray | None]:
    """Cross-track rate on one axis (K,) and the rest (K, m−2) (m ≥ 3: principal axis)."""
    k = cross_all.shape[1]
    if k == 0:
        return None, None
    if k == 1:
        return cross_all[:, 0], None
    _, _, vt = np.linalg.svd(cross_all[sel], full_matrices=True)
    axis, rest = vt[0], vt[1:]
    return cross_all @ axis, cross_all @ rest.T


def _window_mask(window: float | tuple[float, float], along: FloatArray, tk: FloatArray,
                 ts: float) -> np.ndarray:
    """Boolean (K,) mask of the samples in the fit window."""
    if isinstance(window, tuple):
        eps = 1e-9 * ts
        return (tk >= window[0] - eps) & (tk + ts <= window[1] + eps)
    peak = np.maximum.accumulate(along)
    drop = np.flatnonzero((along[1:] < window * peak[:-1]) & (peak[:-1] > 0))
    end = int(drop[0]) + 1 if drop.size else along.size
    mask = np.zeros(along.size, dtype=bool)
    mask[:end] = True
    return mask


def _phi(lam: float, ts: float) -> float:
    """φ(λ) = (1 − e^{−λ Ts})/(λ Ts), the interval average of e^{−λ t} relative to its start."""
    x = lam * ts
    return -math.expm1(-x) / x


def _averaged(g: float, t2: float, c: float, speed: float, ts: float, tk: FloatArray
              ) -> tuple[FloatArray, FloatArray]:
    """Closed-form interval averages (along, cross) (K,) for G = g at the times ``tk``."""
    lp, lm = t2 * (1.0 + c), t2 * (1.0 - c)
    Ep = _phi(lp, ts) * np.exp(-lp * tk)
    Em = _phi(lm, ts) * np.exp(-lm * tk)
    gv = g * speed
    return gv * (1.0 - 0.5 * (Ep + Em)), 0.5 * gv * (Em - Ep)


def _averaged_jac(g: float, t2: float, c: float, speed: float, ts: float, tk: FloatArray
                  ) -> FloatArray:
    """Jacobian (2, K, 3) of :func:`_averaged` with respect to (G, t2, c)."""
    lp, lm = t2 * (1.0 + c), t2 * (1.0 - c)
    php, phm = _phi(lp, ts), _phi(lm, ts)
    ep, em = np.exp(-lp * tk), np.exp(-lm * tk)
    Ep, Em = php * ep, phm * em
    gv = g * speed
    # dE/dλ = e^{−λ t}(φ'(λ) − t φ(λ)), φ'(λ) = (e^{−λ Ts} − φ(λ))/λ
    dEp = ep * ((np.exp(-lp * ts) - php) / lp - tk * php)
    dEm = em * ((np.exp(-lm * ts) - phm) / lm - tk * phm)
    J = np.empty((2, tk.size, 3))
    J[0, :, 0] = speed * (1.0 - 0.5 * (Ep + Em))
    J[0, :, 1] = -0.5 * gv * (dEp * (1.0 + c) + dEm * (1.0 - c))
    J[0, :, 2] = -0.5 * gv * t2 * (dEp - dEm)
    J[1, :, 0] = 0.5 * speed * (Em - Ep)
    J[1, :, 1] = 0.5 * gv * (dEm * (1.0 - c) - dEp * (1.0 + c))
    J[1, :, 2] = -0.5 * gv * t2 * (dEm + dEp)
    return J


def _initial_guess(along: FloatArray, tk: FloatArray, speed: float, ts: float
                   ) -> tuple[float, float]:
    """(G, t2) from the first-order recursion z_{k+1} = a z_k + b on the along-track samples."""
    lo, hi = _T2TS_BOUNDS
    contiguous = np.allclose(np.diff(tk), ts, rtol=1e-6)
    if contiguous and along.size >= 3:
        A = np.stack([along[:-1], np.ones(along.size - 1)], axis=1)
        (a, b), *_ = np.linalg.lstsq(A, along[1:], rcond=None)
        if math.exp(-hi) < a < math.exp(-lo) and b > 0:
            return float(b / (1.0 - a) / speed), float(-math.log(a) / ts)
    g = max(float(np.max(along)) / speed, 1e-6)
    t2 = min(max(3.0 / max(tk[-1] + ts, ts), lo / ts), hi / ts)
    return g, t2


def _fit_one(along: FloatArray, cross: FloatArray | None, ortho: FloatArray | None,
             tk: FloatArray, speed: float, ts: float
             ) -> tuple[float, float, float, float, float]:
    """Least-squares (G, t2, c) on one manoeuvre; returns G, t2, c, RMS [m/s], relative RMS."""
    g0, t20 = _initial_guess(along, tk, speed, ts)
    lo, hi = _T2TS_BOUNDS
    t20 = min(max(t20, lo / ts * 1.0001), hi / ts * 0.9999)
    fit_c = cross is not None

    if cross is not None:
        xc: FloatArray = cross
        # linearisation about c = 0 for the start: cross ≈ c · ∂cross/∂c|_{c=0}
        dc = _averaged_jac(g0, t20, 0.0, speed, ts, tk)[1, :, 2]
        den = float(dc @ dc)
        c0 = float(np.clip(xc @ dc / den, -0.9, 0.9)) if den > 0 else 0.0

        def fun(p: FloatArray) -> FloatArray:
            a, x = _averaged(p[0], p[1], p[2], speed, ts, tk)
            return np.concatenate([a - along, x - xc])

        def jac(p: FloatArray) -> FloatArray:
            return _averaged_jac(p[0], p[1], p[2], speed, ts, tk).reshape(2 * tk.size, 3)

        x0 = np.array([g0, t20, c0])
        bounds = ([1e-9, lo / ts, -_C_BOUND], [np.inf, hi / ts, _C_BOUND])
    else:
        def fun(p: FloatArray) -> FloatArray:
            return _averaged(p[0], p[1], 0.0, speed, ts, tk)[0] - along

        def jac(p: FloatArray) -> FloatArray:
            return _averaged_jac(p[0], p[1], 0.0, speed, ts, tk)[0, :, :2]

        x0 = np.array([g0, t20])
        bounds = ([1e-9, lo / ts], [np.inf, hi / ts])
    try:
        sol = least_squares(fun, x0, jac=jac, bounds=bounds, method="trf", x_scale="jac",
                            ftol=1e-14, xtol=1e-14, gtol=1e-14, max_nfev=2000)
    except (ValueError, np.linalg.LinAlgError) as e:
        raise SolverError(f"least-squares identification failed: {e}") from e
    if not np.all(np.isfinite(sol.x)):
        raise SolverError(f"least-squares identification diverged: {sol.message}")
    g, t2 = float(sol.x[0]), float(sol.x[1])
    c = float(sol.x[2]) if fit_c else 0.0
    r2 = float(sol.fun @ sol.fun)
    meas2 = float(along @ along)
    if cross is not None:
        meas2 += float(cross @ cross)
    if ortho is not None and ortho.size:
        r2 += float(np.sum(ortho * ortho))  # the model predicts 0 there
        meas2 += float(np.sum(ortho * ortho))
    n = tk.size
    rms = math.sqrt(r2 / n)
    rel = rms / math.sqrt(meas2 / n) if meas2 > 0 else math.inf
    return g, t2, c, rms, rel
