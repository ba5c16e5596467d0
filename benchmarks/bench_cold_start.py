"""Cold start of ``overact-pin reproduce``: the first run after an install compiles (script).

Run: ``python benchmarks/bench_cold_start.py [--repeat 3] [--workers 1] [--fast] [--record]``

Issue 16 item 4: the numba kernels are compiled with ``cache=True``, so the first
``reproduce`` after an install compiles them and later runs load them from numba's cache.
Each repeat runs ``overact-pin reproduce --out DIR --workers W`` (the paper's budget unless
``--fast``, backend numba) twice in fresh processes sharing one fresh ``NUMBA_CACHE_DIR``: the
first run is cold (empty cache: it compiles), the second warm (it loads the cache). The script
prints the medians of the wall time and the CPU time (user + system, of the child process) of
both, and the compile time measured inside the cold run: numba's public event API
(``numba.core.event``, ``"numba:compile"``) brackets every compilation, and the compiling
thread's CPU clock (``time.thread_time``) gives its CPU-s whatever the machine's load. Numba
compiles a kernel's callees first, inside the kernel's own compile event; each kernel is
charged its exclusive time, numba's internal helpers (``np.empty``, ``eigvalsh``, error
messages …) being charged to the package function that needed them. The closed-loop and the
design stages run on numpy (``pipeline.stages.CLOSED_LOOP_BACKEND``, ``DESIGN_BACKEND``), so a
cold run compiles the tuning's kernels only.

Target: the cold run < 20 s wall on the 2-core machine (when it is quiet: a loaded machine
gives upper bounds, hence the load average beside every figure).

``--record`` writes the figures to ``benchmarks/records/bench_cold_start.json`` (atomically);
the README's sentence on the cold start is :func:`readme_sentence` of that record, which
``tests/test_readme_cold_start.py`` checks.
"""

from __future__ import annotations

import argparse
import collections
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

TARGET_S = 20.0
RECORD = Path(__file__).resolve().parent / "records" / "bench_cold_start.json"
PACKAGE = "overact_pin."

#: One compile event: (thread id, start?, function's qualified name, thread CPU clock [s]).
Event = tuple[int, bool, str, float]


def compile_times(events: Iterable[Event]) -> tuple[float, dict[str, float]]:
    """Return the total compile CPU-s and the exclusive CPU-s per package function.

    ``events`` are the start and end events of numba's compilations in the order they
    happened (nested per thread: a kernel compiles its callees inside its own event). The
    total is the sum of the outermost events; a package function (a name starting with
    ``overact_pin.``) is charged its event minus its package callees' events, so numba's
    internal helpers are charged to the package function they were compiled for.

    Example
    -------
    >>> compile_times([(1, True, "overact_pin.k.a", 0.0), (1, True, "numba.x", 1.0),
    ...                (1, True, "overact_pin.k.b", 1.5), (1, False, "overact_pin.k.b", 2.0),
    ...                (1, False, "numba.x", 2.5), (1, False, "overact_pin.k.a", 4.0)])
    (4.0, {'overact_pin.k.b': 0.5, 'overact_pin.k.a': 3.5})
    """
    stacks: dict[int, list[list[Any]]] = collections.defaultdict(list)
    own: dict[str, float] = {}
    total = 0.0
    for thread, start, name, clock in events:
        stack = stacks[thread]
        if start:
            stack.append([name, clock, 0.0])  # name, start clock, package callees' CPU-s
            continue
        top, begin, inner = stack.pop()
        if top != name:
            raise ValueError(f"compile events not nested: {name!r} ends inside {top!r}")
        spent = clock - begin
        package = [f for f in stack if f[0].startswith(PACKAGE)]
        if name.startswith(PACKAGE):
            own[name] = own.get(name, 0.0) + spent - inner
            if package:
                package[-1][2] += spent
        if not stack:
            total += spent
    return total, own


def _child(out: str, workers: int, fast: bool, events_path: str) -> int:
    """Run the CLI's ``reproduce`` in this process, recording numba's compile events."""
    from numba.core import event

    rows: list[Event] = []

    class Recorder(event.Listener):  # type: ignore[misc]
        def on_start(self, ev: Any) -> None:
            rows.append((threading.get_ident(), True, _name(ev), time.thread_time()))

        def on_end(self, ev: Any) -> None:
            rows.append((threading.get_ident(), False, _name(ev), time.thread_time()))

    from overact_pin.cli import main

    args = ["reproduce", "--out", out, "--workers", str(workers), "--no-progress"]
    # as the console script does: main() reads sys.argv (the program's collector handling)
    sys.argv = ["overact-pin", *args, *(["--fast"] if fast else [])]
    with event.install_listener("numba:compile", Recorder()):
        code = main()
    total, own = compile_times(rows)
    Path(events_path).write_text(json.dumps({"compile_cpu_s": total, "kernels": own}),
                                 encoding="utf-8")
    return int(code)


def _name(ev: Any) -> str:
    func = ev.data["dispatcher"].py_func
    return f"{func.__module__}.{func.__qualname__}"


def run_once(cache: Path, out: Path, *, workers: int, fast: bool) -> dict[str, Any]:
    """Run ``reproduce`` in a fresh process with ``NUMBA_CACHE_DIR=cache``; return its figures.

    ``wall_s`` (process start to end), ``cpu_s`` (the child's user + system time),
    ``compile_cpu_s`` and ``kernels`` (:func:`compile_times` of its compilations).
    """
    events = out.with_name(out.name + "_events.json")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "OVERACT_PIN_BACKEND": "numba"}
    cmd = [sys.executable, __file__, "--child", str(out), "--workers", str(workers),
           "--events", str(events)] + (["--fast"] if fast else [])
    before = os.times()
    t0 = time.perf_counter()
    done = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          text=True, check=False)
    wall = time.perf_counter() - t0
    after = os.times()
    if done.returncode != 0:
        raise RuntimeError(f"reproduce failed ({done.returncode}):\n{done.stdout}")
    figures = json.loads(events.read_text(encoding="utf-8"))
    cpu = (after.children_user - before.children_user) + (after.children_system
                                                          - before.children_system)
    result = json.loads((out / "results.json").read_text(encoding="utf-8"))
    budget = {"generations": result["config"]["ga"]["generations"],
              "population": result["config"]["ga"]["population"],
              "directions": result["open_loop"]["chosen"]["directions"]}
    return {"wall_s": wall, "cpu_s": cpu, "budget": budget, **figures}


def measure(repeat: int, *, workers: int, fast: bool) -> dict[str, list[dict[str, Any]]]:
    """``repeat`` × (cold run, warm run), each pair on its own fresh numba cache."""
    runs: dict[str, list[dict[str, Any]]] = {"cold": [], "warm": []}
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as tmp:
            cache = Path(tmp) / "numba_cache"
            for kind in ("cold", "warm"):
                runs[kind].append(run_once(cache, Path(tmp) / kind, workers=workers, fast=fast))
    return runs


def summarize(runs: dict[str, list[dict[str, Any]]]) -> dict[str, Any]:
    """Medians of the runs of :func:`measure` (and the per-kernel compile CPU-s)."""
    def med(kind: str, key: str) -> float:
        return statistics.median(r[key] for r in runs[kind])

    names = sorted({k for r in runs["cold"] for k in r["kernels"]})
    kernels = {k: statistics.median(r["kernels"].get(k, 0.0) for r in runs["cold"])
               for k in names}
    return {
        "cold_wall_s": med("cold", "wall_s"), "cold_cpu_s": med("cold", "cpu_s"),
        "warm_wall_s": med("warm", "wall_s"), "warm_cpu_s": med("warm", "cpu_s"),
        "compile_cpu_s": med("cold", "compile_cpu_s"),
        "warm_compile_cpu_s": med("warm", "compile_cpu_s"),
        "compile_share": statistics.median(r["compile_cpu_s"] / r["cpu_s"] for r in runs["cold"]),
        "kernels_compile_cpu_s": dict(sorted(kernels.items(), key=lambda kv: -kv[1])),
    }


def readme_sentence(record: dict[str, Any]) -> str:
    """Return the README's sentence on the cold start, from a record of ``--record``.

    Example
    -------
    >>> readme_sentence({"workers": 2, "repeats": 3, "cpu_count": 2, "load_average": [1.5],
    ...                  "cold_wall_s": 15.2, "cold_cpu_s": 19.0, "compile_cpu_s": 7.4,
    ...                  "warm_wall_s": 8.1, "warm_cpu_s": 11.2})[:73]
    'The first run after an install compiles the numba kernels: it took 15.2 s'
    """
    return (f"The first run after an install compiles the numba kernels: it took "
            f"{record['cold_wall_s']:.1f} s ({record['cold_cpu_s']:.0f} CPU-s, of which "
            f"{record['compile_cpu_s']:.1f} compiling the tuning's kernels, the only ones on its "
            f"path), the next run, which loads them from numba's "
            f"cache, {record['warm_wall_s']:.1f} s ({record['warm_cpu_s']:.0f} CPU-s) "
            f"(`--workers {record['workers']}`, medians of {record['repeats']} cold and warm "
            f"runs on a {record['cpu_count']}-core machine, 1-minute load average "
            f"{record['load_average'][0]:.1f} when they ended; "
            "`python benchmarks/bench_cold_start.py --record` measures it again).")


def _write_record(record: dict[str, Any]) -> None:
    RECORD.parent.mkdir(exist_ok=True)
    tmp = RECORD.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    os.replace(tmp, RECORD)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the measurement, print the table (and write the record)."""
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--fast", action="store_true", help="reproduce --fast (a quick look)")
    parser.add_argument("--record", action="store_true",
                        help=f"write the figures to {RECORD.relative_to(RECORD.parents[2])}")
    parser.add_argument("--child", metavar="OUT", help=argparse.SUPPRESS)
    parser.add_argument("--events", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        return _child(args.child, args.workers, args.fast, args.events)
    if args.record and args.fast:
        parser.error("--record measures the paper's budget: drop --fast")
    import numba

    from overact_pin import __version__

    load_before = os.getloadavg()
    runs = measure(args.repeat, workers=args.workers, fast=args.fast)
    load = os.getloadavg()
    s = summarize(runs)
    print(f"reproduce{' --fast' if args.fast else ''}, planar arm, --workers {args.workers}; "
          f"{args.repeat} cold + warm pairs; load average {load_before[0]:.2f} -> {load[0]:.2f} "
          f"on {os.cpu_count()} cores")
    print(f"{'':24s}{'wall [s]':>10s}{'CPU [s]':>10s}{'compile [CPU-s]':>17s}")
    for kind in ("cold", "warm"):
        compile_s = s["compile_cpu_s"] if kind == "cold" else s["warm_compile_cpu_s"]
        print(f"{kind + ' (median)':24s}{s[kind + '_wall_s']:10.2f}{s[kind + '_cpu_s']:10.2f}"
              f"{compile_s:17.2f}")
    print(f"compile share of the cold run's CPU time: {100 * s['compile_share']:.0f} % "
          f"(cold - warm CPU: {s['cold_cpu_s'] - s['warm_cpu_s']:.2f} s)")
    print("compile CPU-s per kernel (exclusive, median):")
    for name, cpu in s["kernels_compile_cpu_s"].items():
        print(f"  {name.removeprefix(PACKAGE):56s}{cpu:7.2f}")
    verdict = "met" if s["cold_wall_s"] < TARGET_S else "MISSED"
    print(f"target cold < {TARGET_S:g} s wall: {verdict} ({s['cold_wall_s']:.1f} s)")
    if args.record:
        record = {
            "benchmark": "benchmarks/bench_cold_start.py",
            "date_utc": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
            "overact_pin": __version__, "numba": numba.__version__,
            "python": platform.python_version(),
            "budget": runs["cold"][0]["budget"],
            "repeats": args.repeat, "workers": args.workers, "cpu_count": os.cpu_count(),
            "load_average": list(load), "load_average_before": list(load_before),
            **s, "runs": runs,
        }
        _write_record(record)
        print(f"recorded in {RECORD}; README sentence:\n{readme_sentence(record)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
