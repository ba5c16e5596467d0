"""Hot paths of this tree against another tree (e.g. the pre-redesign commit), in one run.

Each tree is timed in its own subprocess (``PYTHONPATH=<tree>/src``); the two alternate for
``--rounds`` rounds so that the load of a shared machine hits both alike. Every figure is the
median over the rounds of a per-round median; the table gives the ratio this/other (< 1.05 is
the redesign's budget: no hot path more than 5 % slower).

Usage::

    python benchmarks/bench_against.py --other /work/wt/base/src [--rounds 5] [--clock cpu]

``--clock cpu`` times with :func:`time.process_time` (CPU time of the benchmark process, its
threads included), which a shared machine's load disturbs far less than wall time.

Measured: the single EKF step (planar arm and Panda), the pseudo-inverse step, a batched EKF step
(B = 1440), ``evaluate_batch`` of one genetic-algorithm generation (40 settings × 36
directions), ``evaluate_open_loop`` of the default suite, a 1 s closed loop (rigid body, RK45)
and ``Robot.kinematics``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

WORKER = r'''
import json, os, statistics, time
import numpy as np
import control
from overact_pin import Robot
from overact_pin.allocators import make_allocator
from overact_pin.allocators.ekf import BatchEKF, EKFParams
from overact_pin.closed_loop import simulate_closed_loop
from overact_pin.maneuvers import ManeuverSuite
from overact_pin.open_loop import evaluate_batch, evaluate_open_loop
from overact_pin.references import Ramp

clock = time.process_time if os.environ.get("BENCH_CLOCK") == "cpu" else time.perf_counter

def med(fn, number, repeat):
    fn()
    runs = []
    for _ in range(repeat):
        t0 = clock()
        for _ in range(number):
            fn()
        runs.append((clock() - t0) / number)
    return statistics.median(runs)

out = {}
planar = Robot.planar_3r()
panda = Robot.from_example_robot_data("panda", "panda_hand_tcp", output="position")
q0 = np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3])
for rname, robot, q in (("planar", planar, q0), ("panda", panda, panda.neutral + 0.3)):
    u = np.full(robot.m, 0.1)
    for name in ("ekf", "pinv"):
        a = make_allocator(name, robot)
        a.reset(q)
        out[f"{name} step, {rname} [us]"] = med(lambda a=a, q=q, u=u: a.step(q, u), 1000, 7) * 1e6
    out[f"Robot.kinematics, {rname} [us]"] = med(lambda r=robot, q=q: r.kinematics(q),
                                                  2000, 7) * 1e6
B = 1440
Q = np.tile(q0, (B, 1)); U = np.tile([0.3, 0.1], (B, 1)); kin = planar.kinematics_batch(Q)
batch = BatchEKF(planar, 0.01, [EKFParams().resolve(planar)] * B, eigenvalues_every_step=False)
batch.reset(Q)
out["BatchEKF step B=1440, planar [ms]"] = med(lambda: batch.step(Q, U, kin), 5, 7) * 1e3
rng = np.random.default_rng(0)
ps = [EKFParams.tied(*(10.0 ** rng.uniform(-8, -1, 6)), n=3, m=2) for _ in range(40)]
suite = ManeuverSuite()
out["evaluate_batch 40x36, planar [ms]"] = med(
    lambda: evaluate_batch(planar, ps, suite), 1, 3) * 1e3
out["evaluate_open_loop ekf, planar [ms]"] = med(
    lambda: evaluate_open_loop(planar, "ekf", suite), 1, 5) * 1e3
K = control.tf([6.56, 13.74], [1, 0])
ramp = Ramp((1.0, 0.0), slope=0.3)
out["closed loop 1 s rigid RK45, planar [ms]"] = med(
    lambda: simulate_closed_loop(planar, "ekf", K, ramp, 1.0, model_error=0.2), 1, 5) * 1e3
print(json.dumps(out))
'''


def run(src: str, clock: str = "wall") -> dict[str, float]:
    env = {**os.environ, "PYTHONPATH": src, "BENCH_CLOCK": clock}
    res = subprocess.run([sys.executable, "-c", WORKER], env=env, capture_output=True,
                         text=True, check=True)
    return dict(json.loads(res.stdout.strip().splitlines()[-1]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--other", required=True, help="src folder of the tree to compare to")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                        help="wall: perf_counter; cpu: process_time, the CPU time of the "
                             "process (all its threads), steadier on a loaded machine")
    args = parser.parse_args()
    this = str(Path(__file__).resolve().parents[1] / "src")
    runs: dict[str, list[dict[str, float]]] = {"this": [], "other": []}
    for r in range(args.rounds):  # alternate which tree goes first
        for label in ("other", "this") if r % 2 == 0 else ("this", "other"):
            runs[label].append(run(args.other if label == "other" else this, args.clock))
    keys = list(runs["this"][0])
    print(f"{'hot path':42s} {'other':>10s} {'this':>10s} {'this/other':>11s}")
    for k in keys:
        o = statistics.median(r[k] for r in runs["other"])
        t = statistics.median(r[k] for r in runs["this"])
        print(f"{k:42s} {o:10.4g} {t:10.4g} {t / o:11.3f}")
    print(f"({args.rounds} alternating rounds, {args.clock} clock; load average "
          f"{os.getloadavg()[0]:.1f})")


if __name__ == "__main__":
    main()
