"""Wall time of the paper's tuning budget (10 generations × 40 individuals × 36 directions).

Measured in one run on the planar arm:

1. the full budget with ``tune_allocator(workers=1)`` and ``workers=2`` (median of
   ``--repeats`` runs each; both give the same result, checked);
2. the per-simulation reference loop (``evaluate_open_loop(method="reference")``) on a sample of
   the run's individuals, scaled to the 400 individuals of the budget, against the batched
   evaluation of the same sample (median of 3 repeats);
3. a profile of one generation (40 individuals × 36 directions = 1440 rows, up to 500 steps):
   the time spent in the robot's batched kinematics, the allocator (EKF step, its monitor,
   building the batch) and the simulation loop itself.

Targets (Stage 3 issue): batched ≥ 8× faster than the reference loop; the full budget ≤ 10 s
with 2 workers on a 2-core machine.

Usage: ``python benchmarks/bench_tuning.py [--repeats R] [--sample S]``
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import statistics
import time

import numpy as np

from overact_pin import Robot
from overact_pin.maneuvers import ManeuverSuite
from overact_pin.open_loop import evaluate_batch, evaluate_open_loop
from overact_pin.tuning import SearchSpace, tune_allocator


def _timed(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def _profile_generation(robot, suite, params):
    """Seconds spent per component while evaluating ``params`` (one generation) under cProfile."""
    prof = cProfile.Profile()
    prof.enable()
    evaluate_batch(robot, params, suite)
    prof.disable()
    stats = pstats.Stats(prof).stats  # {(file, line, name): (cc, ncalls, tottime, cumtime, ..)}

    def cum(file_part, name):
        return sum(v[3] for k, v in stats.items() if file_part in k[0] and k[2] == name)

    total = cum("overact_pin/open_loop.py", "evaluate_batch")
    step = cum("allocators/ekf.py", "step")
    eig = cum("numpy", "eigvalsh")
    solve = cum("numpy", "solve")
    rows = {
        "robot.kinematics_batch": cum("overact_pin/robot/model.py", "kinematics_batch"),
        "EKF BatchEKF.step": step,
        "  of which eigvalsh of P every step (monitor)": eig,
        "  of which linalg.solve (Kalman gain)": solve,
        "  of which the rest of the EKF update": step - eig - solve,
        "EKF BatchEKF.monitor (copies)": cum("allocators/ekf.py", "monitor"),
        "Allocator.batched (resolves every row's params)": cum("allocators/base.py", "batched"),
        "BatchAllocator.keep (drop finished rows)": cum("allocators/base.py", "keep"),
    }
    top = sum(v for k, v in rows.items() if not k.startswith("  "))
    rows["simulation loop (open_loop.py) and the rest"] = max(0.0, total - top)
    n_steps = sum(v[1] for k, v in stats.items()
                  if "overact_pin/robot/model.py" in k[0] and k[2] == "kinematics_batch")
    return total, rows, n_steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=1,
                        help="repeats of each full-budget run (median), default 1")
    parser.add_argument("--sample", type=int, default=4,
                        help="individuals in the reference-loop sample, default 4")
    args = parser.parse_args()

    robot = Robot.planar_3r()
    suite = ManeuverSuite()  # paper §3.1: N = 36, V = 1 m/s, T_max = 5 s
    space = SearchSpace.default(robot)
    budget = {"generations": 10, "population": 40, "rng": 0}
    n_individuals = budget["generations"] * budget["population"]
    print(f"overact_pin tuning benchmark: planar arm, {budget['generations']} generations x "
          f"{budget['population']} individuals x {suite.n_directions} directions, "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}")

    t1, res1 = _timed(lambda: tune_allocator(robot, suite, space, **budget, workers=1),
                      args.repeats)
    t2, res2 = _timed(lambda: tune_allocator(robot, suite, space, **budget, workers=2),
                      args.repeats)
    same = (np.array_equal(res1.individuals.genes, res2.individuals.genes)
            and np.array_equal(res1.individuals.criteria, res2.individuals.criteria))

    pick = np.random.default_rng(1).choice(n_individuals, size=args.sample, replace=False)
    params = [space.to_params(res1.individuals.genes[i]) for i in pick]
    t_ref, _ = _timed(lambda: [evaluate_open_loop(robot, p, suite, method="reference")
                               for p in params], 3)
    t_bat, _ = _timed(lambda: evaluate_batch(robot, params, suite), 3)
    ref_scaled = t_ref / args.sample * n_individuals

    bat_scaled = t_bat / args.sample * n_individuals
    table = [
        (f"reference loop, {args.sample} individuals scaled to {n_individuals}", ref_scaled),
        (f"batched, the same {args.sample} individuals scaled to {n_individuals}", bat_scaled),
        (f"full budget, batched, 1 worker (median of {args.repeats})", t1),
        (f"full budget, batched, 2 workers (median of {args.repeats})", t2),
    ]
    print()
    print(f"{'measurement':58s} {'time [s]':>9s} {'speed-up':>9s}")
    print("-" * 78)
    for name, t in table:
        print(f"{name:58s} {t:9.2f} {ref_scaled / t:9.2f}")
    print(f"2 workers vs 1 worker: x{t1 / t2:.2f}; identical results: {same}")
    print(f"targets: batched >= 8x the reference loop: {ref_scaled / t1:.1f}x "
          f"({'met' if ref_scaled / t1 >= 8 else 'NOT met'}); full budget <= 10 s with 2 "
          f"workers: {t2:.1f} s ({'met' if t2 <= 10 else 'NOT met'})")

    gen1 = res1.individuals.genes[res1.individuals.generation == 1]
    gen10 = res1.individuals.genes[res1.individuals.generation == budget["generations"]]
    for label, genes in (("generation 1 (random)", gen1), ("generation 10", gen10)):
        total, rows, steps = _profile_generation(robot, suite,
                                                 [space.to_params(g) for g in genes])
        print()
        print(f"profile of {label}: {len(genes)} x {suite.n_directions} = "
              f"{len(genes) * suite.n_directions} rows, {steps} kinematics calls (steps), "
              f"{total:.2f} s under cProfile")
        for name, t in rows.items():
            print(f"  {name:52s} {t:7.2f} s {100 * t / total:5.1f} %")


if __name__ == "__main__":
    main()
