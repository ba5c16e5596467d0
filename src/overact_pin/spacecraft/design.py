"""The attitude PD designed with the structured H∞ tuner over the identified cluster and J.

Plant (per body axis i, linearised: small attitude error, 2e ≈ θ, gyroscopic term ω × h
compensated by the loop of :mod:`.slew`): the identified block "steering + gimbal loops"
(:mod:`.identify`, the coupled first-order model ẋ = C_c (t1 u − t2 x), m = 3) delivers the
torque x from the demand u = τ_d, and J_i θ̈ = x. Splitting C_c = I + (C_c − I) as the paper
does (spec §5–6), the other axes enter axis i as w = (C_c − I) z with z = t1 u − t2 x and
‖C_c − I‖₂ = c, so the small-gain condition is ‖T_{w→z}‖∞ < 1/c_max.

**One design for the three axes.** With J_i = ρ J̄_i (J̄_i the nominal total inertia, ρ the
relative inertia uncertainty) and the gains written k_p,i = J̄_i k̂_p, k_d,i = J̄_i k̂_d, every
axis is the same normalised loop (x/J̄_i, u/J̄_i): states (x, ω, θ),

    x' = −t2 x + t1 u + w,   ω' = x / ρ,   θ' = ω,   outputs y = θ, n = −ω, z = t1 u − t2 x,

and T_{w→z} is the same for the three axes (block diagonal), so its H∞ norm is the axis'.
The controller is the Gain block u = k̂_p (r − y) + k̂_d n (a PD on the attitude and the rate).

Requirements (:mod:`overact_pin.structured.requirements`):

- soft: the sensitivity at y below the template S_des(s) = s (s + 2ζω_d)/(s² + 2ζω_d s + ω_d²)
  (the sensitivity of the ideal PD loop with bandwidth ω_d and damping ζ on a rigid body; the
  paper's s²/(...) template is for its type-2 PI loop and a PD loop is type 1);
- hard: the coupling ‖T_{w→z}‖∞ ≤ 1/c_max (paper §5);
- hard: disk margins at the plant input u of :data:`GAIN_MARGIN_DB` / :data:`PHASE_MARGIN_DEG`;

on the grid of (t1, t2) over the identified box and ρ over the inertia range (vertices),
certified on a denser grid by the tuner.

Measured (default spacecraft, SR-dither box t1 ∈ [99.94, 100.05], t2 ∈ [99.72, 100.12] 1/s,
c_max = 0.0076, ρ ∈ [0.8, 1.2], ω_d = 0.4 rad/s, ζ = 0.9): k̂_p = 0.1845 1/s², k̂_d =
0.8393 1/s (the nominal ideal PD is 0.16, 0.72), γ = 1.012, coupling 0.0076, margins value
0.625; the 30° and the singular slews settle to 0.1° in 17.33 s and 18.78 s with the SR dither
(the default PD of :mod:`.attitude`: 14.20 s and 15.91 s, but γ up to its own value on the
inertia range). The identified lag is so fast against ω_d that the inertia range drives the
design; the coupling constraint is far from active.

Example
-------
>>> d = design_attitude_pd((100.0, 100.0), (100.0, 100.0), 0.01, np.diag([10.0, 11.0, 9.0]),
...                        n_starts=1)
>>> d.feasible, round(d.gamma, 2) < 1.3
(True, True)
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import control
import numpy as np
from numpy.typing import ArrayLike

from .._io import atomic_write_json, read_json, to_jsonable
from .._validation import FloatArray, as_array, positive
from ..exceptions import CheckpointError, InvalidInput
from ..identification import Identification
from ..structured import (
    Gain,
    Margins,
    ModelSet,
    Sensitivity,
    StructuredResult,
    WeightedGain,
    tune_structured,
)
from .attitude import DEFAULT_OMEGA_N, DEFAULT_ZETA, AttitudePD

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Relative inertia uncertainty ρ = J / J̄ of the design (±20 %: a spacecraft's inertia is known
#: to a few percent from CAD, propellant and deployables move it further; chosen).
DEFAULT_INERTIA_RANGE = (0.8, 1.2)
#: Hard disk margins at the plant input (the classical 6 dB / 45°).
GAIN_MARGIN_DB = 6.0
PHASE_MARGIN_DEG = 45.0


def axis_plant(t1: float, t2: float, rho: float) -> control.StateSpace:
    """Return the normalised axis plant (module docstring): inputs (u, w), outputs (y, n, z).

    Example
    -------
    >>> axis_plant(100.0, 100.0, 1.0).output_labels
    ['y', 'n', 'z']
    """
    A = [[-t2, 0.0, 0.0], [1.0 / rho, 0.0, 0.0], [0.0, 1.0, 0.0]]
    B = [[t1, 1.0], [0.0, 0.0], [0.0, 0.0]]
    C = [[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [-t2, 0.0, 0.0]]
    D = [[0.0, 0.0], [0.0, 0.0], [t1, 0.0]]
    return control.ss(A, B, C, D, inputs=["u", "w"], outputs=["y", "n", "z"], name="G")


def sensitivity_template(omega_d: float, zeta: float) -> control.TransferFunction:
    """S_des(s) = s (s + 2ζω_d)/(s² + 2ζω_d s + ω_d²) (module docstring)."""
    s = control.tf("s")
    a = 2.0 * zeta * omega_d
    return s * (s + a) / (s**2 + a * s + omega_d**2)


@dataclasses.dataclass(frozen=True)
class AttitudeDesign:
    """The designed attitude PD and its certified values.

    Attributes
    ----------
    controller
        The :class:`~.attitude.AttitudePD` for the nominal inertia (k_p,i = J̄_i k̂_p, ...).
    kp_hat, kd_hat
        Normalised gains k̂_p [1/s²], k̂_d [1/s].
    t1_bounds, t2_bounds, c_max
        The identified box [1/s] and coupling bound it was designed over.
    inertia_range
        (lo, hi) of ρ = J/J̄.
    inertia
        (3,) nominal J̄_i [kg·m²].
    omega_d, zeta
        Template bandwidth [rad/s] and damping.
    gamma
        Worst ‖S/S_des‖∞ on the certification grid (soft; 1 = the ideal PD's sensitivity).
    coupling
        Worst c_max ‖T_{w→z}‖∞ (hard: ≤ 1).
    margins
        Worst normalised disk-margin value (hard: ≤ 1).
    feasible
        Every certified closed loop stable and every hard value ≤ 1.
    result
        The tuner's :class:`~overact_pin.structured.result.StructuredResult`.
    """

    controller: AttitudePD
    kp_hat: float
    kd_hat: float
    t1_bounds: tuple[float, float]
    t2_bounds: tuple[float, float]
    c_max: float
    inertia_range: tuple[float, float]
    inertia: tuple[float, float, float]
    omega_d: float
    zeta: float
    gamma: float
    coupling: float
    margins: float
    feasible: bool
    result: StructuredResult = dataclasses.field(repr=False, compare=False)

    def describe(self) -> str:
        """One line: gains, γ, coupling and margins."""
        (a, b), (c, d), (e, f) = self.t1_bounds, self.t2_bounds, self.inertia_range
        return (f"PD k̂p = {self.kp_hat:.4g} 1/s², k̂d = {self.kd_hat:.4g} 1/s over t1 in "
                f"[{a:.5g}, {b:.5g}], t2 in [{c:.5g}, {d:.5g}] 1/s, c_max = {self.c_max:.3g}, "
                f"J/J̄ in [{e:.3g}, {f:.3g}]: γ = {self.gamma:.4f}, coupling "
                f"{self.coupling:.3g}, margins {self.margins:.3g}")

    def responses(self, omega: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``|S(jω)|`` and ``|T_w→z(jω)|`` at the box's vertices (t1, t2, ρ), from the gains alone.

        With P(s) = ρ s² (s + t2) and the axis plant of :func:`axis_plant`: the sensitivity
        at y with the loop opened at y only (the rate feedback k̂_d stays closed, as in the
        tuner's requirement) S = (P + k̂_d t1 s)/(P + k̂_d t1 s + k̂_p t1), and T_{w→z} =
        −(t1 C + t2 ρ s²)/(ρ s³ + t2 ρ s² + t1 C) with C = k̂_p + k̂_d s (independent of
        the tuner: also for a loaded design).

        Returns
        -------
        (S, T)
            Each (8, W): one row per vertex, ``omega`` [rad/s] of length W.
        """
        w = np.asarray(omega, dtype=float)
        s = 1j * w
        C = self.kp_hat + self.kd_hat * s
        S, T = [], []
        for t1 in self.t1_bounds:
            for t2 in self.t2_bounds:
                for rho in self.inertia_range:
                    P = rho * s**2 * (s + t2)
                    inner = P + self.kd_hat * t1 * s
                    S.append(np.abs(inner / (inner + self.kp_hat * t1)))
                    T.append(np.abs((t1 * C + t2 * rho * s**2)
                                    / (rho * s**3 + t2 * rho * s**2 + t1 * C)))
        return np.array(S), np.array(T)

    def plot(self, fig: Figure | None = None) -> Figure:
        """Draw ``|S|`` against the template S_des and ``|T_w→z|`` against 1/c_max (Fig 11)."""
        from .plotting import plot_attitude_design

        return plot_attitude_design(self, fig=fig)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Save as ``path.json`` and the tuner's result as ``path_tuner.json/.npz`` (atomic).

        Returns the JSON path. Example: ``design.save(folder / "design")``.
        """
        base = Path(path)
        if base.suffix in (".json", ".npz"):
            base = base.with_suffix("")
        self.result.save(base.with_name(base.name + "_tuner"))
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                  if f.name != "result"}
        return atomic_write_json(base.with_suffix(".json"),
                                 {"format": 1, "kind": "AttitudeDesign",
                                  "fields": to_jsonable(fields)})

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> AttitudeDesign:
        """Load what :meth:`save` wrote.

        Raises
        ------
        CheckpointError
            The files are missing, corrupted or hold another kind of result.
        """
        base = Path(path)
        if base.suffix in (".json", ".npz"):
            base = base.with_suffix("")
        meta = read_json(base.with_suffix(".json"), what="saved attitude design")
        if meta.get("kind") != "AttitudeDesign" or meta.get("format") != 1:
            raise CheckpointError(f"saved result {str(base)!r}.json is a {meta.get('kind')!r}, "
                                  "expected an 'AttitudeDesign' of format 1", path=base)
        result = StructuredResult.load(base.with_name(base.name + "_tuner"))
        try:
            f = meta["fields"]
            ctrl = f["controller"]

            def pair(key: str) -> tuple[float, float]:
                lo, hi = (float(x) for x in f[key])
                return lo, hi

            j1, j2, j3 = (float(x) for x in f["inertia"])
            return cls(controller=AttitudePD(kp=tuple(ctrl["kp"]), kd=tuple(ctrl["kd"]),
                                             ki=tuple(ctrl["ki"])),
                       kp_hat=float(f["kp_hat"]), kd_hat=float(f["kd_hat"]),
                       t1_bounds=pair("t1_bounds"), t2_bounds=pair("t2_bounds"),
                       c_max=float(f["c_max"]), inertia_range=pair("inertia_range"),
                       inertia=(j1, j2, j3), omega_d=float(f["omega_d"]),
                       zeta=float(f["zeta"]), gamma=float(f["gamma"]),
                       coupling=float(f["coupling"]), margins=float(f["margins"]),
                       feasible=bool(f["feasible"]), result=result)
        except (KeyError, TypeError, ValueError) as e:
            raise CheckpointError(f"saved attitude design {str(base)!r} is corrupted: "
                                  f"{type(e).__name__}: {e}", path=base) from e


def _box(x: ArrayLike, name: str) -> tuple[float, float]:
    arr = as_array(x, name, (2,))
    if not 0.0 < arr[0] <= arr[1]:
        raise InvalidInput(f"{name} = {tuple(arr.tolist())}, expected 0 < lo <= hi",
                           name=name, value=tuple(arr.tolist()))
    return float(arr[0]), float(arr[1])


def design_attitude_pd(t1_bounds: ArrayLike, t2_bounds: ArrayLike, c_max: float,
                       inertia: ArrayLike, *,
                       inertia_range: ArrayLike = DEFAULT_INERTIA_RANGE,
                       omega_d: float = DEFAULT_OMEGA_N, zeta: float = DEFAULT_ZETA,
                       points: int = 2, certify_points: int = 3, n_starts: int = 3,
                       rng: int = 0) -> AttitudeDesign:
    """Tune the attitude PD with :func:`~overact_pin.structured.tune_structured` (module doc).

    Parameters
    ----------
    t1_bounds, t2_bounds
        (lo, hi) of the identified model [1/s] (:func:`.identify.identify_steering`).
    c_max
        Coupling bound, 0 ≤ c_max < 1.
    inertia
        Nominal total inertia (3, 3) [kg·m²] (its diagonal J̄ is used; e.g.
        :meth:`~.model.Spacecraft.total_inertia`).
    inertia_range
        (lo, hi) of ρ = J/J̄.
    omega_d, zeta
        Template bandwidth [rad/s] and damping (default: those of
        :meth:`~.attitude.AttitudePD.from_bandwidth`).
    points, certify_points
        Grid points per axis (t1, t2, ρ) of the optimisation and of the certification.
    n_starts, rng
        Starts and seed of the tuner.

    Returns
    -------
    AttitudeDesign

    Raises
    ------
    InvalidInput
        A box not ordered or not positive, ``c_max`` outside [0, 1), an inertia not (3, 3).
    """
    t1b, t2b = _box(t1_bounds, "t1_bounds"), _box(t2_bounds, "t2_bounds")
    rhob = _box(inertia_range, "inertia_range")
    c = float(c_max)
    if not (math.isfinite(c) and 0.0 <= c < 1.0):
        raise InvalidInput(f"c_max = {c_max!r}, expected 0 <= c_max < 1", name="c_max",
                           value=c_max)
    J = np.diag(as_array(inertia, "inertia", (3, 3)))
    wd, z = positive(omega_d, "omega_d"), positive(zeta, "zeta")
    plants = ModelSet.grid(axis_plant, {"t1": t1b, "t2": t2b, "rho": rhob}, points=points,
                           certify_points=certify_points)
    err = control.summing_junction(["r", "-y"], "e", name="err")
    K = Gain("K", ["e", "n"], "u", initial=[[wd**2, 2.0 * zeta * wd]], lower=0.0)
    reqs: list[Any] = [Sensitivity("y", max_gain=sensitivity_template(wd, z), name="S at y"),
                       Margins("u", gain_margin=GAIN_MARGIN_DB, phase_margin=PHASE_MARGIN_DEG,
                               hard=True, name="margins")]
    if c > 0.0:
        reqs.append(WeightedGain("w", "z", bound=1.0 / c, hard=True, name="coupling"))
    # the tuner settings that tests/data/reproduce_cmg.json (the cluster reference) was made with
    res = tune_structured([plants, err, K], reqs, inputs=["r", "w"], points=["y", "u"],
                          n_starts=n_starts, rng=rng, polish="full", points_per_decade=20,
                          active=len(plants) > 8)
    kp, kd = res.parameters["K[0,0]"], res.parameters["K[0,1]"]
    return AttitudeDesign(
        controller=AttitudePD(kp=tuple(J * kp), kd=tuple(J * kd)), kp_hat=float(kp),
        kd_hat=float(kd), t1_bounds=t1b, t2_bounds=t2b, c_max=c, inertia_range=rhob,
        inertia=(float(J[0]), float(J[1]), float(J[2])), omega_d=wd, zeta=z,
        gamma=res.value("S at y"), coupling=res.value("coupling") if c > 0.0 else 0.0,
        margins=res.value("margins"), feasible=bool(res.feasible), result=res)


def design_from_identification(ident: Identification, inertia: ArrayLike,
                               **options: Any) -> AttitudeDesign:
    """:func:`design_attitude_pd` over an identification's box and ``c_max_all``.

    Example
    -------
    See :func:`design_attitude_pd`; ``ident`` from :func:`.identify.identify_steering`.
    """
    return design_attitude_pd(ident.t1_bounds, ident.t2_bounds, ident.c_max_all, inertia,
                              **options)


__all__ = [
    "DEFAULT_INERTIA_RANGE",
    "GAIN_MARGIN_DB",
    "PHASE_MARGIN_DEG",
    "AttitudeDesign",
    "axis_plant",
    "design_attitude_pd",
    "design_from_identification",
    "sensitivity_template",
]
