"""Cost of one allocator step, against pink's differential IK, measured in one run.

Prints the median time per ``step`` [µs] of every allocator on the planar arm and on the 7-DoF
Panda, the same step of pink's ``solve_ik`` (one position ``FrameTask``, DAQP) on the same arm,
the robot calls the steps contain (``Robot.kinematics`` / ``Robot.jacobian``), and the batched
EKF's cost per row per step for B = 1440 (40 individuals × 36 directions, the genetic
tuning's generation).

pin-pink is a benchmark-only dependency (``pip install pin-pink``); without it the pink rows
are skipped with a message.

Usage::

    python benchmarks/bench_allocators.py [--repeat 15] [--number 2000]

Each figure is the median (and the minimum) over ``repeat`` runs of ``number`` calls (single
steps) or of a few batch steps; the machine may be shared, so compare the ratios of one run, not
runs (the minimum is the least disturbed estimate). The ratios use the medians.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np

from overact_pin import Robot
from overact_pin.allocators import available_allocators, make_allocator
from overact_pin.allocators.ekf import BatchEKF

TS = 0.01  # [s] paper §3.1


def median_us(fn: Callable[[], object], number: int, repeat: int) -> tuple[float, float]:
    """Median and minimum over ``repeat`` runs of the mean time of ``number`` calls [µs]."""
    fn()  # warm up
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        runs.append((time.perf_counter() - t0) / number * 1e6)
    return statistics.median(runs), min(runs)


def pink_step(robot: Robot, q: np.ndarray, ydot: np.ndarray) -> Callable[[], object] | str:
    """The same step in pink: update the configuration at q, solve one position FrameTask."""
    try:
        import pink
        from pink.tasks import FrameTask
    except ImportError:
        return "pin-pink not installed (benchmark-only: pip install pin-pink): pink skipped"
    import pinocchio as pin

    model = robot.model
    data = model.createData()
    qp = robot.pin_configuration(q)
    configuration = pink.Configuration(model, data, qp)
    cost = [1.0, 1.0, 1.0] if robot.m == 3 else [1.0 if r in robot.rows else 0.0
                                                  for r in range(3)]
    task = FrameTask(robot.ee_frame, position_cost=cost, orientation_cost=0.0)
    target = configuration.get_transform_frame_to_world(robot.ee_frame).copy()
    shift = np.zeros(3)
    shift[list(robot.rows)] = ydot * TS
    target.translation = target.translation + shift
    task.set_target(pin.SE3(target))

    def step() -> object:
        configuration.update(qp)
        return pink.solve_ik(configuration, [task], TS, solver="daqp")

    return step


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=15)
    parser.add_argument("--number", type=int, default=2000)
    args = parser.parse_args()
    robots = {
        "planar_3r": (Robot.planar_3r(),
                      np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3]),
                      np.array([1.0, 0.0])),
        "panda": (Robot.from_example_robot_data("panda", "panda_hand_tcp", output="position"),
                  np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8]),
                  np.array([0.1, 0.0, 0.05])),
    }
    rows: list[tuple[str, str, tuple[float, float]]] = []
    notes: list[str] = []
    for rname, (robot, q, u) in robots.items():
        rows.append((rname, "Robot.kinematics (y, J, H)",
                     median_us(lambda r=robot, q=q: r.kinematics(q), args.number, args.repeat)))
        rows.append((rname, "Robot.jacobian",
                     median_us(lambda r=robot, q=q: r.jacobian(q), args.number, args.repeat)))
        for name in available_allocators():
            alloc = make_allocator(name, robot, ts=TS)
            alloc.reset(q)
            number = args.number if name != "qp" else max(args.number // 4, 1)
            rows.append((rname, f"{name}.step",
                         median_us(lambda a=alloc, q=q, u=u: a.step(q, u), number,
                                   args.repeat)))
            if name == "ekf":  # the eigenvalues of the record are computed by monitor()
                alloc.reset(q)
                for _ in range(1000):
                    alloc.step(q, u)
                t0 = time.perf_counter()
                alloc.monitor()
                per_step = (time.perf_counter() - t0) / 1000 * 1e6
                rows.append((rname, "ekf.monitor() after 1000 steps, per step",
                             (per_step, per_step)))
        step = pink_step(robot, q, u)
        if isinstance(step, str):
            notes.append(step)
        else:
            rows.append((rname, "pink.solve_ik (+ configuration.update)",
                         median_us(step, max(args.number // 4, 1), args.repeat)))
    # batched EKF, B = 1440
    B = 40 * 36
    for rname, (robot, q, u) in robots.items():
        Q = np.tile(q, (B, 1))
        U = np.tile(u, (B, 1))
        kin = robot.kinematics_batch(Q)
        proto = make_allocator("ekf", robot, ts=TS)
        for every in (True, False):
            batch = BatchEKF(robot, TS, [proto.params] * B, eigenvalues_every_step=every)
            batch.reset(Q)
            med, low = median_us(lambda b=batch, Q=Q, U=U, kin=kin: b.step(Q, U, kin), 3,
                                 max(args.repeat // 3, 3))
            per_row = (med / B, low / B)
            label = "with" if every else "without"
            rows.append((rname, f"BatchEKF.step per row, B={B}, {label} per-step eigenvalues",
                         per_row))
        med, low = median_us(lambda r=robot, Q=Q: r.kinematics_batch(Q), 3,
                             max(args.repeat // 3, 3))
        rows.append((rname, f"Robot.kinematics_batch per row, B={B}", (med / B, low / B)))
    # table
    width = max(len(label) for _, label, _ in rows)
    print(f"{'robot':<10} {'what':<{width}} {'median µs':>10} {'min µs':>8}")
    for rname, label, (med, low) in rows:
        print(f"{rname:<10} {label:<{width}} {med:10.2f} {low:8.2f}")
    table = {(r, label): v[0] for r, label, v in rows}
    print()
    for rname in robots:
        ekf = table[(rname, "ekf.step")]
        dls = table[(rname, "dls.step")]
        line = (f"{rname}: ekf {ekf:.1f} µs = {100 * ekf * 1e-6 / TS:.2f} % of Ts "
                f"(target ≤ 30 µs on the planar arm), dls {dls:.1f} µs (target ≤ 5 µs)")
        pink_t = table.get((rname, "pink.solve_ik (+ configuration.update)"))
        if pink_t is not None:
            line += f"; ekf / pink = {ekf / pink_t:.2f} (target ≤ 0.5)"
        kin = table[(rname, "Robot.kinematics (y, J, H)")]
        jac = table[(rname, "Robot.jacobian")]
        line += (f"; robot call share: kinematics {100 * kin / ekf:.0f} % of ekf, "
                 f"jacobian {100 * jac / dls:.0f} % of dls")
        print(line)
    for note in notes:
        print(note)


if __name__ == "__main__":
    main()
