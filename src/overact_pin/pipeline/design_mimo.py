"""The ``[design] method = "both" | "mimo"`` stage: a PI per axis tuned on the coupled model.

The paper's design (:func:`~overact_pin.hinf.synthesize_pi`) tunes one SISO PI against the
small-gain bound ‖T_c‖∞ < 1/c_max on the decoupled axis model. Here the two PIs are tuned
directly on the 2×2 identified model ẏ_i' = −t2 ẏ_i + t1 (u_i + c u_j), with c a model
dimension in [−c_max, c_max] beside t1 and t2 (:class:`~overact_pin.structured.ModelSet`),
minimising the worst ‖S/S_des‖∞ of the 2×2 sensitivity over that set
(:func:`~overact_pin.structured.tune_structured`, started from the small-gain gains). Both
designs are then certified by exact H∞ norms on the same denser coupled model set, so their
γ compare directly: the small-gain design's excess is the price of its bound.

Example
-------
The model and a controller of it (:func:`design_mimo` tunes such gains; about 5 s):

>>> G = coupled_axis_model(110.0, 115.0, 0.02)
>>> G.ninputs, G.noutputs, G.B[0].tolist()
(2, 2, [110.0, 2.2])
>>> pi_controller(np.array([4.7, 4.8]), np.array([9.9, 10.0])).ninputs
2
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import Any

import control
import numpy as np

from .._io import load_dataclass, save_dataclass
from .._validation import FloatArray
from ..hinf import PIDesign
from ..structured import PI, ModelSet, Sensitivity, StructuredResult, delay_margin, tune_structured
from ..structured.problem import StructuredProblem

#: Points per axis (t1, t2, c) of the optimisation grid and of the certification grid.
GRID_POINTS, CERTIFY_POINTS = 3, 5
#: The design methods of ``[design] method``.
METHODS = ("small_gain", "both", "mimo")


@dataclasses.dataclass(frozen=True)
class MimoDesign:
    """The PI per axis tuned on the coupled model, beside the small-gain design, both certified.

    Attributes
    ----------
    kp, ki
        (2,) the MIMO design's gains per axis [-], [1/s].
    small_gain_kp, small_gain_ki
        The small-gain (paper's) design's gains, the same on both axes.
    c_max
        The coupling bound of the model set [-].
    t1_bounds, t2_bounds
        The identified box [1/s].
    gamma, gamma_small_gain
        Worst ‖S/S_des‖∞ of the 2×2 loop over the certification models (exact norms), for the
        MIMO and the small-gain design.
    worst_model, worst_model_small_gain
        (3,) (t1, t2, c) of the model that sets each γ.
    phase_margin_deg, delay_margin_s, crossover_rad_per_s, sensitivity_peak
        (2, 2) per design (row 0 MIMO, row 1 small gain) and loop (column: axis): the smallest
        phase margin [deg] and delay margin [s] over the models with the loop broken at that
        axis (the other closed), the crossover that sets the delay margin, and the worst
        ‖S_ii‖∞ (modulus margin 1/‖S_ii‖∞).
    """

    kp: FloatArray
    ki: FloatArray
    small_gain_kp: float
    small_gain_ki: float
    c_max: float
    t1_bounds: tuple[float, float]
    t2_bounds: tuple[float, float]
    gamma: float
    gamma_small_gain: float
    worst_model: FloatArray
    worst_model_small_gain: FloatArray
    phase_margin_deg: FloatArray
    delay_margin_s: FloatArray
    crossover_rad_per_s: FloatArray
    sensitivity_peak: FloatArray

    @property
    def controller(self) -> control.StateSpace:
        """The 2×2 diagonal controller diag(kp_i + ki_i/s) (python-control)."""
        return pi_controller(self.kp, self.ki)

    @property
    def conservatism(self) -> float:
        """Relative excess of the small-gain design's γ over the MIMO design's [-]."""
        return self.gamma_small_gain / self.gamma - 1.0

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Save as ``path.json`` + ``path.npz`` (atomic); return the JSON path."""
        return save_dataclass(self, path, kind="MimoDesign")

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> MimoDesign:
        """Load what :meth:`save` wrote; raise :class:`~overact_pin.exceptions.CheckpointError`."""
        obj: MimoDesign = load_dataclass(path, {"MimoDesign": cls}, kind="MimoDesign")
        return obj

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "worst_model", "worst_model_small_gain", "phase_margin_deg",
                     "delay_margin_s", "crossover_rad_per_s", "sensitivity_peak"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=np.float64))
        for name in ("t1_bounds", "t2_bounds"):
            object.__setattr__(self, name, tuple(float(v) for v in getattr(self, name)))


def pi_controller(kp: FloatArray, ki: FloatArray) -> control.StateSpace:
    """Return diag(kp_i + ki_i/s) as a 2×2 python-control state space."""
    loops = [control.ss(control.tf([float(p), float(i)], [1.0, 0.0])) for p, i in zip(
        kp, ki, strict=True)]
    return control.append(*loops)


def coupled_axis_model(t1: float, t2: float, c: float) -> control.StateSpace:
    """Return the identified 2×2 model y_i'' = −t2 y_i' + t1 (u_i + c u_j) (spec §5)."""
    coupling = np.array([[1.0, c], [c, 1.0]])
    A = np.block([[-t2 * np.eye(2), np.zeros((2, 2))], [np.eye(2), np.zeros((2, 2))]])
    B = np.vstack([t1 * coupling, np.zeros((2, 2))])
    C = np.hstack([np.zeros((2, 2)), np.eye(2)])
    return control.ss(A, B, C, np.zeros((2, 2)), inputs=["u1", "u2"], outputs=["y1", "y2"])


def design_mimo(small_gain: PIDesign, *, xi: float, wd: float, rng: int = 0) -> MimoDesign:
    """Tune a PI per axis on the coupled model set of ``small_gain``'s box and certify both.

    Parameters
    ----------
    small_gain
        The paper's design (its box, c_max and gains: the start point and the comparison).
    xi, wd
        Template damping [-] and bandwidth [rad/s] of S_des = s²/(s² + 2 ξ ω_d s + ω_d²).
    rng
        Seed of the tuner's random start.

    Returns
    -------
    MimoDesign

    Example
    -------
    See the module docstring.
    """
    c = small_gain.c_max
    plants = ModelSet.grid(coupled_axis_model, {"t1": small_gain.t1_bounds,
                                                "t2": small_gain.t2_bounds, "c": (-c, c)},
                           points=GRID_POINTS, certify_points=CERTIFY_POINTS, name="coupled model")
    errors = [control.summing_junction([f"r{k}", f"-y{k}"], f"e{k}") for k in (1, 2)]
    s = control.tf("s")
    template = s**2 / (s**2 + 2.0 * xi * wd * s + wd**2)
    blocks = [PI(f"K{k}", f"e{k}", f"u{k}", kp=small_gain.kp, ki=small_gain.ki) for k in (1, 2)]
    requirements = [Sensitivity(("y1", "y2"), max_gain=template), Sensitivity("y1"),
                    Sensitivity("y2")]
    # tuned on the 2×2 template only; the per-loop peaks ‖S_ii‖∞ are certified beside it
    io: dict[str, Any] = {"inputs": ["r1", "r2"], "points": ["y1", "y2"]}
    res = tune_structured([plants, *errors, *blocks], requirements[:1], n_starts=2, rng=rng,
                          **io)
    check = StructuredProblem([plants, *errors, *blocks], requirements, **io)
    x_sg = np.asarray(check.initial, dtype=float)  # the small-gain gains on both axes
    rows = [_certified(check, res, x) for x in (res.x, x_sg)]
    p = res.parameters
    return MimoDesign(
        kp=np.array([p["K1.kp"], p["K2.kp"]]), ki=np.array([p["K1.ki"], p["K2.ki"]]),
        small_gain_kp=small_gain.kp, small_gain_ki=small_gain.ki, c_max=c,
        t1_bounds=small_gain.t1_bounds, t2_bounds=small_gain.t2_bounds,
        gamma=rows[0]["gamma"], gamma_small_gain=rows[1]["gamma"],
        worst_model=rows[0]["worst"], worst_model_small_gain=rows[1]["worst"],
        phase_margin_deg=np.array([r["pm"] for r in rows]),
        delay_margin_s=np.array([r["dm"] for r in rows]),
        crossover_rad_per_s=np.array([r["wc"] for r in rows]),
        sensitivity_peak=np.array([r["ms"] for r in rows]),
    )


def _certified(check: StructuredProblem, tuned: StructuredResult,
               x: FloatArray) -> dict[str, Any]:
    """γ, worst model and per-loop margins of the gains ``x`` on the certification models."""
    values = check.certify(x).values  # (3 requirements, models): S/S_des, S_11, S_22
    k = int(np.argmax(values[0]))
    label = check.cert_labels[k]
    at = dataclasses.replace(tuned, x=np.asarray(x, dtype=float))  # same blocks and models
    margins = [delay_margin(at, point) for point in ("y1", "y2")]
    return {
        "gamma": float(values[0].max()),
        "worst": np.array([label["t1"], label["t2"], label["c"]]),
        "pm": [float(m.phase_margin.min()) for m in margins],
        "dm": [float(m.delay.min()) for m in margins],
        "wc": [float(m.crossover[m.worst_model]) for m in margins],
        "ms": [float(values[1].max()), float(values[2].max())],
    }


def mimo_summary(m: MimoDesign, *, closed: Any, small_gain_closed: Any, drives: str,
                 small_gain_gamma_per_axis: float) -> dict[str, Any]:
    """Return the ``design_mimo`` section of ``results.json``: both designs side by side.

    ``small_gain_gamma_per_axis`` is the small-gain design's own γ (on the decoupled axis
    model, the coupling left to its ‖T_c‖∞ bound); ``closed`` and ``small_gain_closed`` are
    the closed-loop ramps on the worst direction with the MIMO and with the small-gain
    controller; ``drives`` names the design of the headline ``closed_loop`` section
    (``"small_gain"`` or ``"mimo"``).
    """
    def column(row: int, kp: list[float], ki: list[float], gamma: float, worst: FloatArray,
               run: Any) -> dict[str, Any]:
        return {
            "kp_per_axis": kp, "ki_per_s_per_axis": ki,
            "gamma_coupled": gamma,
            "worst_model_t1_t2_c": worst.tolist(),
            "phase_margin_deg_per_loop": m.phase_margin_deg[row].tolist(),
            "delay_margin_s_per_loop": m.delay_margin_s[row].tolist(),
            "crossover_rad_per_s_per_loop": m.crossover_rad_per_s[row].tolist(),
            "sensitivity_peak_per_loop": m.sensitivity_peak[row].tolist(),
            "max_path_deviation_closed_m": run.max_path_deviation,
            "max_direction_deviation_closed_deg": run.max_direction_deviation_deg,
        }

    return {
        "model_set": {"t1_bounds_per_s": list(m.t1_bounds), "t2_bounds_per_s": list(m.t2_bounds),
                      "c_bounds": [-m.c_max, m.c_max],
                      "grid_points_per_axis": GRID_POINTS,
                      "certification_points_per_axis": CERTIFY_POINTS},
        "mimo": column(0, m.kp.tolist(), m.ki.tolist(), m.gamma, m.worst_model, closed),
        "small_gain": column(1, [m.small_gain_kp] * 2, [m.small_gain_ki] * 2,
                             m.gamma_small_gain, m.worst_model_small_gain, small_gain_closed),
        "small_gain_gamma_per_axis": small_gain_gamma_per_axis,
        "small_gain_gamma_excess_rel": m.conservatism,
        "drives_closed_loop": drives,
    }


def conservatism_sentence(dm: dict[str, Any]) -> str:
    """Answer "is the small-gain design conservative, and by how much" from ``design_mimo``."""
    sg, mi = dm["small_gain"], dm["mimo"]
    excess = dm["small_gain_gamma_excess_rel"]
    dev = sg["max_path_deviation_closed_m"] / mi["max_path_deviation_closed_m"] - 1.0
    verdict = (f"yes, by {100 * excess:.2g} %" if excess > 0 else
               f"no (the coupled-model design is {100 * -excess:.2g} % worse)")
    per_axis = dm["small_gain_gamma_per_axis"]
    understated = sg["gamma_coupled"] / per_axis - 1.0
    dev_text = (f"{100 * abs(dev):.2g} % {'larger' if dev > 0 else 'smaller'}"
                if not math.isclose(dev, 0.0, abs_tol=1e-12) else "the same")
    return (f"Is the paper's small-gain design conservative? {verdict[0].upper()}{verdict[1:]}: "
            f"on the coupled model set (c ∈ [−{dm['model_set']['c_bounds'][1]:.4g}, "
            f"{dm['model_set']['c_bounds'][1]:.4g}] beside the t1, t2 box) its worst "
            f"‖S/S_des‖∞ is {sg['gamma_coupled']:.4f} against {mi['gamma_coupled']:.4f} for the "
            f"PIs tuned on that set. Its own per-axis value {per_axis:.4f} leaves the coupling "
            f"to the ‖T_c‖∞ bound, which guarantees stability but not performance, and "
            f"{'understates' if understated > 0 else 'overstates'} the coupled value by "
            f"{100 * abs(understated):.2g} %. Its closed-loop max path deviation on the worst "
            f"direction is {dev_text} ({1e3 * sg['max_path_deviation_closed_m']:.4g} mm against "
            f"{1e3 * mi['max_path_deviation_closed_m']:.4g} mm).")


def comparison_table(dm: dict[str, Any]) -> list[str]:
    """Return the report's side-by-side table of the two designs (markdown lines)."""
    sg, mi = dm["small_gain"], dm["mimo"]

    def pair(key: str, fmt: str, scale: float = 1.0) -> tuple[str, str]:
        return tuple(" / ".join(format(scale * v, fmt) for v in col[key])  # type: ignore[return-value]
                     for col in (sg, mi))

    rows = [
        ("K(s) per axis", *(" / ".join(f"{p:.4g} + {i:.4g}/s" for p, i in zip(
            col["kp_per_axis"], col["ki_per_s_per_axis"], strict=True)) for col in (sg, mi))),
        ("worst ‖S/S_des‖∞ on the coupled model set (exact)", f"{sg['gamma_coupled']:.4f}",
         f"{mi['gamma_coupled']:.4f}"),
        ("phase margin per loop [deg] (min over models)", *pair(
            "phase_margin_deg_per_loop", ".2f")),
        ("delay margin per loop [ms] (min over models)", *pair(
            "delay_margin_s_per_loop", ".4g", 1e3)),
        ("‖S_ii‖∞ per loop (worst model)", *pair("sensitivity_peak_per_loop", ".4f")),
        ("closed-loop max path deviation, worst direction [mm]",
         f"{1e3 * sg['max_path_deviation_closed_m']:.4g}",
         f"{1e3 * mi['max_path_deviation_closed_m']:.4g}"),
    ]
    return (["| quantity | small-gain design (paper) | MIMO design (coupled model) |",
             "|---|---|---|"] + [f"| {a} | {b} | {c} |" for a, b, c in rows])


__all__ = ["CERTIFY_POINTS", "GRID_POINTS", "METHODS", "MimoDesign", "comparison_table",
           "conservatism_sentence", "coupled_axis_model", "design_mimo", "mimo_summary",
           "pi_controller"]
