"""Wall time of the whole procedure, ``overact-pin reproduce`` at the paper's budget (script).

Run: ``python benchmarks/bench_reproduce.py [--repeat 3] [--workers 2] [--record]``

Each repeat runs :func:`overact_pin.reproduce` with the paper's settings (10 generations × 40
individuals × 36 directions, planar arm) into a fresh temporary folder, with 1 and with
``--workers`` processes in turn (so machine load affects both alike), and prints the median
wall time per stage and in total, and the ratio of the two. Target (Stage 5 issue): the full
``reproduce`` ≤ 60 s with 2 workers on the 2-core machine.

``--record`` also writes the figures, the load average and the machine's core count to
``benchmarks/records/bench_reproduce.json`` (atomically); the README's sentence on how long
the run takes is :func:`readme_sentence` of that record, which ``tests/test_readme_timing.py``
checks.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from overact_pin import ReproduceConfig, __version__, reproduce
from overact_pin.paper import GA_GENERATIONS, GA_POPULATION
from overact_pin.pipeline import STAGES

TARGET_S = 60.0
RECORD = Path(__file__).resolve().parent / "records" / "bench_reproduce.json"


def readme_sentence(record: dict[str, Any]) -> str:
    """Return the README's sentence on the run time, from a record of ``--record``.

    Example
    -------
    >>> readme_sentence({"workers": 2, "repeats": 3, "cpu_count": 2, "load_average": [1.5],
    ...                  "total_wall_s": {"2": 21.4}})[:48]
    'The whole run took 21 s with `--workers 2` (medi'
    """
    w = str(record["workers"])
    return (f"The whole run took {record['total_wall_s'][w]:.0f} s with `--workers {w}` "
            f"(median of {record['repeats']} runs on a {record['cpu_count']}-core machine, "
            f"1-minute load average {record['load_average'][0]:.1f} when they ended; "
            "`python benchmarks/bench_reproduce.py --record` measures it again).")


def _write_record(record: dict[str, Any]) -> None:
    RECORD.parent.mkdir(exist_ok=True)
    tmp = RECORD.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    os.replace(tmp, RECORD)


def main() -> None:
    """Run the alternating measurement, print the table (and write the record)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--record", action="store_true",
                        help=f"write the figures to {RECORD.relative_to(RECORD.parents[2])}")
    args = parser.parse_args()
    counts = sorted({1, args.workers})
    totals: dict[int, list[float]] = {w: [] for w in counts}
    stages: dict[int, dict[str, list[float]]] = {w: {s: [] for s in STAGES} for w in counts}
    load_before = os.getloadavg()
    for _ in range(args.repeat):
        for w in counts:
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                result = reproduce(ReproduceConfig(), os.path.join(tmp, "out"), workers=w)
                totals[w].append(time.perf_counter() - t0)
            for s in STAGES:
                stages[w][s].append(result.timings[s])
    load = os.getloadavg()
    print(f"reproduce, paper budget, planar arm; {args.repeat} repeats; load average "
          f"{load[0]:.2f} on {os.cpu_count()} cores")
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
    if args.record:
        record = {
            "benchmark": "benchmarks/bench_reproduce.py",
            "date_utc": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
            "overact_pin": __version__, "python": platform.python_version(),
            "budget": {"generations": GA_GENERATIONS, "population": GA_POPULATION,
                       "directions": len(result.open_loop.directions)},
            "repeats": args.repeat, "workers": args.workers, "cpu_count": os.cpu_count(),
            "load_average": list(load), "load_average_before": list(load_before),
            "total_wall_s": {str(w): statistics.median(totals[w]) for w in counts},
            "stage_wall_s": {str(w): {s: statistics.median(stages[w][s]) for s in STAGES}
                             for w in counts},
        }
        _write_record(record)
        print(f"recorded in {RECORD}; README sentence:\n{readme_sentence(record)}")


if __name__ == "__main__":
    main()
