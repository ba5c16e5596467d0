"""Issue 16's table: the numba and numpy backends in one run (medians, ratios, load average).

Rows (each against its target):

1. EKF single step, planar arm: numba, numpy and pink's ``solve_ik`` (one position FrameTask,
   DAQP; ``pip install pin-pink daqp``), alternated; the ratio numba / pink (≤ 0.1);
2. the paper's GA budget (10 generations × 40 individuals × 36 directions), 2 workers, numba
   vs numpy, alternated (numba ≥ 4× faster);
3. the Panda's position output, full budget, numba (≤ 30 s; ``--panda``, long);
4. the planar closed loop, 3 s simulated (EKF, the paper's PI, 20 % model error), numba and
   numpy alternated, in times real time (numba ≥ 200×);
5. ``overact-pin reproduce``, full budget, 2 workers, warm numba cache, in a subprocess (≤ 5 s
   wall), with its stage timings (``results.json``); and the cold start, the same run with an
   empty numba cache (``NUMBA_CACHE_DIR`` set to a fresh folder: compile + run; ≤ 20 s).

Usage::

    python benchmarks/bench_backends.py [--repeat 7] [--number 500] [--rounds 1]
                                        [--skip-ga] [--panda] [--skip-reproduce]

The machine may be shared: ``uptime``'s load average is printed at the start and the end; read
the ratios of one run, not times across runs. Compile times are excluded from rows 1–4 (each
kernel runs once before timing).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import control
import numpy as np

from overact_pin import Robot
from overact_pin.allocators import make_allocator
from overact_pin.closed_loop import simulate_closed_loop
from overact_pin.maneuvers import ManeuverSuite
from overact_pin.references import Ramp
from overact_pin.tuning import tune_allocator

TS = 0.01
ROWS: list[tuple[str, str, str]] = []  # (figure, measured, target), printed at the end


def load() -> str:
    """The 1, 5 and 15 min load averages."""
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def per_call_us(fn: Callable[[], object], number: int) -> tuple[float, float]:
    """Mean wall and CPU (this thread's) time of ``number`` calls [µs]."""
    t0, c0 = time.perf_counter(), time.thread_time()
    for _ in range(number):
        fn()
    return ((time.perf_counter() - t0) / number * 1e6,
            (time.thread_time() - c0) / number * 1e6)


def ekf_steps(number: int, repeat: int) -> None:
    """EKF single step, planar arm: numba, numpy and pink alternated."""
    robot = Robot.planar_3r()
    q = np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3])
    u = np.array([0.1, 0.0])
    contenders: dict[str, Callable[[], object]] = {}
    for backend in ("numba", "numpy"):
        ekf = make_allocator("ekf", robot, backend=backend)
        ekf.reset(q)

        def step(ekf=ekf) -> object:
            return ekf.step(q, u)
        contenders[f"EKF step ({backend})"] = step
    try:
        import pink
        import pinocchio as pin
        from pink.tasks import FrameTask

        model = robot.model
        qp = robot.pin_configuration(q)
        conf = pink.Configuration(model, model.createData(), qp)
        task = FrameTask(robot.ee_frame, position_cost=[1.0, 1.0, 0.0], orientation_cost=0.0)
        target = conf.get_transform_frame_to_world(robot.ee_frame).copy()
        target.translation = target.translation + np.array([u[0] * TS, u[1] * TS, 0.0])
        task.set_target(pin.SE3(target))

        def pink_step() -> object:
            conf.update(qp)
            return pink.solve_ik(conf, [task], TS, solver="daqp")
        contenders["pink solve_ik (daqp)"] = pink_step
    except ImportError:
        print("pin-pink not installed: pink skipped")
    runs: dict[str, list[float]] = {k: [] for k in contenders}
    cpus: dict[str, list[float]] = {k: [] for k in contenders}
    for fn in contenders.values():
        fn()
    for _ in range(repeat):
        for k, fn in contenders.items():
            wall, cpu = per_call_us(fn, number)
            runs[k].append(wall)
            cpus[k].append(cpu)
    med = {k: statistics.median(v) for k, v in runs.items()}
    cmed = {k: statistics.median(v) for k, v in cpus.items()}  # less sensitive to the load
    for k, v in med.items():
        print(f"  {k:28s} {v:9.2f} µs wall (min {min(runs[k]):.2f}), {cmed[k]:9.2f} µs CPU")
    if "pink solve_ik (daqp)" in med:
        pk, cpk = med["pink solve_ik (daqp)"], cmed["pink solve_ik (daqp)"]
        ratio, cratio = med["EKF step (numba)"] / pk, cmed["EKF step (numba)"] / cpk
        print(f"  ratio numba / pink = {ratio:.3f} wall, {cratio:.3f} CPU; numpy / pink = "
              f"{med['EKF step (numpy)'] / pk:.3f} wall")
        ROWS.append(("EKF single step, planar, vs pink solve_ik (daqp)",
                     f"{ratio:.3f}× wall, {cratio:.3f}× CPU ({med['EKF step (numba)']:.1f} vs "
                     f"{pk:.1f} µs; numpy {med['EKF step (numpy)'] / pk:.2f}×)", "≤ 0.1×"))


def ga_budget(rounds: int) -> None:
    """The paper's GA budget, 2 workers, numba vs numpy (alternated)."""
    robot, suite = Robot.planar_3r(), ManeuverSuite()
    tune_allocator(robot, ManeuverSuite(n_directions=4), generations=1, population=4,
                   backend="numba")  # compile / load outside the timing
    times: dict[str, list[float]] = {"numba": [], "numpy": []}
    for _ in range(rounds):
        for backend in ("numba", "numpy"):
            t0 = time.perf_counter()
            tune_allocator(robot, suite, generations=10, population=40, rng=0, workers=2,
                           backend=backend)
            times[backend].append(time.perf_counter() - t0)
    m = {k: statistics.median(v) for k, v in times.items()}
    print(f"  GA 10x40x36, 2 workers: numba {m['numba']:.2f} s, numpy {m['numpy']:.2f} s, "
          f"speed-up {m['numpy'] / m['numba']:.2f}x")
    ROWS.append(("paper GA budget 10×40×36, 2 workers, numba vs numpy",
                 f"{m['numpy'] / m['numba']:.2f}× ({m['numba']:.2f} s vs {m['numpy']:.2f} s)",
                 "≥ 4×"))


def panda_budget() -> None:
    """The Panda's position output, full budget, numba."""
    panda = Robot.from_example_robot_data("panda", "panda_hand_tcp", output="position")
    suite = ManeuverSuite.for_robot(panda)
    tune_allocator(panda, ManeuverSuite.for_robot(panda, n_directions=4), generations=1,
                   population=4, backend="numba")  # compile / load outside the timing
    t0 = time.perf_counter()
    tune_allocator(panda, suite, rng=0, workers=2, backend="numba")
    wall = time.perf_counter() - t0
    print(f"  Panda position, full budget, numba: {wall:.1f} s")
    ROWS.append(("Panda position output, full budget, numba", f"{wall:.1f} s", "≤ 30 s"))


def closed_loop(repeat: int) -> None:
    """3 s of the planar closed loop, numba and numpy alternated."""
    robot = Robot.planar_3r()
    pi = control.tf([6.56, 13.74], [1, 0])  # paper §5
    ramp = Ramp.from_angle(0.3, slope=1.0)
    times: dict[str, list[float]] = {"numba": [], "numpy": []}
    cpu: dict[str, list[float]] = {"numba": [], "numpy": []}

    def run(backend: str) -> None:
        simulate_closed_loop(robot, make_allocator("ekf", robot, backend=backend), pi, ramp,
                             3.0, model_error=0.2, backend=backend)
    for backend in times:
        run(backend)
    for _ in range(repeat):
        for backend in times:
            t0, c0 = time.perf_counter(), time.process_time()
            run(backend)
            times[backend].append(time.perf_counter() - t0)
            cpu[backend].append(time.process_time() - c0)
    m = {k: statistics.median(v) for k, v in times.items()}
    c = {k: statistics.median(v) for k, v in cpu.items()}  # one thread: less load-sensitive
    print(f"  closed loop 3 s: numba {m['numba'] * 1e3:.1f} ms wall ({3.0 / m['numba']:.0f}× "
          f"real time), {c['numba'] * 1e3:.1f} ms CPU ({3.0 / c['numba']:.0f}×); numpy "
          f"{m['numpy'] * 1e3:.1f} ms wall ({3.0 / m['numpy']:.0f}×), "
          f"{c['numpy'] * 1e3:.1f} ms CPU ({3.0 / c['numpy']:.0f}×)")
    ROWS.append(("closed loop, planar, 3 s simulated (numba)",
                 f"{3.0 / m['numba']:.0f}× real time wall, {3.0 / c['numba']:.0f}× CPU "
                 f"({m['numba'] * 1e3:.1f} / {c['numba'] * 1e3:.1f} ms; numpy "
                 f"{3.0 / m['numpy']:.0f}× / {3.0 / c['numpy']:.0f}×)", "≥ 200×"))


def _reproduce(env: dict[str, str], out: Path) -> tuple[float, float, dict[str, float]]:
    """One ``overact-pin reproduce`` in a subprocess: wall [s], CPU [s], stage timings."""
    code = ("import resource, sys, time\n"
            "from overact_pin.cli import main\n"
            "t = time.perf_counter()\n"
            # as the console script: main() reads sys.argv (the program's collector handling)
            f"sys.argv = ['overact-pin', 'reproduce', '--out', {str(out)!r}, '--workers', '2', "
            "'--no-progress']\n"
            "main()\n"
            "r = resource.getrusage(resource.RUSAGE_SELF)\n"
            "c = resource.getrusage(resource.RUSAGE_CHILDREN)\n"
            "print(time.perf_counter() - t, r.ru_utime + r.ru_stime + c.ru_utime + c.ru_stime)\n")
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code], env=env, check=True,
                          capture_output=True, text=True)
    wall = time.perf_counter() - t0  # with the interpreter's start and the imports
    cpu = float(proc.stdout.split()[-1])
    stages = json.loads((out / "results.json").read_text(encoding="utf-8"))["timings_s"]
    return wall, cpu, stages


def reproduce_runs(repeat: int) -> None:
    """Warm cache (median of ``repeat``) and cold start (fresh NUMBA_CACHE_DIR)."""
    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp) / "numba_cache"
        env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), OVERACT_PIN_BACKEND="numba")
        cold = _reproduce(env, Path(tmp) / "cold")
        warm = [_reproduce(env, Path(tmp) / f"warm{i}") for i in range(repeat)]
    w = statistics.median(x[0] for x in warm)
    c = statistics.median(x[1] for x in warm)
    stages = {k: statistics.median(x[2][k] for x in warm) for k in warm[0][2]}
    print(f"  reproduce, warm cache: {w:.1f} s wall, {c:.1f} CPU-s; stages "
          + ", ".join(f"{k} {v:.2f}" for k, v in stages.items())
          + f"; outside the stages (start, imports, report, figures) "
            f"{w - sum(stages.values()):.1f} s")
    print(f"  reproduce, cold (empty numba cache): {cold[0]:.1f} s wall, {cold[1]:.1f} CPU-s "
          f"(compile ≈ {cold[1] - c:.1f} CPU-s); stages "
          + ", ".join(f"{k} {v:.2f}" for k, v in cold[2].items()))
    ROWS.append(("reproduce, full budget, warm cache, 2 workers",
                 f"{w:.1f} s wall ({c:.1f} CPU-s)", "≤ 5 s"))
    ROWS.append(("reproduce, full budget, cold start (compiles)",
                 f"{cold[0]:.1f} s wall ({cold[1]:.1f} CPU-s, compile ≈ {cold[1] - c:.1f})",
                 "< 20 s"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--number", type=int, default=500)
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--skip-ga", action="store_true")
    parser.add_argument("--panda", action="store_true")
    parser.add_argument("--skip-reproduce", action="store_true")
    args = parser.parse_args()
    start = load()
    print(f"load average at the start: {start}")
    print("EKF single step")
    ekf_steps(args.number, args.repeat)
    print("closed loop")
    closed_loop(args.repeat)
    if not args.skip_ga:
        print("GA budget")
        ga_budget(args.rounds)
    if args.panda:
        print("Panda")
        panda_budget()
    if not args.skip_reproduce:
        print("reproduce")
        reproduce_runs(max(1, args.rounds))
    end = load()
    print(f"\nload average: start {start}, end {end} (2 cores)\n")
    print("| figure | measured | target |\n|---|---|---|")
    for row in ROWS:
        print(f"| {row[0]} | {row[1]} | {row[2]} |")


if __name__ == "__main__":
    main()
