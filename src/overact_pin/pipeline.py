"""The whole procedure of the paper as one resumable pipeline (``overact-pin reproduce``).

Stages, each saved to the output folder as soon as it is done (atomic writes), so that an
interrupted run resumes from the last finished stage (and the genetic tuning from its last
generation):

1. ``tuning`` — NSGA-II over the EKF allocator's covariances (paper §3, spec §2–4);
2. ``open_loop`` — the manoeuvre suite with the chosen allocator and with the untuned default
   (paper Fig 6);
3. ``identification`` — the coupled first-order model per direction (paper §4, Fig 8–9);
4. ``design`` — the robust PI by structured H∞ (paper §5, Fig 10–11);
5. ``closed_loop`` — the ramp along the worst direction on the full rigid-body dynamics, closed
   loop vs open loop (paper Fig 12).

Then ``results.json`` (every number, with units), the figures, and ``report.md`` (the paper's
values beside ours) are written.

Example
-------
>>> from overact_pin.pipeline import ReproduceConfig, reproduce
>>> result = reproduce(ReproduceConfig.fast(), out=None)   # doctest: +SKIP
>>> result.design.kp > 0                                      # doctest: +SKIP
True
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ._io import atomic_write_json, ensure_dir
from ._version import __version__
from .allocators import make_allocator
from .allocators.ekf import EKFParams
from .closed_loop import ClosedLoopResult, simulate_closed_loop
from .config import GAConfig, SearchConfig, SuiteConfig, from_mapping, load_toml
from .exceptions import CheckpointError, ConfigError, InvalidInput
from .hinf import PIDesign, synthesize_pi
from .identification import Identification, identify, validate_window
from .maneuvers import ManeuverSuite
from .open_loop import OpenLoopResult, evaluate_open_loop
from .references import Ramp
from .robot import Robot
from .robot_spec import RobotSpec
from .tuning import SearchSpace, TuningResult, tune_allocator

#: The paper's published values (Evain et al. 2017), for the report.
PAPER = {
    "kp": 6.56,  # paper §5: K(s) = 6.56 + 13.74/s
    "ki": 13.74,
    "c_max": 0.66,  # paper §4 (printed "m/s"; dimensionless, spec §5)
    "generations": 10,  # paper §3.2
    "population": 40,
    "xi": 0.7,  # paper §5
    "wd": 3.0,
}

STAGES = ("tuning", "open_loop", "identification", "design", "closed_loop")

ProgressCallback = Callable[[str, dict[str, Any]], None]


@dataclasses.dataclass(frozen=True)
class IdentificationConfig:
    """The ``[identification]`` table (spec §5)."""

    window: float | tuple[float, float] = 0.9  # fit until the speed falls below 90 % of its peak

    def __post_init__(self) -> None:
        object.__setattr__(self, "window", validate_window(self.window))


@dataclasses.dataclass(frozen=True)
class DesignConfig:
    """The ``[design]`` table: the H∞ specification (paper §5, spec §6)."""

    xi: float = 0.7  # paper §5: template damping
    wd: float = 3.0  # paper §5: template bandwidth [rad/s]
    structure: str = "pi"  # paper §5: one PI per axis ("pid" also available)
    gamma_max: float | None = None  # optional hard performance level
    c_max: str = "fit"  # "fit": c of the worst manoeuvre's fit; "peak": its peak cross-track ratio

    def __post_init__(self) -> None:
        if self.c_max not in ("fit", "peak"):
            raise ConfigError(f"design.c_max = {self.c_max!r}, expected 'fit' or 'peak'",
                              key="design.c_max", value=self.c_max)
        for key in ("xi", "wd"):
            val = getattr(self, key)
            if not val > 0:
                raise ConfigError(f"design.{key} = {val!r}, expected > 0", key=key, value=val)


@dataclasses.dataclass(frozen=True)
class ClosedLoopConfig:
    """The ``[closed_loop]`` table (spec §1, §7)."""

    kw: float = 100.0  # spec §1 [resolved]: low-level joint-rate gain [rad/s]
    slope: float | None = None  # ramp slope [m/s]; None = the suite's speed (paper: 1 m/s)
    duration: float | None = None  # [s]; None = 0.9 × saturation radius / slope
    model_error: float | None = None  # relative error of every link's mass and inertia in Ĉ
    integrator: str = "RK45"

    def __post_init__(self) -> None:
        for key in ("kw", "slope", "duration"):
            val = getattr(self, key)
            if val is not None and not val > 0:
                raise ConfigError(f"closed_loop.{key} = {val!r}, expected > 0", key=key,
                                  value=val)


@dataclasses.dataclass(frozen=True)
class ReproduceConfig:
    """Schema of the ``reproduce`` config file; defaults are the paper's settings.

    Tables ``[robot]`` (:class:`RobotSpec`), ``[suite]``, ``[search]``, ``[ga]`` (as in
    ``tuning.toml``), ``[identification]``, ``[design]``, ``[closed_loop]``.

    Example
    -------
    >>> cfg = ReproduceConfig.fast()
    >>> cfg.ga.generations, cfg.ga.population, cfg.suite.n_directions
    (3, 12, 12)
    """

    robot: RobotSpec = dataclasses.field(default_factory=RobotSpec)
    suite: SuiteConfig = dataclasses.field(default_factory=SuiteConfig)
    search: SearchConfig = dataclasses.field(default_factory=SearchConfig)
    ga: GAConfig = dataclasses.field(default_factory=GAConfig)
    identification: IdentificationConfig = dataclasses.field(
        default_factory=IdentificationConfig)
    design: DesignConfig = dataclasses.field(default_factory=DesignConfig)
    closed_loop: ClosedLoopConfig = dataclasses.field(default_factory=ClosedLoopConfig)

    @classmethod
    def fast(cls, **tables: Any) -> ReproduceConfig:
        """Return the reduced budget for tests and notebooks.

        3 generations × 12 individuals, 12 directions; ``tables`` override whole tables, e.g.
        ``robot=RobotSpec(...)``.
        """
        base = cls(suite=SuiteConfig(n_directions=12), ga=GAConfig(generations=3, population=12))
        return dataclasses.replace(base, **tables)

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> ReproduceConfig:
        """Read a config file; a relative ``[robot] urdf`` is relative to the file's folder."""
        cfg = load_toml(path, cls)
        if cfg.robot.urdf is not None and not Path(cfg.robot.urdf).is_absolute():
            urdf = str(Path(path).resolve().parent / cfg.robot.urdf)
            cfg = dataclasses.replace(cfg, robot=dataclasses.replace(cfg.robot, urdf=urdf))
        return cfg

    @classmethod
    def from_mapping(cls, data: dict[str, Any]) -> ReproduceConfig:
        """Build from a nested mapping (the parsed TOML), rejecting unknown keys."""
        return from_mapping(data, cls)

    def settings_hash(self) -> str:
        """Return a hash of every setting that changes the numbers (not the workers count)."""
        from ._io import to_jsonable

        data = to_jsonable(self)
        data["ga"].pop("workers", None)
        data["ga"].pop("dask", None)
        blob = json.dumps({"config": data, "version": __version__}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


@dataclasses.dataclass(frozen=True)
class ReproduceResult:
    """Everything the pipeline produced (also written to the output folder).

    Attributes
    ----------
    config
        The configuration used.
    tuning
        The genetic tuning (paper Fig 5).
    open_loop, open_loop_default
        The manoeuvre suite with the chosen allocator and with the untuned default (Fig 6).
    identification
        The identified model (Fig 8, 9).
    design
        The robust PI (Fig 11).
    closed_loop, closed_loop_open
        The ramp on the worst direction on the rigid-body dynamics, with the PI and without
        (feed-forward only) (Fig 12).
    timings
        Wall time of each stage [s] (0 for a stage loaded from a previous run).
    out
        The output folder, or ``None``.
    """

    config: ReproduceConfig
    tuning: TuningResult
    open_loop: OpenLoopResult
    open_loop_default: OpenLoopResult
    identification: Identification
    design: PIDesign
    closed_loop: ClosedLoopResult
    closed_loop_open: ClosedLoopResult
    timings: dict[str, float]
    out: Path | None

    def summary(self) -> dict[str, Any]:
        """Every headline number, with units in the key names (``results.json``)."""
        return summarize(self)


def reproduce(
    config: ReproduceConfig | None = None,
    out: str | os.PathLike[str] | None = "overact_pin_out",
    *,
    workers: int | None = None,
    resume: bool = True,
    progress: ProgressCallback | None = None,
) -> ReproduceResult:
    """Run the paper's whole procedure (see the module docstring); return every result.

    Parameters
    ----------
    config
        Settings (default: the paper's, on the built-in planar arm).
    out
        Output folder (created); ``None`` keeps everything in memory.
    workers
        Local processes for the genetic tuning (overrides ``config.ga.workers``).
    resume
        Continue from the stages already saved in ``out`` by a run with the same settings.
        A folder holding a run with other settings is refused (:class:`CheckpointError`).
    progress
        ``progress(stage, info)`` called when a stage starts/ends and after each generation.

    Returns
    -------
    ReproduceResult
    """
    cfg = config or ReproduceConfig()
    if not isinstance(cfg, ReproduceConfig):
        raise InvalidInput(f"config is a {type(cfg).__name__}, expected ReproduceConfig",
                           name="config", value=cfg)
    report = progress or (lambda stage, info: None)
    robot = cfg.robot.build()
    q0 = cfg.robot.initial_configuration(robot)
    suite = cfg.suite.build(robot, q0)
    space = _search_space(cfg.search, robot)
    n_workers = cfg.ga.workers if workers is None else workers
    folder = _prepare(out, cfg, resume) if out is not None else None
    timings: dict[str, float] = {}

    def stage(name: str, compute: Callable[[], Any], load: Callable[[Path], Any],
              save: Callable[[Any, Path], Any]) -> Any:
        path = folder / name if folder is not None else None
        if path is not None and _done(folder, name):
            report(name, {"event": "loaded"})
            timings[name] = 0.0
            return load(path)
        report(name, {"event": "start"})
        start = time.perf_counter()
        value = compute()
        timings[name] = time.perf_counter() - start
        if folder is not None and path is not None:
            save(value, path)
            _mark_done(folder, name, cfg)
        report(name, {"event": "done", "seconds": timings[name]})
        return value

    def run_tuning() -> TuningResult:
        ckpt = folder / "stages" / "tuning_checkpoint.ckpt" if folder is not None else None
        return tune_allocator(
            robot, suite, space, generations=cfg.ga.generations, population=cfg.ga.population,
            rng=cfg.ga.seed, workers=n_workers, dask=cfg.ga.dask, checkpoint=ckpt,
            resume=ckpt is not None and ckpt.exists(),
            progress=lambda g, G, info: report("tuning", {"event": "generation", "generation": g,
                                                          "generations": G, **info}),
        )

    tuning = stage("tuning", run_tuning, TuningResult.load, lambda v, p: v.save(p))

    def run_open_loop() -> tuple[OpenLoopResult, OpenLoopResult]:
        chosen = evaluate_open_loop(robot, tuning.chosen, suite)
        default = evaluate_open_loop(robot, EKFParams(), suite)
        return chosen, default

    open_loop, open_loop_default = stage(
        "open_loop", run_open_loop,
        lambda p: (OpenLoopResult.load(p.with_name("open_loop")),
                   OpenLoopResult.load(p.with_name("open_loop_default"))),
        lambda v, p: (v[0].save(p.with_name("open_loop")),
                      v[1].save(p.with_name("open_loop_default"))),
    )
    ident = stage("identification", lambda: identify(open_loop, window=cfg.identification.window),
                  Identification.load, lambda v, p: v.save(p))
    design = stage("design", lambda: _design(cfg.design, ident), PIDesign.load,
                   lambda v, p: v.save(p))

    def run_closed_loop() -> tuple[ClosedLoopResult, ClosedLoopResult]:
        return _closed_loop(robot, cfg, suite, tuning.chosen, open_loop, design)

    closed, closed_open = stage(
        "closed_loop", run_closed_loop,
        lambda p: (ClosedLoopResult.load(p.with_name("closed_loop")),
                   ClosedLoopResult.load(p.with_name("closed_loop_open"))),
        lambda v, p: (v[0].save(p.with_name("closed_loop")),
                      v[1].save(p.with_name("closed_loop_open"))),
    )
    result = ReproduceResult(cfg, tuning, open_loop, open_loop_default, ident, design, closed,
                             closed_open, timings, folder)
    if folder is not None:
        report("report", {"event": "start"})
        write_outputs(result, folder)
        report("report", {"event": "done"})
    return result


# ---------------------------------------------------------------------- stage helpers
def _search_space(search: SearchConfig, robot: Robot) -> SearchSpace:
    return SearchSpace.default(robot, form=search.form, decades=search.decades,
                               bounds=search.bounds or None)


def _design(dc: DesignConfig, ident: Identification) -> PIDesign:
    c_max = ident.c_max if dc.c_max == "fit" else ident.worst_cross_peak
    return synthesize_pi(ident.t1_bounds, ident.t2_bounds, c_max, xi=dc.xi, wd=dc.wd,
                         structure=dc.structure, gamma_max=dc.gamma_max)


def _closed_loop(
    robot: Robot, cfg: ReproduceConfig, suite: ManeuverSuite, chosen: EKFParams,
    open_loop: OpenLoopResult, design: PIDesign,
) -> tuple[ClosedLoopResult, ClosedLoopResult]:
    """Run the paper's Fig 12 test: a ramp of slope V along the worst open-loop direction."""
    cc = cfg.closed_loop
    k = open_loop.worst_direction
    direction = open_loop.directions[k]
    slope = cc.slope if cc.slope is not None else suite.speed
    radius = open_loop.saturation_radius
    duration = cc.duration if cc.duration is not None else _ramp_duration(
        robot, suite, direction, slope, radius)
    reference = Ramp(tuple(direction), slope=slope, origin=None)
    runs = []
    for controller in (design.controller, None):
        alloc = make_allocator("ekf", robot, ts=suite.ts, params=chosen)
        runs.append(simulate_closed_loop(
            robot, alloc, controller, reference, duration, kw=cc.kw,
            model_error=cc.model_error, integrator=cc.integrator, q0=suite.q0,
        ))
    return runs[0], runs[1]


def _ramp_duration(robot: Robot, suite: ManeuverSuite, direction: np.ndarray, slope: float,
                   radius: float) -> float:
    """Time for the ramp from y(q0) to reach 90 % of the distance to the saturation sphere."""
    y0 = robot.output(suite.q0) - robot.base_output
    # solve |y0 + s d| = radius for s > 0
    b = float(y0 @ direction)
    c = float(y0 @ y0) - radius**2
    s = -b + np.sqrt(max(b * b - c, 0.0))
    return round(0.9 * s / slope, 2)


# ---------------------------------------------------------------------- run folder state
def _state_path(folder: Path) -> Path:
    return folder / "stages" / "state.json"


def _read_state(folder: Path) -> dict[str, Any]:
    path = _state_path(folder)
    if not path.exists():
        return {}
    try:
        state = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise CheckpointError(f"run state {str(path)!r} is corrupted: {e}; remove the folder "
                              "or use another --out", path=path) from e
    if not isinstance(state, dict) or "settings" not in state or "done" not in state:
        raise CheckpointError(f"run state {str(path)!r} is corrupted; remove the folder or "
                              "use another --out", path=path)
    return state


def _prepare(out: str | os.PathLike[str], cfg: ReproduceConfig, resume: bool) -> Path:
    folder = ensure_dir(out)
    state = _read_state(folder)
    settings = cfg.settings_hash()
    if state and state["settings"] != settings:
        if resume:
            raise CheckpointError(
                f"{str(folder)!r} holds a run with other settings ({state['settings']} ≠ "
                f"{settings}); use another --out folder, or --restart to overwrite it",
                path=folder,
            )
        state = {}
    if not resume:
        state = {}
        ckpt = folder / "stages" / "tuning_checkpoint.ckpt"
        if ckpt.exists():
            ckpt.unlink()
    atomic_write_json(_state_path(folder), {"settings": settings, "done": state.get("done", [])})
    _write_configs(folder, cfg)
    return folder


def _write_configs(folder: Path, cfg: ReproduceConfig) -> None:
    """Write the effective configuration.

    ``reproduce.toml`` holds all of it and ``tuning.toml`` the tables that ``tune``,
    ``identify`` and ``view`` read, so they work on this folder too.
    """
    from ._io import atomic_write_text
    from .config import TuningConfig, dump_toml

    atomic_write_text(folder / "reproduce.toml", dump_toml(cfg))
    tuning = TuningConfig(robot=cfg.robot, suite=cfg.suite, search=cfg.search, ga=cfg.ga)
    atomic_write_text(folder / "tuning.toml", dump_toml(tuning))


def _done(folder: Path | None, name: str) -> bool:
    return folder is not None and name in _read_state(folder).get("done", [])


def _mark_done(folder: Path, name: str, cfg: ReproduceConfig) -> None:
    state = _read_state(folder)
    done = [s for s in state.get("done", []) if s != name] + [name]
    atomic_write_json(_state_path(folder), {"settings": cfg.settings_hash(), "done": done})


# ---------------------------------------------------------------------- outputs
FIGURES = {
    "fig5_pareto.png": "Fig 5: genetic tuning, every individual and the Pareto front",
    "fig6_open_loop.png": "Fig 6: deviation and time to saturation per direction (chosen point)",
    "fig8_identification.png": "Fig 8: identified t1, t2 (and c) per direction",
    "fig9_worst_manoeuvre.png": "Fig 9: the worst-deviation manoeuvre against the model",
    "fig11_hinf.png": "Fig 11: |S/S_des| and |T_c| over the (t1, t2) box against their bounds",
    "fig12_closed_loop.png": "Fig 12: closed loop vs open loop on the worst direction",
}


def write_outputs(result: ReproduceResult, folder: Path) -> None:
    """Write the figures, ``results.json`` and ``report.md`` into ``folder`` (atomically)."""
    from . import plots
    from ._io import atomic_write_text

    figs = {
        "fig5_pareto.png": lambda: result.tuning.plot(),
        "fig6_open_loop.png": lambda: result.open_loop.plot(),
        "fig8_identification.png": lambda: result.identification.plot("params"),
        "fig9_worst_manoeuvre.png": lambda: result.identification.plot("worst"),
        "fig11_hinf.png": lambda: result.design.plot(),
        "fig12_closed_loop.png": lambda: result.closed_loop.plot(open_loop=result.closed_loop_open),
    }
    for name, make in figs.items():
        plots.save_figure(make(), folder / name)
    summary = summarize(result)
    atomic_write_json(folder / "results.json", summary)
    atomic_write_text(folder / "report.md", render_report(result, summary))


def summarize(result: ReproduceResult) -> dict[str, Any]:
    """Every headline number of a run, units in the key names."""
    ol, old, ident, d = result.open_loop, result.open_loop_default, result.identification, \
        result.design
    cl, clo = result.closed_loop, result.closed_loop_open
    chosen_genes = result.tuning.individuals.genes[result.tuning.chosen_index]
    return {
        "overact_pin_version": __version__,
        "robot": result.config.robot.label,
        "settings_hash": result.config.settings_hash(),
        "config": dataclasses.asdict(result.config),
        "tuning": {
            "generations": result.tuning.generations,
            "population": result.tuning.population,
            "evaluated_individuals": int(len(result.tuning.individuals.criteria)),
            "front_size": int(len(result.tuning.front_index)),
            "feasible_individuals": int(np.sum(result.tuning.individuals.feasible)),
            "chosen_index": int(result.tuning.chosen_index),
            "chosen_genes_log10": dict(zip(result.tuning.space.names, chosen_genes.tolist(),
                                           strict=True)),
            "chosen_params": result.tuning.chosen.to_dict(),
        },
        "open_loop": {
            "chosen": _ol_summary(ol),
            "untuned_default": _ol_summary(old),
        },
        "identification": {
            "t1_nominal_per_s": ident.t1_nominal,
            "t2_nominal_per_s": ident.t2_nominal,
            "t1_bounds_per_s": list(ident.t1_bounds),
            "t2_bounds_per_s": list(ident.t2_bounds),
            "static_gain_t1_over_t2": ident.static_gain,
            "c_max": ident.c_max,
            "c_max_all_directions": ident.c_max_all,
            "worst_cross_peak_ratio": ident.worst_cross_peak,
            "worst_direction": int(ident.worst_direction),
            "max_residual_rel": float(np.max(ident.residual_rel)),
            "window": ident.window,
        },
        "design": {
            "structure": d.structure,
            "kp": d.kp,
            "ki_per_s": d.ki,
            "kd_s": d.kd,
            "c_max_used": d.c_max,
            "gamma_perf": d.gamma_perf,
            "gamma_coupling": d.gamma_coupling,
            "coupling_bound": 1.0 / d.c_max if d.c_max > 0 else float("inf"),
            "feasible": bool(d.feasible),
            "worst_perf_model_t1_t2": list(d.worst_perf_model),
            "worst_coupling_model_t1_t2": list(d.worst_coupling_model),
            "xi": d.xi,
            "wd_rad_per_s": d.wd,
        },
        "closed_loop": {
            "direction_index": int(ol.worst_direction),
            "direction": ol.directions[ol.worst_direction].tolist(),
            "duration_s": float(cl.t[-1]),
            "max_path_deviation_closed_m": cl.max_path_deviation,
            "max_path_deviation_open_m": clo.max_path_deviation,
            "max_direction_deviation_closed_deg": cl.max_direction_deviation_deg,
            "max_direction_deviation_open_deg": clo.max_direction_deviation_deg,
            "final_tracking_error_closed_m": float(np.linalg.norm(cl.y[-1] - cl.y_d[-1])),
            "final_tracking_error_open_m": float(np.linalg.norm(clo.y[-1] - clo.y_d[-1])),
            "kw_rad_per_s": cl.kw,
        },
        "paper": PAPER,
        "timings_s": result.timings,
    }


def _ol_summary(ol: OpenLoopResult) -> dict[str, Any]:
    return {
        "max_deviation_deg": ol.max_deviation_deg,
        "mean_time_to_saturation_s": ol.mean_time_to_saturation,
        "directions_reaching_saturation": int(np.sum(ol.reached)),
        "directions": int(len(ol.reached)),
        "worst_direction": int(ol.worst_direction),
        "worst_direction_angle_deg": float(np.degrees(np.arctan2(
            ol.directions[ol.worst_direction][1], ol.directions[ol.worst_direction][0])))
        if ol.directions.shape[1] == 2 else None,
        "feasible": bool(ol.feasible),
    }


def render_report(result: ReproduceResult, s: dict[str, Any]) -> str:
    """``report.md``: our numbers beside the paper's, with every figure, and the differences."""
    t, o, i, d, c = s["tuning"], s["open_loop"], s["identification"], s["design"], \
        s["closed_loop"]
    oc, od = o["chosen"], o["untuned_default"]
    paper_gamma = _paper_controller_norms(result)
    lines = [
        f"# overact_pin reproduce: {s['robot']}",
        "",
        f"overact_pin {s['overact_pin_version']}, settings {s['settings_hash']}. Every number "
        "below is in `results.json`.",
        "",
        "## Paper vs this run",
        "",
        "| quantity | paper | this run |",
        "|---|---|---|",
        f"| GA budget (generations × individuals) | {PAPER['generations']} × "
        f"{PAPER['population']} (MOGA-II) | {t['generations']} × {t['population']} (NSGA-II) |",
        f"| max direction deviation, chosen point [deg] | not printed (Fig 6) | "
        f"{oc['max_deviation_deg']:.3f} (untuned default: {od['max_deviation_deg']:.3f}) |",
        f"| mean time to saturation, chosen point [s] | not printed (Fig 6) | "
        f"{oc['mean_time_to_saturation_s']:.3f} (untuned default: "
        f"{od['mean_time_to_saturation_s']:.3f}) |",
        f"| t1 nominal [1/s] (min–max) | not printed (Fig 8) | {i['t1_nominal_per_s']:.3f} "
        f"({i['t1_bounds_per_s'][0]:.3f}–{i['t1_bounds_per_s'][1]:.3f}) |",
        f"| t2 nominal [1/s] (min–max) | not printed (Fig 8) | {i['t2_nominal_per_s']:.3f} "
        f"({i['t2_bounds_per_s'][0]:.3f}–{i['t2_bounds_per_s'][1]:.3f}) |",
        f"| c_max | {PAPER['c_max']} | {d['c_max_used']:.4f} |",
        f"| PI K(s) = kp + ki/s | {PAPER['kp']} + {PAPER['ki']}/s | {d['kp']:.4g} + "
        f"{d['ki_per_s']:.4g}/s |",
        f"| worst-case ‖S/S_des‖∞ over the box | not printed | {d['gamma_perf']:.4f}"
        f"{paper_gamma[0]} |",
        f"| worst-case ‖T_c‖∞ (bound 1/c_max = {d['coupling_bound']:.3f}) | below bound (Fig 11)"
        f" | {d['gamma_coupling']:.4f}{paper_gamma[1]} |",
        f"| closed-loop max path deviation on the worst direction [m] | \"very limited\" (Fig 12)"
        f" | {c['max_path_deviation_closed_m']:.4g} (open loop: "
        f"{c['max_path_deviation_open_m']:.4g}) |",
        "",
        "## Why the numbers differ",
        "",
        "- **Allocator tuning.** The paper used MOGA-II (modeFRONTIER); we use NSGA-II (pymoo) "
        "with the same budget. The paper prints neither its search bounds nor its chosen "
        "covariances, N, V or the untuned starting point; ours are spec §2–4 (±2 decades "
        "around the untuned default, N = "
        f"{oc['directions']}, V = {result.open_loop.suite.speed} m/s).",
        "- **Identification.** The paper gives t1, t2 only as a figure (Fig 8). Our allocator "
        f"identifies with t1 ≈ {i['t1_nominal_per_s']:.3g} 1/s and t2 ≈ "
        f"{i['t2_nominal_per_s']:.3g} 1/s (static gain {i['static_gain_t1_over_t2']:.3f}), "
        "i.e. a time constant of a few sampling periods: the EKF follows a step of ẏ_d within "
        "a few Ts. c_max here is the coupling the spec §5 model needs on the worst-deviation "
        "manoeuvre's fit window (the start-up transient); that manoeuvre's peak cross-track "
        f"ratio over the whole run is {i['worst_cross_peak_ratio']:.3f}. The paper's 0.66 "
        "comes from its own allocator and its reading of Fig 9.",
        "- **H∞ synthesis.** The paper used MATLAB's structured H∞ (hinfstruct/systune) on a box "
        "it does not print; we minimise the same objective (spec §6: ‖S/S_des‖∞, corrected "
        "from the paper's misprinted T/S_des) by multi-start nonsmooth optimisation on a "
        "frequency grid, then exact slycot H∞ norms on a denser model grid. With a faster "
        "identified allocator (larger t1, t2) the optimal PI differs from the paper's "
        f"6.56 + 13.74/s.{paper_gamma[2]}",
        "- **Closed loop.** The paper's masses, inertias and low-level gain are not given; we use "
        f"uniform 1 kg rods and k_w = {c['kw_rad_per_s']} rad/s (spec §0–1). The ramp runs "
        f"{c['duration_s']:.2f} s along direction {c['direction_index']} (the worst open-loop "
        "direction), stopping short of the saturation radius.",
        "",
        "## Figures",
        "",
    ]
    for name, caption in FIGURES.items():
        lines += [f"### {caption}", "", f"![{caption}]({name})", ""]
    lines += ["## Timings", "", "| stage | wall time [s] |", "|---|---|"]
    lines += [f"| {k} | {v:.2f} |" for k, v in s["timings_s"].items()]
    lines.append("")
    return "\n".join(lines)


def _paper_controller_norms(result: ReproduceResult) -> tuple[str, str, str]:
    """Evaluate the paper's K = 6.56 + 13.74/s on our identified box (for the report)."""
    from .hinf import evaluate_design

    d = result.design
    try:
        paper = evaluate_design((PAPER["kp"], PAPER["ki"]), d.t1_bounds, d.t2_bounds, d.c_max,
                                xi=d.xi, wd=d.wd, structure="pi")
    except Exception:  # noqa: BLE001 - the comparison is informative only
        return "", "", ""
    stable = "stable" if paper.feasible or np.isfinite(paper.gamma_perf) else "unstable"
    return (
        f" (paper's K on our box: {paper.gamma_perf:.4f})",
        f" (paper's K on our box: {paper.gamma_coupling:.4f})",
        f" On our box the paper's K gives ‖S/S_des‖∞ = {paper.gamma_perf:.4f} and ‖T_c‖∞ = "
        f"{paper.gamma_coupling:.4f} ({stable}, constraint "
        f"{'met' if paper.feasible else 'not met'}), against {d.gamma_perf:.4f} and "
        f"{d.gamma_coupling:.4f} for ours.",
    )
