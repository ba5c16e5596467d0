"""Wall time of the whole procedure, ``overact-pin reproduce`` at the paper's budget (script).

Run: ``python benchmarks/bench_reproduce.py [--repeat 3] [--workers 2] [--cli] [--record]``

Each repeat runs :func:`overact_pin.reproduce` with the paper's settings (10 generations × 40
individuals × 36 directions, planar arm) into a fresh temporary folder, with 1 and with
``--workers`` processes in turn (so machine load affects both alike), and prints the median
wall time per stage and in total, the time of writing the figures and reports (the total less
the stages), the CPU time of this process (every thread; the machine is shared, so CPU time
is steadier than wall time), and the ratio of the two. Target (Stage 5 issue): the full
``reproduce`` ≤ 60 s with 2 workers on the 2-core machine.

``--cli`` also runs, in each repeat, the command a user types,
``overact-pin reproduce --out DIR --workers W`` (a fresh process: its imports and the load of
the compiled kernels from numba's cache are timed too; issue 16's target is ≤ 5 s with 2
workers and a warm cache), and prints its median wall and CPU time. It first compiles the
package's modules to bytecode, as ``pip install`` does (:func:`compile_bytecode`).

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
import resource
import statistics
import subprocess
import sys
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
    ...                  "total_wall_s": {"2": 21.43}})[:50]
    'The whole run took 21.4 s with `--workers 2` (medi'
    """
    w = str(record["workers"])
    return (f"The whole run took {record['total_wall_s'][w]:.1f} s with `--workers {w}` "
            f"(median of {record['repeats']} runs on a {record['cpu_count']}-core machine, "
            f"1-minute load average {record['load_average'][0]:.1f} when they ended; "
            "`python benchmarks/bench_reproduce.py --record` measures it again)"
            + (f"; the command itself, `overact-pin reproduce --workers {w}` in a fresh process "
               f"(its imports and numba's cache load included), took {record['cli_wall_s']:.1f} s."
               if "cli_wall_s" in record else "."))


def _write_record(record: dict[str, Any]) -> None:
    RECORD.parent.mkdir(exist_ok=True)
    tmp = RECORD.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    os.replace(tmp, RECORD)


def compile_bytecode() -> bool:
    """Compile the package's modules to bytecode, as ``pip install`` does; return success.

    An editable install run with ``PYTHONDONTWRITEBYTECODE`` (this machine's environment sets
    it) would otherwise compile every module of the package from source in every fresh
    process (about 0.2 s), which a user's installed copy does not.
    """
    import compileall

    import overact_pin

    return bool(compileall.compile_dir(Path(overact_pin.__file__).parent, quiet=2))


def cli_run(out: str, workers: int) -> tuple[float, float]:
    """Run ``overact-pin reproduce --out OUT --workers W`` in a fresh process: (wall, CPU) [s].

    The CPU time is the command's and its children's (the processes that draw figures).
    """
    cmd = [sys.executable, "-m", "overact_pin.cli", "reproduce", "--out", out,
           "--workers", str(workers), "--no-progress"]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _children_cpu() -> float:
    """CPU time [s] of this process's ended children (user + system)."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def main() -> None:
    """Run the alternating measurement, print the table (and write the record)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--cli", action="store_true",
                        help="also time the command `overact-pin reproduce` in a fresh process")
    parser.add_argument("--record", action="store_true",
                        help=f"write the figures to {RECORD.relative_to(RECORD.parents[2])}")
    args = parser.parse_args()
    counts = sorted({1, args.workers})
    totals: dict[int, list[float]] = {w: [] for w in counts}
    cpus: dict[int, list[float]] = {w: [] for w in counts}
    outputs: dict[int, list[float]] = {w: [] for w in counts}  # figures, results.json, report
    cli: dict[str, list[float]] = {"wall": [], "cpu": []}
    stages: dict[int, dict[str, list[float]]] = {w: {s: [] for s in STAGES} for w in counts}
    compiled = compile_bytecode() if args.cli else None
    load_before = os.getloadavg()
    for _ in range(args.repeat):
        for w in counts:
            with tempfile.TemporaryDirectory() as tmp:
                t0, c0, k0 = time.perf_counter(), time.process_time(), _children_cpu()
                result = reproduce(ReproduceConfig(), os.path.join(tmp, "out"), workers=w)
                totals[w].append(time.perf_counter() - t0)
                # this process's threads and the children that drew figures
                cpus[w].append(time.process_time() - c0 + _children_cpu() - k0)
            for s in STAGES:
                stages[w][s].append(result.timings[s])
            outputs[w].append(totals[w][-1] - sum(result.timings[s] for s in STAGES))
        if args.cli:
            with tempfile.TemporaryDirectory() as tmp:
                wall, cpu = cli_run(os.path.join(tmp, "out"), args.workers)
            cli["wall"].append(wall)
            cli["cpu"].append(cpu)
    load = os.getloadavg()
    print(f"reproduce, paper budget, planar arm; {args.repeat} repeats; load average "
          f"{load[0]:.2f} on {os.cpu_count()} cores")
    print(f"{'stage [s]':16s}" + "".join(f"{f'{w} worker(s)':>14s}" for w in counts))
    for s in STAGES:
        print(f"{s:16s}" + "".join(f"{statistics.median(stages[w][s]):14.2f}" for w in counts))
    print(f"{'outputs, rest':16s}" + "".join(f"{statistics.median(outputs[w]):14.2f}"
                                             for w in counts))
    print(f"{'total (wall)':16s}" + "".join(f"{statistics.median(totals[w]):14.2f}"
                                            for w in counts))
    print(f"{'total (CPU)':16s}" + "".join(f"{statistics.median(cpus[w]):14.2f}"
                                           for w in counts))
    if args.cli:
        print(f"overact-pin reproduce --workers {args.workers} (fresh process): wall "
              f"{statistics.median(cli['wall']):.2f} s, CPU {statistics.median(cli['cpu']):.2f} s "
              f"(median of {args.repeat}; issue 16 target <= 5 s)")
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
            "total_cpu_s": {str(w): statistics.median(cpus[w]) for w in counts},
            **({"cli_wall_s": statistics.median(cli["wall"]),
                "cli_cpu_s": statistics.median(cli["cpu"]),
                "cli_bytecode_compiled": compiled} if args.cli else {}),
            "stage_wall_s": {str(w): {s: statistics.median(stages[w][s]) for s in STAGES}
                             for w in counts},
        }
        _write_record(record)
        print(f"recorded in {RECORD}; README sentence:\n{readme_sentence(record)}")


if __name__ == "__main__":
    main()
