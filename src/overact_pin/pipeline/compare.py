"""Every allocator tuned on the same suite, with the same budget and seed (issue 15).

"Would a tuned damped least squares do as well as the paper's EKF?" Each candidate allocator
is tuned by :func:`~overact_pin.tuning.tune_allocator` over its declared parameters (the EKF
over its Qd, Rd diagonals) with the same NSGA-II budget and seed on the same manoeuvre suite;
then, per candidate:

- its Pareto front and chosen point (minimum deviation, the paper's choice);
- the front's hypervolume against **one** reference point for all fronts
  (:func:`~overact_pin.tuning.common_reference`: 10 % beyond the worst front value of any
  candidate), so a larger hypervolume is a front that dominates more of the criteria plane;
- the closed loop of the chosen point (paper Fig 12): a ramp of slope V along the worst
  open-loop direction of that chosen point, with the outer-loop controller (default: the
  paper's PI 6.56 + 13.74/s per axis) on the rigid dynamics.

Example
-------
>>> from overact_pin import Robot
>>> from overact_pin.maneuvers import ManeuverSuite
>>> cmp = compare_allocators(Robot.planar_3r(), ManeuverSuite(n_directions=4, t_max=1.5),
...                          candidates=[Candidate("dls", "dls"),
...                                      Candidate("gp", "gradient_projection")],
...                          generations=1, population=4)
>>> [e.label for e in cmp.entries], cmp.reference.shape
(['dls', 'gp'], (2,))
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

from .._io import atomic_write_json, atomic_write_text, ensure_dir
from .._validation import FloatArray
from ..allocators import AllocatorParams, DLSParams, available_allocators, make_allocator
from ..allocators.qp import qp_available
from ..closed_loop import ClosedLoopResult, simulate_closed_loop
from ..exceptions import InvalidInput
from ..maneuvers import ManeuverSuite
from ..open_loop import evaluate_open_loop
from ..paper import GA_GENERATIONS, GA_POPULATION, PI_GAINS
from ..references import Ramp
from ..robot import Robot
from ..tuning import TuningResult, common_reference, hypervolume, space_for, tune_allocator
from .marker import claim, settings_digest
from .result import ReproduceResult
from .schema import ClosedLoopConfig
from .stages import CLOSED_LOOP_BACKEND, ramp_duration_of

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: ``progress(label, generation, generations, info)`` after each generation of each candidate.
CompareProgress = Callable[[str, int, int, dict[str, Any]], Any]


class Candidate(NamedTuple):
    """One allocator of the comparison: a label, its registry name, its untuned parameters."""

    label: str
    allocator: str
    base: AllocatorParams | None = None


def default_candidates() -> list[Candidate]:
    """Return every registered tunable allocator: EKF, DLS (constant, Nakamura), GP, QP, SR dither.

    ``"qp"`` only if its optional solver is installed, ``"sr_dither"`` only if registered.
    """
    out = [Candidate("ekf", "ekf"), Candidate("dls", "dls"),
           Candidate("dls_nakamura", "dls", DLSParams(variant="nakamura")),
           Candidate("gradient_projection", "gradient_projection")]
    if qp_available():
        out.append(Candidate("qp", "qp"))
    if "sr_dither" in available_allocators():
        out.append(Candidate("sr_dither", "sr_dither"))
    return out


def paper_pi() -> Any:
    """Return the paper's PI per axis, K(s) = 6.56 + 13.74/s (paper §5), a python-control TF."""
    import control

    kp, ki = PI_GAINS
    return control.tf([kp, ki], [1.0, 0.0])


@dataclasses.dataclass(frozen=True, eq=False)
class TunedEntry:
    """One tuned candidate of a comparison, before its closed loop (the arms' or the cluster's).

    Attributes
    ----------
    label, allocator
        The candidate's label and registry name.
    tuning
        Its :class:`~overact_pin.tuning.TuningResult`.
    hypervolume
        Area [deg·s] its front dominates below the comparison's reference point.
    """

    label: str
    allocator: str
    tuning: TuningResult
    hypervolume: float

    @property
    def front(self) -> FloatArray:
        """The front's criteria (F, 2) [deg, s], sorted by deviation."""
        return self.tuning.individuals.criteria[self.tuning.front_index]

    def criteria_row(self) -> dict[str, Any]:
        """Return the row's first columns: the label, the front's best and the chosen criteria.

        Returns
        -------
        dict
            ``label``, ``allocator``, ``best_max_deviation_deg``,
            ``best_mean_time_to_saturation_s``, ``chosen_max_deviation_deg`` and
            ``chosen_mean_time_to_saturation_s``, in this order.
        """
        F, c = self.front, self.tuning.chosen_criteria
        return {
            "label": self.label, "allocator": self.allocator,
            "best_max_deviation_deg": float(F[:, 0].min()),
            "best_mean_time_to_saturation_s": float(F[:, 1].min()),
            "chosen_max_deviation_deg": float(c[0]),
            "chosen_mean_time_to_saturation_s": float(c[1]),
        }


@dataclasses.dataclass(frozen=True, eq=False)
class CompareEntry(TunedEntry):
    """One tuned candidate of :func:`compare_allocators`.

    Attributes
    ----------
    label, allocator, tuning, hypervolume
        As :class:`TunedEntry`: the candidate, its tuning and its front's hypervolume.
    worst_direction
        Index of the worst open-loop direction of its chosen point.
    closed_loop
        The ramp along that direction with the outer-loop controller.
    """

    worst_direction: int
    closed_loop: ClosedLoopResult

    def row(self) -> dict[str, Any]:
        """Return the table row: best criteria of the front, chosen point, hypervolume."""
        chosen = self.tuning.chosen
        names = self.tuning.space.names
        if self.allocator == "ekf":  # 2(2n + m) diagonals: their log10 genes
            genes = self.tuning.individuals.genes[self.tuning.chosen_index].tolist()
            tuned: dict[str, Any] = {"log10": dict(zip(names, genes, strict=True))}
        else:
            tuned = {n: float(getattr(chosen, n)) for n in names}
        return {
            **self.criteria_row(),
            "chosen_params": tuned,
            "front_size": int(len(self.front)), "hypervolume_deg_s": float(self.hypervolume),
            "closed_loop_direction": int(self.worst_direction),
            "closed_loop_max_path_deviation_m": float(self.closed_loop.max_path_deviation),
            "closed_loop_max_direction_deviation_deg": float(
                self.closed_loop.max_direction_deviation_deg),
        }


@dataclasses.dataclass(frozen=True, eq=False)
class Comparison:
    """The outcome of :func:`compare_allocators`.

    Attributes
    ----------
    entries
        One :class:`CompareEntry` per candidate, in the candidates' order.
    reference
        The common reference point of the hypervolumes (2,) [deg, s].
    robot
        The robot's name.
    generations, population, seed
        The budget and the seed (``rng``) every candidate was tuned with.
    """

    entries: tuple[CompareEntry, ...]
    reference: FloatArray
    robot: str
    generations: int
    population: int
    seed: int

    def table(self) -> list[dict[str, Any]]:
        """Return one row per candidate (see :meth:`CompareEntry.row`)."""
        return [e.row() for e in self.entries]

    def summary(self) -> dict[str, Any]:
        """Return plain data for ``results.json``."""
        return {"robot": self.robot, "generations": self.generations,
                "population": self.population, "seed": self.seed,
                "hypervolume_reference": [float(x) for x in self.reference],
                "allocators": self.table()}

    def markdown(self) -> str:
        """Return the comparison table as Markdown (for ``report.md``)."""
        head = ("| allocator | best max dev. [deg] | best mean t_sat [s] | chosen point "
                "[deg, s] | chosen parameters | hypervolume [deg·s] | closed loop: max "
                "path dev. [m] (direction) |")
        lines = [head, "|" + "---|" * 7]
        for r in self.table():
            params = r["chosen_params"]
            if "log10" in params:
                text = f"{len(params['log10'])} log10 diagonals"
            else:
                text = ", ".join(f"{k} = {v:.4g}" for k, v in params.items())
            lines.append(
                f"| {r['label']} | {r['best_max_deviation_deg']:.4g} | "
                f"{r['best_mean_time_to_saturation_s']:.4g} | "
                f"{r['chosen_max_deviation_deg']:.4g}, {r['chosen_mean_time_to_saturation_s']:.4g}"
                f" | {text} | {r['hypervolume_deg_s']:.4g} | "
                f"{r['closed_loop_max_path_deviation_m']:.3g} ({r['closed_loop_direction']}) |")
        ref = ", ".join(f"{x:.4g}" for x in self.reference)
        lines.append("")
        lines.append(f"Every allocator tuned by NSGA-II, {self.generations} generations × "
                     f"{self.population} individuals, seed {self.seed}, on robot {self.robot}; "
                     f"hypervolumes against the common reference ({ref}) [deg, s].")
        return "\n".join(lines)

    def plot(self, fig: Figure | None = None) -> Figure:
        """Paper Fig 5 for every allocator: their Pareto fronts and chosen points overlaid."""
        from ..plots import plot_pareto_fronts

        return plot_pareto_fronts(self, fig=fig)


def compare_allocators(
    robot: Robot,
    suite: ManeuverSuite | None = None,
    *,
    candidates: Sequence[Candidate] | None = None,
    generations: int = GA_GENERATIONS,
    population: int = GA_POPULATION,
    rng: int = 0,
    workers: int = 1,
    dask: Any = None,
    checkpoint_dir: str | os.PathLike[str] | None = None,
    resume: bool = False,
    controller: Any = None,
    closed_loop: ClosedLoopConfig | None = None,
    progress: CompareProgress | None = None,
) -> Comparison:
    """Tune every candidate allocator with the same budget and seed; compare (module doc).

    Parameters
    ----------
    robot
        The robot.
    suite
        The manoeuvres; ``None`` = ``ManeuverSuite.for_robot(robot)``.
    candidates
        The allocators (default :func:`default_candidates`); labels must be distinct.
    generations, population, rng
        The NSGA-II budget and seed, the same for every candidate.
    workers, dask
        How each generation is evaluated (as :func:`~overact_pin.tuning.tune_allocator`).
    checkpoint_dir
        Folder of one checkpoint per candidate (``<label>.ckpt``); with ``resume`` an
        interrupted comparison continues from them.
    resume
        Continue from the checkpoints in ``checkpoint_dir``.
    controller
        Outer-loop controller of the closed-loop runs (default :func:`paper_pi`).
    closed_loop
        The ``[closed_loop]`` settings (low-level gain, model error, integrator, ramp).
    progress
        ``progress(label, generation, generations, info)`` after each generation.

    Returns
    -------
    Comparison

    Raises
    ------
    InvalidInput
        No candidate, duplicate labels, or the tuner's own input errors.
    InfeasibleSpecification
        A candidate has no feasible individual (no chosen point to run in closed loop).
    """
    suite = ManeuverSuite.for_robot(robot) if suite is None else suite
    cands = list(default_candidates() if candidates is None else candidates)
    labels = [c.label for c in cands]
    if not cands or len(set(labels)) != len(labels):
        raise InvalidInput(f"candidates {labels}: expected at least one, with distinct labels",
                           name="candidates", value=labels)
    cc = closed_loop or ClosedLoopConfig()
    ctrl = paper_pi() if controller is None else controller
    tunings, fronts, reference = tune_candidates(
        robot, suite, cands, generations=generations, population=population, rng=rng,
        workers=workers, dask=dask, checkpoint_dir=checkpoint_dir, resume=resume,
        progress=progress)
    entries = []
    for cand, tuning, front in zip(cands, tunings, fronts, strict=True):
        k, run = chosen_closed_loop(robot, suite, tuning, controller=ctrl, config=cc)
        entries.append(CompareEntry(cand.label, cand.allocator, tuning,
                                    hypervolume(front, reference), k, run))
    return Comparison(tuple(entries), reference, robot.name, generations, population, rng)


def tune_candidates(
    robot: Robot,
    suite: ManeuverSuite,
    candidates: Sequence[Candidate],
    *,
    generations: int,
    population: int,
    rng: int,
    workers: int,
    dask: Any,
    checkpoint_dir: str | os.PathLike[str] | None,
    resume: bool,
    progress: CompareProgress | None,
) -> tuple[list[TuningResult], list[FloatArray], FloatArray]:
    """Tune each candidate with the same budget and seed; return the fronts' common reference.

    Parameters as :func:`compare_allocators` (``checkpoint_dir`` holds ``<label>.ckpt``).

    Returns
    -------
    tuple
        ``(tunings, fronts, reference)``: one :class:`~overact_pin.tuning.TuningResult` and
        one front (F, 2) [deg, s] per candidate, and the reference point (2,) of every
        hypervolume (:func:`~overact_pin.tuning.common_reference`).
    """
    folder = Path(checkpoint_dir) if checkpoint_dir is not None else None
    tunings = []
    for cand in candidates:
        space = space_for(robot, cand.allocator, base=cand.base)
        ckpt = folder / f"{cand.label}.ckpt" if folder is not None else None
        report = (None if progress is None else
                  (lambda g, G, info, label=cand.label: progress(label, g, G, info)))
        tunings.append(tune_allocator(
            robot, suite, space, generations=generations, population=population, rng=rng,
            workers=workers, dask=dask, checkpoint=ckpt, resume=resume and ckpt is not None,
            progress=report))
    fronts = [t.individuals.criteria[t.front_index] for t in tunings]
    return tunings, fronts, common_reference(fronts)


def chosen_closed_loop(robot: Robot, suite: ManeuverSuite, tuning: TuningResult, *,
                       controller: Any, config: ClosedLoopConfig) -> tuple[int, ClosedLoopResult]:
    """Run the ramp along the chosen point's worst open-loop direction (paper Fig 12).

    Returns the direction's index and the closed-loop run with ``controller``.
    """
    chosen = evaluate_open_loop(robot, tuning.chosen, suite)
    k = chosen.worst_direction
    direction = chosen.directions[k]
    slope = config.slope if config.slope is not None else suite.speed
    duration = config.duration if config.duration is not None else ramp_duration_of(
        robot, suite, chosen, k, slope=slope)
    # the backend of reproduce's closed-loop stage (the same run for the EKF's entry)
    alloc = make_allocator(tuning.allocator, robot, ts=suite.ts, params=tuning.chosen,
                           backend=CLOSED_LOOP_BACKEND)
    run = simulate_closed_loop(robot, alloc, controller, Ramp(tuple(direction), slope=slope,
                                                              origin=None), duration,
                               kw=config.kw, model_error=config.model_error,
                               integrator=config.integrator, q0=suite.q0,
                               backend=CLOSED_LOOP_BACKEND)
    return k, run


# ---------------------------------------------------------------------- the run folder
#: The files of a comparison's run folder.
RESULTS = "results.json"
REPORT = "report.md"
FRONTS_FIG = "pareto_fronts.png"
CHECKPOINTS = "checkpoints"
TUNINGS = "tunings"


#: Everything ``compare`` may write into its folder (recorded in the run marker).
FILES = (RESULTS, REPORT, FRONTS_FIG, CHECKPOINTS, TUNINGS)


def prepare_folder(out: str | os.PathLike[str], settings: Mapping[str, Any], *,
                   resume: bool) -> Path:
    """Claim ``out`` for the comparison of ``settings`` (its run marker); return it.

    :func:`~overact_pin.pipeline.marker.claim` with command ``"compare"``: ``out`` must be
    empty (or new) or the folder of a comparison with the same settings (resumed from its
    checkpoints); ``resume=False`` (``--restart``) replaces whatever run it holds.

    Raises
    ------
    OutputError
        The folder holds another run or files of no run.
    """
    folder = claim(out, "compare", settings_digest(dict(settings)), files=FILES,
                   overwrite=not resume)
    if not resume:
        for ckpt in (folder / CHECKPOINTS).glob("*.ckpt"):
            ckpt.unlink()
    return folder


def write_comparison(comparison: Comparison, folder: str | os.PathLike[str]) -> list[Path]:
    """Write ``results.json``, ``report.md``, the fronts figure and every tuning result.

    Returns the paths written.
    """
    from ..plots import save_figure

    out = ensure_dir(folder)
    written = [atomic_write_json(out / RESULTS, {"comparison": comparison.summary()}),
               atomic_write_text(out / REPORT, "# Every allocator tuned on the same suite\n\n"
                                 + comparison.markdown() + f"\n\n![fronts]({FRONTS_FIG})\n")]
    written.append(save_figure(comparison.plot(), out / FRONTS_FIG))
    ensure_dir(out / TUNINGS)
    for e in comparison.entries:
        written.append(Path(e.tuning.save(out / TUNINGS / e.label)))
        written.append(Path(e.closed_loop.save(out / TUNINGS / f"{e.label}_closed_loop")))
    return written


#: The comparison's sub-folder of a ``reproduce`` run folder.
REPRODUCE_SUBFOLDER = "compare"


def compare_reproduced(result: ReproduceResult, *, workers: int | None = None,
                       resume: bool = True,
                       progress: CompareProgress | None = None) -> Comparison:
    """``reproduce --compare``: every allocator on the run's robot, suite, budget and seed.

    The closed loops use the run's designed controller and ``[closed_loop]`` settings. With
    a run folder the comparison is written into its ``compare/`` sub-folder (its own run
    folder), and added to the run's ``results.json`` (key ``"comparison"``) and
    ``report.md`` (a last section).
    """
    cfg = result.config
    robot = cfg.robot.build()
    suite = cfg.suite.build(robot, cfg.robot.initial_configuration(robot))
    candidates = default_candidates()
    folder = None
    if result.out is not None:
        settings = {"reproduce": cfg.settings_hash(),
                    "candidates": [c.label for c in candidates]}
        folder = prepare_folder(Path(result.out) / REPRODUCE_SUBFOLDER, settings,
                                resume=resume)
    cmp = compare_allocators(
        robot, suite, candidates=candidates, generations=cfg.ga.generations,
        population=cfg.ga.population, rng=cfg.ga.seed,
        workers=cfg.ga.workers if workers is None else workers, dask=cfg.ga.dask,
        checkpoint_dir=None if folder is None else folder / CHECKPOINTS, resume=resume,
        controller=result.design.controller, closed_loop=cfg.closed_loop, progress=progress)
    if folder is not None and result.out is not None:
        write_comparison(cmp, folder)
        add_to_run(Path(result.out), cmp.summary(), cmp.markdown())
    return cmp


def add_to_run(run: Path, summary: dict[str, Any], markdown: str) -> None:
    """Add a comparison to the run folder ``run``: its results.json and a report.md section.

    ``results.json`` gets the key ``"comparison"``; ``report.md`` a last section (replacing
    the one of an earlier comparison) with the table and the fronts figure of the run's
    ``compare/`` sub-folder.

    Parameters
    ----------
    run : Path
        The ``reproduce`` run folder.
    summary : dict
        The comparison's ``summary()``.
    markdown : str
        The comparison's ``markdown()`` table.
    """
    data = json.loads((run / RESULTS).read_text(encoding="utf-8"))
    data["comparison"] = summary
    atomic_write_json(run / RESULTS, data)
    report = (run / REPORT).read_text(encoding="utf-8") if (run / REPORT).is_file() else ""
    marker = "\n## Every allocator tuned on the same suite\n"
    report = report.split(marker)[0].rstrip("\n") + "\n" + marker + "\n" + markdown + \
        f"\n\n![fronts]({REPRODUCE_SUBFOLDER}/{FRONTS_FIG})\n"
    atomic_write_text(run / REPORT, report)


__all__ = ["CHECKPOINTS", "FILES", "FRONTS_FIG", "REPORT", "RESULTS", "TUNINGS", "Candidate",
           "CompareEntry", "CompareProgress", "Comparison", "TunedEntry", "add_to_run",
           "chosen_closed_loop", "compare_allocators", "compare_reproduced",
           "default_candidates", "paper_pi", "prepare_folder", "tune_candidates",
           "write_comparison"]
