"""``overact-pin reproduce``: the paper's whole procedure, resumable.

See :mod:`overact_pin.pipeline`.

Example
-------
``overact-pin reproduce --out overact_pin_out --workers 2``
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import warnings
from typing import Any


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``reproduce`` sub-command."""
    p = sub.add_parser(
        "reproduce",
        help="run the whole procedure: tune, identify, design the PI, validate in closed loop",
        description="Run the paper's procedure on the built-in planar arm (or the robot of "
                    "--config): genetic tuning of the EKF allocator, identification, robust "
                    "H-infinity PI, closed-loop validation; write results.json, report.md and "
                    "the figures of paper Fig 5, 6, 8, 9, 11, 12 into --out. An interrupted run "
                    "resumes from its last finished stage.",
    )
    p.add_argument("--config", default=None, metavar="FILE.toml",
                   help="settings (tables [robot] [suite] [search] [ga] [identification] "
                        "[design] [closed_loop]); default: the paper's")
    p.add_argument("--robot", default=None, metavar="NAME",
                   help="run on this robot instead of the config's: 'planar_3r', "
                        "'cmg_pyramid' (the CMG cluster; its closed loop is the spacecraft's "
                        "slews) or an example-robot-data name (e.g. ur5), loaded with its "
                        "defaults (the tip of the longest chain as end effector)")
    p.add_argument("--fixed-base", action="store_true",
                   help="with --robot: lock a floating root joint (so100, so101)")
    p.add_argument("--out", default="overact_pin_out", metavar="DIR",
                   help="output folder (default: overact_pin_out)")
    p.add_argument("--workers", type=int, default=None,
                   help="workers of the genetic tuning and, on Linux, processes that draw the "
                        "figures; the numbers do not depend on it (default: [ga] workers, 1)")
    p.add_argument("--fast", action="store_true",
                   help="reduced budget (3 generations x 12 individuals; 12 directions unless "
                        "the config sets them) for a quick look")
    p.add_argument("--seed", type=int, default=None, help="seed of the genetic algorithm")
    p.add_argument("--restart", action="store_true",
                   help="replace the run in --out (another command's, or other settings'), "
                        "starting afresh; a folder of files of no run is never written into")
    p.add_argument("--design-method", default=None, metavar="METHOD",
                   help="'small_gain' (the paper's design, default), 'both' (also a PI per axis "
                        "tuned on the coupled 2x2 model, compared side by side) or 'mimo' (as "
                        "'both', and that design drives the closed loop); overrides [design] "
                        "method")
    p.add_argument("--no-progress", action="store_true", help="no progress display")
    p.add_argument("--compare", action="store_true",
                   help="then tune every allocator with the same budget and seed, run each "
                        "chosen point with the designed controller (the PI's ramp; on the CMG "
                        "cluster, the singular slew) (OUT/compare, and a section of "
                        "results.json and report.md)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the pipeline and print the headline numbers."""
    from . import collector

    with collector.imports(args):
        import pymoo.algorithms.moo.nsga2  # noqa: F401 - the tuning's, imported here with the rest

        from ..exceptions import InvalidInput, RunWarning
        from ..kernels.backend import default_backend
        from ..pipeline import ReproduceConfig, reproduce
        from ..robot_spec import RobotSpec

        default_backend()  # imports numba when it is installed

    if args.workers is not None and args.workers < 1:
        raise InvalidInput(f"--workers {args.workers}: expected an integer >= 1",
                           name="workers", value=args.workers)
    cfg = ReproduceConfig.from_toml(args.config) if args.config else ReproduceConfig()
    if args.robot is not None:
        cfg = dataclasses.replace(cfg, robot=RobotSpec.named(args.robot,
                                                             fixed_base=args.fixed_base))
    elif args.fixed_base:
        raise InvalidInput("--fixed-base needs --robot NAME", name="fixed_base", value=True)
    if args.fast:
        fast = ReproduceConfig.fast()
        cfg = dataclasses.replace(cfg, suite=dataclasses.replace(
            cfg.suite, n_directions=(fast.suite.n_directions if cfg.suite.n_directions is None
                                     else cfg.suite.n_directions)),
            ga=dataclasses.replace(cfg.ga, generations=fast.ga.generations,
                                   population=fast.ga.population))
    if args.seed is not None:
        cfg = dataclasses.replace(cfg, ga=dataclasses.replace(cfg.ga, seed=args.seed))
    if args.design_method is not None:
        if cfg.robot.is_cluster:
            raise InvalidInput("--design-method chooses the arms' PI design; the CMG cluster's "
                               "attitude PD has its own", name="design_method",
                               value=args.design_method)
        cfg = dataclasses.replace(cfg, design=dataclasses.replace(cfg.design,
                                                                  method=args.design_method))
    display = _Progress(enabled=not args.no_progress)
    try:
        with warnings.catch_warnings():  # shown below, one line each
            warnings.simplefilter("ignore", RunWarning)
            result = reproduce(cfg, args.out, workers=args.workers, resume=not args.restart,
                               progress=display)
    finally:
        display.close()
    for note in result.warnings:
        print(f"overact-pin reproduce: warning: {note}", file=sys.stderr)
    from ..pipeline.result import ReproduceResult

    arm = isinstance(result, ReproduceResult)  # else the CMG cluster: its slews
    (_print_arm if arm else _print_cluster)(result.summary())
    if args.compare:  # imported only when asked for
        compare: Any
        if arm:
            from ..pipeline.compare import compare_reproduced as compare
        else:
            from ..pipeline.cluster_compare import compare_cluster as compare
        cmp = compare(result, workers=args.workers, resume=not args.restart,
                      progress=None if args.no_progress else _compare_progress)
        print(cmp.markdown())
    print(f"wrote {args.out}/results.json, {args.out}/report.md and the figures")
    return 0


def _print_chosen(s: dict[str, Any]) -> None:
    """Print the robot and the chosen allocator's open-loop criteria (both kinds of run)."""
    o = s["open_loop"]["chosen"]
    print(f"robot: {s['robot']}")
    print(f"chosen allocator: max deviation {o['max_deviation_deg']:.3f} deg, mean time to "
          f"saturation {o['mean_time_to_saturation_s']:.3f} s")


def _print_arm(s: dict[str, Any]) -> None:
    """Print the arm run's headline numbers: tuning, identification, PI, the closed loop."""
    d, i, c = s["design"], s["identification"], s["closed_loop"]
    _print_chosen(s)
    print(f"identified: t1 in [{i['t1_bounds_per_s'][0]:.4g}, {i['t1_bounds_per_s'][1]:.4g}] "
          f"1/s, t2 in [{i['t2_bounds_per_s'][0]:.4g}, {i['t2_bounds_per_s'][1]:.4g}] 1/s, "
          f"c_max = {d['c_max_used']:.4g}")
    print(f"PI: K(s) = {d['kp']:.4g} + {d['ki_per_s']:.4g}/s  (paper: 6.56 + 13.74/s), "
          f"||S/S_des|| = {d['gamma_perf']:.4f}, ||T_c|| = {d['gamma_coupling']:.4f} "
          f"< {d['coupling_bound']:.4f}")
    print(f"closed loop on direction {c['direction_index']}: max path deviation "
          f"{c['max_path_deviation_closed_m']:.4g} m (open loop "
          f"{c['max_path_deviation_open_m']:.4g} m)")


def _print_cluster(s: dict[str, Any]) -> None:
    """Print the cluster run's headline numbers: tuning, identification, PD, the slews."""
    i, d = s["identification"], s["design"]
    _print_chosen(s)
    print(f"identified (allocator + gimbal loops): t1 in [{i['t1_bounds_per_s'][0]:.4g}, "
          f"{i['t1_bounds_per_s'][1]:.4g}] 1/s, t2 in [{i['t2_bounds_per_s'][0]:.4g}, "
          f"{i['t2_bounds_per_s'][1]:.4g}] 1/s, c_max = {d['c_max_used']:.4g}")
    print(f"attitude PD: kp_hat = {d['kp_hat_per_s2']:.4g} 1/s^2, kd_hat = "
          f"{d['kd_hat_per_s']:.4g} 1/s, gamma = {d['gamma']:.4f}, coupling "
          f"{d['coupling']:.3g}, margins {d['margins']:.3g}")
    for name, sl in s["closed_loop"]["slews"].items():
        cells = []
        for law, r in sl["laws"].items():
            t = r["slew_time_s"]
            cells.append(f"{law} {f'{t:.2f} s' if t is not None else 'not completed'}")
        print(f"{name}: " + ", ".join(cells))


def _compare_progress(label: str, g: int, total: int, info: dict[str, Any]) -> None:
    print(f"compare {label}: generation {g}/{total}", file=sys.stderr, flush=True)


class _Progress:
    """Stage lines on stderr and a progress bar over the genetic generations."""

    def __init__(self, *, enabled: bool) -> None:
        from ..pipeline.run import STAGES  # not at import: `overact-pin --help` stays fast

        self.enabled = enabled
        self.stages = STAGES
        self.bar: Any = None

    def __call__(self, stage: str, info: dict[str, Any]) -> None:
        if not self.enabled:
            return
        event = info.get("event")
        stages = self.stages
        label = f"[{stages.index(stage) + 1}/{len(stages)}] {stage}" if stage in stages \
            else stage  # the MIMO design's two stages go unnumbered
        if event == "generation":
            if self.bar is None:
                from tqdm import tqdm

                # opened once a generation is done: that one (or a resumed run's) is the
                # bar's start, not one generation done in no time
                self.bar = tqdm(total=info["generations"], desc=label, unit="gen",
                                initial=info["generation"], file=sys.stderr, leave=False)
            self.bar.n = info["generation"]
            self.bar.refresh()
            return
        if event == "start":
            print(f"{label} ...", file=sys.stderr, flush=True)
        elif event == "done":
            self.close()
            seconds = info.get("seconds")
            tail = f" ({seconds:.1f} s)" if seconds is not None else ""
            print(f"{label} done{tail}", file=sys.stderr, flush=True)
        elif event == "loaded":
            print(f"{label}: loaded from the previous run", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None
