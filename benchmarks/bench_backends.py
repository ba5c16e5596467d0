"""Issue 16's table: the numba and numpy backends in one run (medians, ratios, load average).

Rows:

- EKF single step, planar arm: numba, numpy and pink's ``solve_ik`` (one position FrameTask,
  DAQP; ``pip install pin-pink daqp``), alternated;
- the paper's GA budget (10 generations × 40 individuals × 36 directions), 2 workers, numba vs
  numpy (``--skip-ga`` to leave it out: it takes minutes under load);
- the Panda's position output, full budget, numba (``--panda``: long).

Usage::

    python benchmarks/bench_backends.py [--repeat 7] [--number 500] [--skip-ga] [--panda]

Compile times are excluded (each kernel runs once before timing); measure the cold start with
``NUMBA_CACHE_DIR=$(mktemp -d) overact-pin reproduce ...`` instead.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable

import numpy as np

from overact_pin import Robot
from overact_pin.allocators import make_allocator
from overact_pin.maneuvers import ManeuverSuite
from overact_pin.tuning import tune_allocator

TS = 0.01


def per_call_us(fn: Callable[[], object], number: int) -> float:
    """Mean time of ``number`` calls [µs]."""
    t0 = time.perf_counter()
    for _ in range(number):
        fn()
    return (time.perf_counter() - t0) / number * 1e6


def ekf_steps(number: int, repeat: int) -> None:
    """EKF single step, planar arm: numba, numpy and pink alternated."""
    robot = Robot.planar_3r()
    q = np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3])
    u = np.array([0.1, 0.0])
    contenders: dict[str, Callable[[], object]] = {}
    for backend in ("numba", "numpy"):
        ekf = make_allocator("ekf", robot, backend=backend)
        ekf.reset(q)

        def step(ekf=ekf) -> object:  # the reset keeps the monitor's record bounded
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
    for fn in contenders.values():
        fn()
    for _ in range(repeat):
        for k, fn in contenders.items():
            runs[k].append(per_call_us(fn, number))
    med = {k: statistics.median(v) for k, v in runs.items()}
    for k, v in med.items():
        print(f"{k:28s} {v:9.2f} µs (min {min(runs[k]):.2f})")
    if "pink solve_ik (daqp)" in med:
        pk = med["pink solve_ik (daqp)"]
        print(f"ratio EKF numba / pink = {med['EKF step (numba)'] / pk:.3f}, "
              f"numpy / pink = {med['EKF step (numpy)'] / pk:.3f}")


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
    print(f"GA 10x40x36, 2 workers: numba {m['numba']:.2f} s, numpy {m['numpy']:.2f} s, "
          f"speed-up {m['numpy'] / m['numba']:.2f}x")


def panda_budget() -> None:
    """The Panda's position output, full budget, numba."""
    panda = Robot.from_example_robot_data("panda", "panda_hand_tcp", output="position")
    suite = ManeuverSuite.for_robot(panda)
    t0 = time.perf_counter()
    tune_allocator(panda, suite, rng=0, workers=2, backend="numba")
    print(f"Panda position, full budget, numba: {time.perf_counter() - t0:.1f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--number", type=int, default=500)
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--skip-ga", action="store_true")
    parser.add_argument("--panda", action="store_true")
    args = parser.parse_args()
    print(f"load average {os.getloadavg()}")
    ekf_steps(args.number, args.repeat)
    if not args.skip_ga:
        ga_budget(args.rounds)
    if args.panda:
        panda_budget()
    print(f"load average {os.getloadavg()}")


if __name__ == "__main__":
    main()
