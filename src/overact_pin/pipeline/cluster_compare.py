"""``reproduce --robot cmg_pyramid --compare``: every allocator tuned on the cluster (issue 15).

The arms' comparison (:mod:`~overact_pin.pipeline.compare`) with the cluster's closed loop:
each candidate of :func:`~overact_pin.pipeline.compare.default_candidates` is tuned by
:func:`~overact_pin.tuning.tune_allocator` with the run's budget and seed on the run's 3-D
manoeuvre suite; its Pareto front and hypervolume (one reference point for all fronts) are
reported, and its chosen point steers the spacecraft through the singular slew
(:data:`~overact_pin.pipeline.cluster.SLEWS` ``["singular_slew"]``) with the run's designed
attitude PD — slew time, pointing error, torque error, gimbal rates, min det AAᵀ side by side.

Written into the run folder's ``compare/`` sub-folder (its own run folder: marker, one
checkpoint per candidate, resumable) and added to the run's ``results.json`` (key
``"comparison"``) and ``report.md`` (a last section).

Example
-------
>>> from overact_pin.pipeline import ReproduceConfig, reproduce
>>> from overact_pin.robot_spec import RobotSpec
>>> run = reproduce(ReproduceConfig.fast(robot=RobotSpec(builtin="cmg_pyramid")), out=None)
...                                                     # doctest: +SKIP
>>> cmp = compare_cluster(run)                          # doctest: +SKIP
>>> [e.label for e in cmp.entries][:2]                  # doctest: +SKIP
['ekf', 'dls']
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .._io import atomic_write_json, atomic_write_text, ensure_dir
from .._validation import FloatArray
from ..allocators import make_allocator
from ..spacecraft import SlewResult, build_spacecraft, simulate_slew
from ..spacecraft.steering import AllocatorSteering
from ..tuning import hypervolume
from .cluster import SLEWS, ClusterReproduceResult, closed_loop_settings
from .compare import (
    CHECKPOINTS,
    FRONTS_FIG,
    REPORT,
    REPRODUCE_SUBFOLDER,
    RESULTS,
    TUNINGS,
    CompareProgress,
    TunedEntry,
    add_to_run,
    default_candidates,
    prepare_folder,
    tune_candidates,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: The slew each chosen point steers (the one that tells allocators apart).
COMPARED_SLEW = "singular_slew"
#: The comparison's sub-folder of a ``reproduce`` run folder (the arms' one).
SUBFOLDER = REPRODUCE_SUBFOLDER


@dataclasses.dataclass(frozen=True, eq=False)
class ClusterCompareEntry(TunedEntry):
    """One candidate: its tuning, its front's hypervolume and its chosen point's slew.

    Attributes
    ----------
    label, allocator, tuning, hypervolume
        As :class:`~overact_pin.pipeline.compare.TunedEntry`.
    slew
        The singular slew steered by the chosen point.
    """

    slew: SlewResult

    def row(self) -> dict[str, Any]:
        """Return the table row: best criteria, chosen point, hypervolume, the slew."""
        r = self.slew
        t = r.slew_time
        return {
            **self.criteria_row(),
            "front_size": int(len(self.front)), "hypervolume_deg_s": float(self.hypervolume),
            "slew_completed": bool(r.completed),
            "slew_time_s": float(t) if math.isfinite(t) else None,
            "slew_final_pointing_error_deg": r.final_error_deg,
            "slew_max_torque_error_Nm": r.max_torque_error,
            "slew_max_gimbal_rate_rad_per_s": r.max_gimbal_rate,
            "slew_rate_limit_fraction": r.saturation_fraction,
            "slew_min_det_aat_h0_6": r.min_det_aat,
        }


@dataclasses.dataclass(frozen=True, eq=False)
class ClusterComparison:
    """Every allocator tuned on the cluster and slewed (see the module docstring).

    Attributes
    ----------
    entries
        One :class:`ClusterCompareEntry` per candidate.
    reference
        The common hypervolume reference (2,) [deg, s].
    generations, population, seed
        The budget and seed of every tuning.
    robot
        ``"cmg_pyramid"``.
    """

    entries: tuple[ClusterCompareEntry, ...]
    reference: FloatArray
    generations: int
    population: int
    seed: int
    robot: str = "cmg_pyramid"

    def table(self) -> list[dict[str, Any]]:
        """Return one row per candidate (:meth:`ClusterCompareEntry.row`)."""
        return [e.row() for e in self.entries]

    def summary(self) -> dict[str, Any]:
        """Return plain data for ``results.json``."""
        return {"robot": self.robot, "generations": self.generations,
                "population": self.population, "seed": self.seed, "slew": COMPARED_SLEW,
                "hypervolume_reference": [float(x) for x in self.reference],
                "allocators": self.table()}

    def markdown(self) -> str:
        """Return the comparison as a Markdown table (for ``report.md``)."""
        lines = ["| allocator | best max dev. [deg] | best mean t_sat [s] | chosen point "
                 "[deg, s] | hypervolume [deg·s] | singular slew: time [s] | final error "
                 "[deg] | max torque error [N m] | at rate limit |", "|" + "---|" * 9]
        for r in self.table():
            t = "not completed" if r["slew_time_s"] is None else f"{r['slew_time_s']:.2f}"
            lines.append(
                f"| {r['label']} | {r['best_max_deviation_deg']:.4g} | "
                f"{r['best_mean_time_to_saturation_s']:.4g} | "
                f"{r['chosen_max_deviation_deg']:.4g}, "
                f"{r['chosen_mean_time_to_saturation_s']:.4g} | {r['hypervolume_deg_s']:.4g} | "
                f"{t} | {r['slew_final_pointing_error_deg']:.3g} | "
                f"{r['slew_max_torque_error_Nm']:.3g} | "
                f"{100 * r['slew_rate_limit_fraction']:.1f} % |")
        ref = ", ".join(f"{x:.4g}" for x in self.reference)
        lines += ["", f"Every allocator tuned by NSGA-II, {self.generations} generations × "
                  f"{self.population} individuals, seed {self.seed}, on the CMG cluster's "
                  f"suite; hypervolumes against the common reference ({ref}) [deg, s]; each "
                  "chosen point steers the slew through the elliptic singularity with the "
                  "run's attitude PD."]
        return "\n".join(lines)

    def plot(self, fig: Figure | None = None) -> Figure:
        """Paper Fig 5 for every allocator (:func:`~overact_pin.plots.plot_pareto_fronts`)."""
        from ..plots import plot_pareto_fronts

        return plot_pareto_fronts(self, fig=fig)


def compare_cluster(result: ClusterReproduceResult, *, workers: int | None = None,
                    resume: bool = True,
                    progress: CompareProgress | None = None) -> ClusterComparison:
    """Tune every candidate on the run's suite and budget, slew each chosen point (module doc).

    Parameters
    ----------
    result
        A cluster run (:func:`~overact_pin.pipeline.cluster.reproduce_cluster`).
    workers
        Local processes of each tuning (default the run's ``[ga] workers``).
    resume
        Continue from the checkpoints of ``compare/`` in the run folder.
    progress
        ``progress(label, generation, generations, info)`` after each generation.

    Returns
    -------
    ClusterComparison

    Raises
    ------
    OutputError
        ``compare/`` of the run folder holds another comparison (``resume=False`` replaces).
    """
    cfg = result.config
    robot = result.robot if result.robot is not None else cfg.robot.build()
    suite = cfg.suite.build(robot, cfg.robot.initial_configuration(robot))
    candidates = default_candidates()
    folder = None
    if result.out is not None:
        settings = {"reproduce": cfg.settings_hash(), "candidates": [c.label for c in candidates],
                    "slew": COMPARED_SLEW}
        folder = prepare_folder(Path(result.out) / SUBFOLDER, settings, resume=resume)
    tunings, fronts, reference = tune_candidates(
        robot, suite, candidates, generations=cfg.ga.generations,
        population=cfg.ga.population, rng=cfg.ga.seed,
        workers=cfg.ga.workers if workers is None else workers, dask=cfg.ga.dask,
        checkpoint_dir=None if folder is None else folder / CHECKPOINTS, resume=resume,
        progress=progress)
    sc = result.spacecraft if result.spacecraft is not None else build_spacecraft()
    opts = closed_loop_settings(cfg.closed_loop)
    entries = []
    for cand, tuning, front in zip(candidates, tunings, fronts, strict=True):
        steer = AllocatorSteering(make_allocator(cand.allocator, robot, params=tuning.chosen))
        steer.name = cand.label
        slew = simulate_slew(sc, steer, SLEWS[COMPARED_SLEW], controller=result.design.controller,
                             **opts)
        entries.append(ClusterCompareEntry(cand.label, cand.allocator, tuning,
                                           hypervolume(front, reference), slew))
    cmp = ClusterComparison(tuple(entries), reference, cfg.ga.generations, cfg.ga.population,
                            cfg.ga.seed)
    if folder is not None and result.out is not None:
        write_cluster_comparison(cmp, folder, Path(result.out))
    return cmp


def write_cluster_comparison(cmp: ClusterComparison, folder: Path, run: Path) -> None:
    """Write the comparison into ``folder`` and add it to the run's results and report."""
    from ..plots import save_figure

    out = ensure_dir(folder)
    atomic_write_json(out / RESULTS, {"comparison": cmp.summary()})
    atomic_write_text(out / REPORT, "# Every allocator tuned on the CMG cluster\n\n"
                      + cmp.markdown() + f"\n\n![fronts]({FRONTS_FIG})\n")
    save_figure(cmp.plot(), out / FRONTS_FIG)
    ensure_dir(out / TUNINGS)
    for e in cmp.entries:
        e.tuning.save(out / TUNINGS / e.label)
        e.slew.save(out / TUNINGS / f"{e.label}_{COMPARED_SLEW}")
    add_to_run(run, cmp.summary(), cmp.markdown())


__all__ = ["COMPARED_SLEW", "SUBFOLDER", "ClusterCompareEntry", "ClusterComparison",
           "compare_cluster", "write_cluster_comparison"]
