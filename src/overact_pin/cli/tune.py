"""``overact-pin tune``: tune the EKF allocator with NSGA-II on the manoeuvre suite (paper §3).

Reads an optional ``tuning.toml`` (:class:`~overact_pin.pipeline.schema.TuningConfig`: tables
``[robot]``, ``[suite]``, ``[search]``, ``[ga]``; a typo in a key is an error naming the valid
keys); command-line options override it. Writes into ``--out``:

- ``tuning.json`` + ``tuning.npz``: the :class:`~overact_pin.tuning.TuningResult` (every
  individual, the Pareto front, the chosen design point);
- ``pareto.png``: paper Fig 5 (all individuals, the front, the chosen point);
- ``open_loop.json`` + ``.npz`` and ``chosen_directions.png``: the open loop of the chosen
  point (paper Fig 6), which ``overact-pin identify OUT`` reads;
- ``tuning.toml``: the effective configuration (with the overrides), so the folder describes
  its run;
- ``checkpoint.ckpt``: the state after the last generation (``--resume`` continues from it);
- ``overact_pin_run.json``: the run marker (:mod:`overact_pin.pipeline.marker`).

``--out`` must be empty or the folder of a ``tune`` run with the same settings (``--resume``
continues it); ``--force`` replaces another run there. Everything (robot, suite, search space)
is checked before the folder is created.

Example
-------
``overact-pin tune --config tuning.toml --out runs/tune --workers 2``
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Callable
from typing import Any

from ._robot import add_robot_options, robot_options, spec_from_options

#: File names written by the command.
RESULT = "tuning"
PARETO_FIG = "pareto.png"
DIRECTIONS_FIG = "chosen_directions.png"
OPEN_LOOP = "open_loop"
CONFIG_COPY = "tuning.toml"
CHECKPOINT = "checkpoint.ckpt"
#: Everything the command may write (recorded in the run marker).
FILES = (f"{RESULT}.json", f"{RESULT}.npz", PARETO_FIG, DIRECTIONS_FIG, f"{OPEN_LOOP}.json",
         f"{OPEN_LOOP}.npz", CONFIG_COPY, CHECKPOINT)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``tune`` sub-command."""
    p = sub.add_parser(
        "tune",
        help="tune the EKF allocator's covariances with NSGA-II (paper Fig 4-6)",
        description="Tune the EKF allocator's Qd and Rd diagonals with NSGA-II on the open-loop "
                    "manoeuvre suite (max deviation, mean time to saturation); write "
                    "tuning.json, pareto.png and chosen_directions.png.",
    )
    p.add_argument("--config", default=None, help="tuning.toml (default: every default)")
    p.add_argument("--out", default="tuning_run", help="output folder (default: tuning_run)")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes per generation (default: [ga] workers, 1)")
    p.add_argument("--dask", default=None, metavar="ADDRESS",
                   help="evaluate on a dask.distributed scheduler at ADDRESS instead")
    p.add_argument("--resume", action="store_true",
                   help="continue an interrupted run from OUT/checkpoint.ckpt")
    p.add_argument("--force", action="store_true",
                   help="replace the run in --out (another command's, or other settings')")
    p.add_argument("--generations", type=int, default=None, help="NSGA-II generations")
    p.add_argument("--population", type=int, default=None, help="individuals per generation")
    p.add_argument("--seed", type=int, default=None, help="seed of the genetic algorithm")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_robot_options(p, "robot (overrides the config's [robot])")
    p.set_defaults(func=run)


def effective_config(args: argparse.Namespace) -> Any:
    """Return the :class:`~overact_pin.pipeline.TuningConfig` of the file with CLI overrides."""
    from ..pipeline.schema import load_tuning_config

    cfg = load_tuning_config(args.config)
    ga = cfg.ga
    overrides = {"generations": args.generations, "population": args.population,
                 "seed": args.seed, "workers": args.workers, "dask": args.dask}
    ga = dataclasses.replace(ga, **{k: v for k, v in overrides.items() if v is not None})
    robot = cfg.robot
    if any(o is not None for o in robot_options(args)):
        robot = spec_from_options(robot_options(args))
    return dataclasses.replace(cfg, ga=ga, robot=robot)


def run(args: argparse.Namespace) -> int:
    """Tune, print the summary, write the result, the figures and the effective config."""
    from .._io import atomic_write_text
    from ..config import dump_toml
    from ..exceptions import CheckpointError
    from ..open_loop import evaluate_open_loop
    from ..pipeline.marker import claim
    from ..plots import save_figure
    from ..tuning import SearchSpace, tune_allocator

    cfg = effective_config(args)
    robot = cfg.robot.build()  # everything is checked before the folder is touched
    suite = cfg.suite.build(robot, cfg.robot.initial_configuration(robot))
    space = SearchSpace.default(robot, form=cfg.search.form, decades=cfg.search.decades,
                                bounds=cfg.search.bounds)
    space.check_robot(robot)
    out = claim(args.out, "tune", cfg.settings_hash(), files=FILES, overwrite=args.force)
    if not args.resume and (out / CHECKPOINT).exists():
        (out / CHECKPOINT).unlink()  # this run starts afresh (same settings: same numbers)

    def write_config() -> None:  # once the run has a checkpoint to resume (not on bad input)
        atomic_write_text(out / CONFIG_COPY, dump_toml(cfg))
    print(f"tuning the EKF allocator on {robot.name} (n = {robot.n}, m = {robot.m}): "
          f"{cfg.ga.generations} generations × {cfg.ga.population} individuals × "
          f"{suite.n_directions} directions, {space.size} genes ({space.form}), "
          + (f"dask at {cfg.ga.dask}" if cfg.ga.dask else f"{cfg.ga.workers} worker(s)"))
    bar = _ProgressBar(cfg.ga.generations, enabled=not args.no_progress,
                       on_first=write_config)
    try:
        result = tune_allocator(
            robot, suite, space, generations=cfg.ga.generations, population=cfg.ga.population,
            rng=cfg.ga.seed, workers=cfg.ga.workers, dask=cfg.ga.dask,
            checkpoint=out / CHECKPOINT, resume=args.resume, progress=bar,
        )
    except CheckpointError as e:  # the CLI's way to start afresh
        bar.close()
        raise CheckpointError(e.message.replace("run without resume", "run without --resume"),
                              **e.data) from e
    except KeyboardInterrupt:
        bar.close()
        if (out / CHECKPOINT).exists():
            print(f"interrupted: the last finished generation is in {out / CHECKPOINT}; "
                  "continue with the same options and --resume")
        raise
    bar.close()
    write_config()
    json_path = result.save(out / RESULT)
    save_figure(result.plot(), out / PARETO_FIG)
    untuned = evaluate_open_loop(robot, space.base, suite)
    lines = [f"evaluated {len(result.individuals)} individuals, "
             f"{int(result.individuals.feasible.sum())} feasible, Pareto front of "
             f"{len(result.front_index)}",
             f"untuned default (spec §2): max deviation {untuned.max_deviation_deg:.3f} deg, "
             f"mean time to saturation {untuned.mean_time_to_saturation:.3f} s"]
    written = [str(json_path), str(out / PARETO_FIG)]
    if result.chosen_index >= 0:
        chosen = evaluate_open_loop(robot, result.chosen, suite)
        chosen.save(out / OPEN_LOOP)
        save_figure(chosen.plot(), out / DIRECTIONS_FIG)
        written += [str(out / (OPEN_LOOP + ".json")), str(out / DIRECTIONS_FIG)]
        lines.append(f"chosen design point: max deviation {chosen.max_deviation_deg:.3f} deg, "
                     f"mean time to saturation {chosen.mean_time_to_saturation:.3f} s, "
                     f"feasible {chosen.feasible}")
        for name in ("qd", "rd"):  # the EKF's diagonals
            values = getattr(result.chosen, name, None) or ()
            lines.append(f"  {name} = " + ", ".join(f"{v:.4g}" for v in values))
    else:
        lines.append("no feasible individual: no design point chosen (widen the search space)")
    print("\n".join(lines))
    print(f"wrote {', '.join(written)}, {out / CONFIG_COPY}")
    return 0


class _ProgressBar:
    """tqdm bar fed by the tuner's ``progress(generation, generations, info)`` callback."""

    def __init__(self, total: int, *, enabled: bool,
                 on_first: Callable[[], None] | None = None) -> None:
        self._bar: Any = None
        self._total, self._enabled = total, enabled
        self._on_first = on_first

    def __call__(self, generation: int, generations: int, info: dict[str, Any]) -> None:
        if self._on_first is not None:
            self._on_first()
            self._on_first = None
        if not self._enabled:
            return
        if self._bar is None:  # opened at the first generation: a refused run draws no bar
            from tqdm import tqdm

            # that generation (or a resumed run's) is the bar's start: its rate counts the rest
            self._bar = tqdm(total=self._total, unit="gen", desc="NSGA-II", dynamic_ncols=True,
                             initial=generation)
        self._bar.n = generation
        self._bar.set_postfix(best_dev=f"{info['best_deviation_deg']:.3g}°",
                              feasible=f"{info['feasible']}/{info['evaluated']}",
                              front=info["front_size"], refresh=False)
        self._bar.refresh()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
