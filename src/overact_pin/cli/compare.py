"""``overact-pin compare``: every allocator tuned with the same budget and seed (issue 15).

Reads an optional ``tuning.toml`` (tables ``[robot]``, ``[suite]``, ``[ga]``, as ``tune``);
the command-line options override it. Writes into ``--out`` (its own run folder):
``results.json`` (the comparison table), ``report.md``, ``pareto_fronts.png`` (paper Fig 5
for every allocator), ``tunings/<label>.json`` + ``.npz`` (each tuning and the closed loop of
its chosen point) and ``checkpoints/<label>.ckpt`` (an interrupted run resumes from them).

Example
-------
``overact-pin compare --generations 10 --population 40 --seed 0 --out runs/compare``
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from typing import Any

from ._robot import add_robot_options, robot_options, spec_from_options


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``compare`` sub-command."""
    p = sub.add_parser(
        "compare",
        help="tune every allocator with the same budget and seed; compare their Pareto fronts",
        description="Tune the EKF, DLS (constant and Nakamura), gradient projection, QP and "
                    "SR-dither allocators with NSGA-II on the same manoeuvre suite, budget "
                    "and seed; write the overlaid Pareto fronts, a table (best criteria, "
                    "chosen point, hypervolume, closed loop of the chosen point) into "
                    "results.json and report.md.",
    )
    p.add_argument("--config", default=None, help="tuning.toml (default: every default)")
    p.add_argument("--out", default="compare_run", help="output folder (default: compare_run)")
    p.add_argument("--allocators", default=None, metavar="LABELS",
                   help="comma-separated labels among ekf, dls, dls_nakamura, "
                        "gradient_projection, qp, sr_dither (default: all available)")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes per generation (default: [ga] workers, 1)")
    p.add_argument("--generations", type=int, default=None, help="NSGA-II generations")
    p.add_argument("--population", type=int, default=None, help="individuals per generation")
    p.add_argument("--seed", type=int, default=None, help="seed of the genetic algorithm")
    p.add_argument("--restart", action="store_true",
                   help="ignore (and overwrite) a previous comparison in --out")
    p.add_argument("--no-progress", action="store_true", help="no progress lines")
    add_robot_options(p, "robot (overrides the config's [robot])")
    p.set_defaults(func=run)


def select(labels: str | None) -> list[Any]:
    """Return the candidates named in ``--allocators`` (all available ones for ``None``)."""
    from ..exceptions import UnknownName
    from ..pipeline.compare import default_candidates

    cands = default_candidates()
    if labels is None:
        return cands
    by_label = {c.label: c for c in cands}
    chosen = []
    for label in (s.strip() for s in labels.split(",") if s.strip()):
        if label not in by_label:
            raise UnknownName(f"unknown allocator label {label!r}; valid (available): "
                              f"{', '.join(by_label)}", name=label, valid=list(by_label))
        chosen.append(by_label[label])
    return chosen


def run(args: argparse.Namespace) -> int:
    """Compare, print the table, write the run folder."""
    from ..exceptions import InvalidInput
    from ..pipeline.compare import CHECKPOINTS, compare_allocators, prepare_folder, write_comparison
    from ..pipeline.schema import load_tuning_config

    if args.workers is not None and args.workers < 1:
        raise InvalidInput(f"--workers {args.workers}: expected an integer >= 1",
                           name="workers", value=args.workers)
    cfg = load_tuning_config(args.config)
    overrides = {"generations": args.generations, "population": args.population,
                 "seed": args.seed, "workers": args.workers}
    ga = dataclasses.replace(cfg.ga, **{k: v for k, v in overrides.items() if v is not None})
    spec = spec_from_options(robot_options(args)) if any(
        o is not None for o in robot_options(args)) else cfg.robot
    candidates = select(args.allocators)
    robot = spec.build()
    suite = cfg.suite.build(robot, spec.initial_configuration(robot))
    settings = {"robot": robot.name, "suite": suite.to_dict(), "generations": ga.generations,
                "population": ga.population, "seed": ga.seed,
                "candidates": [c.label for c in candidates]}
    folder = prepare_folder(args.out, settings, resume=not args.restart)

    def progress(label: str, g: int, total: int, info: dict[str, Any]) -> None:
        if not args.no_progress:
            print(f"{label}: generation {g}/{total}, best deviation "
                  f"{info['best_deviation_deg']:.4g} deg", file=sys.stderr, flush=True)

    cmp = compare_allocators(robot, suite, candidates=candidates, generations=ga.generations,
                             population=ga.population, rng=ga.seed, workers=ga.workers,
                             dask=ga.dask, checkpoint_dir=folder / CHECKPOINTS, resume=True,
                             progress=progress)
    write_comparison(cmp, folder)
    print(cmp.markdown())
    print(f"wrote {folder}/results.json, {folder}/report.md, {folder}/pareto_fronts.png")
    return 0
