"""Hot paths of two source trees in one run, alternating them (the machine's load hits both).

Usage: ``python benchmarks/compare_trees.py BASE_SRC NEW_SRC [--rounds 3]``

Each round runs, for each tree in turn, a fresh subprocess with ``PYTHONPATH`` set to that
tree which times: the batched evaluation of one generation (40 individuals x 36 directions,
median of 3), ``synthesize_pi`` on bench_hinf's box (3 x 3 grid, 2000 frequencies, median of
3), ``synthesize_pi`` on the box and c_max the seed-0 full-budget run identifies (the design
stage's problem, tests/data/reproduce_seed0.json; median of 3), and the paper's ``reproduce``
with 2 workers (its tuning stage is the full tuning budget). The two ``synthesize_pi`` rows are
also timed in CPU seconds of the process (``time.process_time``: less sensitive to the other
processes on the machine than the wall time). It prints the median over rounds of each time
and the ratio new / base.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

CHILD = r"""
import json, os, statistics, tempfile, time
import numpy as np
from overact_pin import ReproduceConfig, Robot, reproduce
from overact_pin import hinf
from overact_pin.maneuvers import ManeuverSuite
from overact_pin.open_loop import evaluate_batch
from overact_pin.tuning import SearchSpace

def med(fn, k=3, clock=time.perf_counter):
    ts = []
    for _ in range(k):
        t0 = clock(); fn(); ts.append(clock() - t0)
    return statistics.median(ts)

robot, suite = Robot.planar_3r(), ManeuverSuite()
space = SearchSpace.default(robot)
genes = np.random.default_rng(0).uniform(space.lower, space.upper, (40, space.size))
params = [space.to_params(g) for g in genes]
out = {"evaluate_batch, 1 generation (40 x 36)": med(lambda: evaluate_batch(robot, params,
                                                                            suite))}
bench = lambda: hinf.synthesize_pi((8.0, 12.0), (8.0, 12.0), 0.66, grid=(3, 3), n_freq=2000)
out["synthesize_pi, 3x3 grid, 2000 freq"] = med(bench)
out["  the same, CPU time"] = med(bench, clock=time.process_time)
ident = json.load(open(os.environ["COMPARE_TREES_REFERENCE"]))["full"]["identification"]
box = (ident["t1_bounds_per_s"], ident["t2_bounds_per_s"], ident["c_max"])
design = lambda: hinf.synthesize_pi(*box)
out["synthesize_pi, seed-0 identified box (design stage)"] = med(design)
out["  the design-stage problem, CPU time"] = med(design, clock=time.process_time)
with tempfile.TemporaryDirectory() as tmp:
    t0 = time.perf_counter()
    res = reproduce(ReproduceConfig(), os.path.join(tmp, "out"), workers=2)
    out["reproduce, paper budget, 2 workers (total)"] = time.perf_counter() - t0
    out["  tuning stage: full budget, 2 workers"] = res.timings["tuning"]
    out["  design stage (synthesize_pi + exact check)"] = res.timings["design"]
print(json.dumps(out))
"""


REFERENCE = Path(__file__).resolve().parents[1] / "tests" / "data" / "reproduce_seed0.json"


def run(src: str) -> dict[str, float]:
    env = {**os.environ, "PYTHONPATH": src, "COMPARE_TREES_REFERENCE": str(REFERENCE)}
    proc = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True,
                          text=True, check=True, cwd="/tmp")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("base")
    parser.add_argument("new")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    times: dict[str, dict[str, list[float]]] = {"base": {}, "new": {}}
    print(f"load average at the start {os.getloadavg()[0]:.2f}", flush=True)
    for r in range(args.rounds):
        for label, src in (("base", args.base), ("new", args.new)) if r % 2 == 0 else (
                ("new", args.new), ("base", args.base)):
            for k, v in run(src).items():
                times[label].setdefault(k, []).append(v)
    print(f"{args.rounds} rounds, alternating; load average {os.getloadavg()[0]:.2f} on "
          f"{os.cpu_count()} cores")
    print(f"{'hot path [s]':52s}{'base':>9s}{'new':>9s}{'new/base':>10s}")
    for k in times["base"]:
        b, n = statistics.median(times["base"][k]), statistics.median(times["new"][k])
        ratios = [x / y for x, y in zip(times["new"][k], times["base"][k], strict=True)]
        print(f"{k:52s}{b:9.3f}{n:9.3f}{statistics.median(ratios):10.3f}  per round: "
              + ", ".join(f"{x:.3f}" for x in ratios))


if __name__ == "__main__":
    main()
