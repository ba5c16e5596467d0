"""Wall time of the whole procedure, ``overact-pin reproduce`` at the paper's budget (script).

Run: ``python benchmarks/bench_reproduce.py [--repeat 3] [--workers 2]``

Each repeat runs :func:`overact_pin.reproduce` with the paper's settings (10 generations × 40
individuals × 36 directions, planar arm) into a fresh temporary folder, with 1 and with
``--workers`` processes in turn (so machine load affects both alike), and prints the median
wall time per stage and in total, and the ratio of the two. Target (Stage 5 issue): the full
``reproduce`` ≤ 60 s with 2 workers on the 2-core machine.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

from overact_pin import ReproduceConfig, reproduce
from overact_pin.pipeline import STAGES

TARGET_S = 60.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    counts = sorted({1, args.workers})
    totals: dict[int, list[float]] = {w: [] for w in counts}
    stages: dict[int, dict[str, list[float]]] = {w: {s: [] for s in STAGES} for w in counts}
    for _ in range(args.repeat):
        for w in counts:
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                result = reproduce(ReproduceConfig(), os.path.join(tmp, "out"), workers=w)
                totals[w].append(time.perf_counter() - t0)
            for s in STAGES:
                stages[w][s].append(result.timings[s])
    print(f"reproduce, paper budget, planar arm; {args.repeat} repeats; load average "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(f"{'stage [s]':16s}" + "".join(f"{f'{w} worker(s)':>14s}" for w in counts))
    for s in STAGES:
        print(f"{s:16s}" + "".join(f"{statistics.median(stages[w][s]):14.2f}" for w in counts))
    print(f"{'total (wall)':16s}" + "".join(f"{statistics.median(totals[w]):14.2f}"
                                            for w in counts))
    if len(counts) == 2:
        ratio = statistics.median(a / b for a, b in zip(totals[1], totals[args.workers],
                                                        strict=True))
        print(f"speed-up of {args.workers} workers over 1: {ratio:.2f}x")
    best = statistics.median(totals[args.workers])
    print(f"target <= {TARGET_S:g} s with {args.workers} workers: "
          f"{'met' if best <= TARGET_S else 'MISSED'} ({best:.1f} s)")


if __name__ == "__main__":
    main()
