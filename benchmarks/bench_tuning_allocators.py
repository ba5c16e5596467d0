"""Tuning cost per evaluation of every allocator at the paper's budget (issue 15).

The paper's budget, 10 generations × 40 individuals on the 36-direction suite of the planar
arm, tuned with ``tune_allocator(robot, suite, allocator=name)`` for each contender in turn,
alternating contenders within each repeat (so a change of the machine's load hits all of
them alike). Reported per contender: the median wall and CPU time of a whole tuning and per
evaluated individual (one individual = 36 simulated manoeuvres), and the ratio to the EKF's
median in the same run; with the load average before and after.

Target (issue 15): DLS no slower per evaluation than the EKF (ratio ≤ 1).

With ``--src LABEL=PATH`` (repeatable) every contender runs once per source tree, each tuning
in a fresh subprocess with ``PYTHONPATH=PATH`` (timed inside it, imports excluded): a before /
after comparison in one run, e.g. the QP batch looping over DAQP against the batched box-QP
solver.

Usage: ``python benchmarks/bench_tuning_allocators.py [--repeats R] [--allocators ekf,dls]
[--src before=/tmp/old/src --src after=src]``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

from overact_pin import Robot
from overact_pin.maneuvers import ManeuverSuite
from overact_pin.paper import GA_GENERATIONS, GA_POPULATION
from overact_pin.tuning import tune_allocator

CHILD = """
import json, sys, time
from overact_pin import Robot
from overact_pin.maneuvers import ManeuverSuite
from overact_pin.tuning import tune_allocator
name, generations, population = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
robot, suite = Robot.planar_3r(), ManeuverSuite()
w0, c0 = time.perf_counter(), time.process_time()
tune_allocator(robot, suite, allocator=name, generations=generations, population=population,
               rng=0)
print(json.dumps([time.perf_counter() - w0, time.process_time() - c0]))
"""


def _in_tree(src: str, name: str, generations: int, population: int) -> tuple[float, float]:
    """Wall and CPU time of one tuning in a subprocess running the tree ``src``."""
    env = {**os.environ, "PYTHONPATH": os.path.abspath(src)}
    proc = subprocess.run([sys.executable, "-c", CHILD, name, str(generations), str(population)],
                          env=env, capture_output=True, text=True, cwd="/tmp")
    if proc.returncode:
        raise SystemExit(f"{name} in {src} failed:\n{proc.stderr}")
    wall, cpu = json.loads(proc.stdout.strip().splitlines()[-1])
    return float(wall), float(cpu)


def main() -> None:
    """Run the alternating measurement and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--allocators", default="ekf,dls")
    ap.add_argument("--generations", type=int, default=GA_GENERATIONS)
    ap.add_argument("--population", type=int, default=GA_POPULATION)
    ap.add_argument("--src", action="append", default=[], metavar="LABEL=PATH",
                    help="run every contender in this source tree too (subprocesses)")
    args = ap.parse_args()
    allocators = [s.strip() for s in args.allocators.split(",") if s.strip()]
    trees = dict(item.split("=", 1) for item in args.src)
    names = [f"{a}@{t}" for t in trees for a in allocators] if trees else allocators
    robot = Robot.planar_3r()
    suite = ManeuverSuite()  # 36 directions (spec §3)
    evaluations = args.generations * args.population
    wall: dict[str, list[float]] = {n: [] for n in names}
    cpu: dict[str, list[float]] = {n: [] for n in names}
    if trees:  # compile each tree's kernels (numba's on-disk cache) before timing anything
        for name in names:
            allocator, tree = name.split("@")
            _in_tree(trees[tree], allocator, 1, 4)
    load_before = os.getloadavg()
    for r in range(args.repeats):
        order = names if r % 2 == 0 else names[::-1]
        for name in order:
            if trees:
                allocator, tree = name.split("@")
                w, c = _in_tree(trees[tree], allocator, args.generations, args.population)
                wall[name].append(w)
                cpu[name].append(c)
            else:
                w0, c0 = time.perf_counter(), time.process_time()
                tune_allocator(robot, suite, allocator=name, generations=args.generations,
                               population=args.population, rng=0)
                wall[name].append(time.perf_counter() - w0)
                cpu[name].append(time.process_time() - c0)
            print(f"repeat {r + 1}: {name:20s} wall {wall[name][-1]:7.2f} s, "
                  f"cpu {cpu[name][-1]:7.2f} s", flush=True)
    load_after = os.getloadavg()
    base = names[0]
    print(f"\n{args.generations} generations × {args.population} individuals × "
          f"{suite.n_directions} directions, {args.repeats} repeats (medians)")
    print(f"{'allocator':20s} {'wall [s]':>9s} {'ms/eval':>8s} {'cpu [s]':>8s} "
          f"{'ms/eval':>8s} {'wall ratio':>10s} {'cpu ratio':>9s}  (ratios to {base})")
    for name in names:
        mw, mc = statistics.median(wall[name]), statistics.median(cpu[name])
        bw, bc = statistics.median(wall[base]), statistics.median(cpu[base])
        print(f"{name:20s} {mw:9.2f} {1e3 * mw / evaluations:8.1f} {mc:8.2f} "
              f"{1e3 * mc / evaluations:8.1f} {mw / bw:10.3f} {mc / bc:9.3f}")
    print(f"load average before {load_before[0]:.2f} {load_before[1]:.2f} {load_before[2]:.2f},"
          f" after {load_after[0]:.2f} {load_after[1]:.2f} {load_after[2]:.2f} "
          f"({os.cpu_count()} cores)")


if __name__ == "__main__":
    main()
