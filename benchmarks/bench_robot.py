"""Cost of the Robot layer against the bare Pinocchio calls it wraps (plain script).

Run: ``python benchmarks/bench_robot.py [--repeat 15] [--batch 1440]``

Table 1, per call on one configuration: median µs of ``kinematics``, ``jacobian``,
``mass_matrix``, ``nonlinear_effects``, ``forward_dynamics`` for the planar arm and the 7-DoF
Panda, next to the bare Pinocchio calls each wraps, measured in the same run and interleaved
(each repeat times the wrapper then its baseline, so machine load affects both alike); the
ratio is the median of the per-repeat ratios. The baseline of ``kinematics`` is
computeJointJacobians + computeJointKinematicHessians + getFrameJacobian +
getFrameKinematicHessian + reading the frame position (updateFramePlacement().translation, the
cheapest read); of ``jacobian``: computeJointJacobians + getFrameJacobian; of the dynamics:
crba, nonLinearEffects, aba. Targets: ``kinematics`` within 2× of its baseline, ``jacobian`` a
few µs on the planar arm.

Table 2, ``kinematics_batch`` on B random configurations (default 1440 = the genetic tuning's
40 individuals × 36 directions): µs per call, per row, the ratio per row against one
``kinematics`` call, and the cost of the genetic tuning's kinematics (B rows × 300 steps × 10
generations).
"""

from __future__ import annotations

import argparse
import statistics
from collections.abc import Callable

import numpy as np
import pinocchio as pin
from benchtools import per_call_us

from overact_pin import Robot

LWA = pin.LOCAL_WORLD_ALIGNED
GA_STEPS, GA_GENERATIONS = 300, 10


def paired(fn: Callable[[], object], base: Callable[[], object], number: int,
           repeat: int) -> tuple[float, float, float]:
    """Median µs of ``fn`` and ``base`` and the median of their per-repeat ratio."""
    fn(), base()  # warm up
    a, b = [], []
    for _ in range(repeat):
        a.append(per_call_us(fn, number))
        b.append(per_call_us(base, number))
    ratio = statistics.median(x / y for x, y in zip(a, b, strict=True))
    return statistics.median(a), statistics.median(b), ratio


def single_rows(robot: Robot, number: int, repeat: int) -> list[tuple[str, float, float, float]]:
    model, data, fid = robot.model, robot.data, robot.frame_id
    rng = np.random.default_rng(0)
    lim = np.clip(robot.q_limits, -np.pi, np.pi)
    q = rng.uniform(lim[:, 0], lim[:, 1])
    v, tau = rng.normal(size=robot.n), rng.normal(size=robot.n)
    qp = robot.pin_configuration(q)
    cjj, ckh = pin.computeJointJacobians, pin.computeJointKinematicHessians
    gfj, gfh, ufp = pin.getFrameJacobian, pin.getFrameKinematicHessian, pin.updateFramePlacement

    def bare_kinematics() -> object:
        cjj(model, data, qp)
        ckh(model, data)
        J = gfj(model, data, fid, LWA)
        H = gfh(model, data, fid, LWA)
        return ufp(model, data, fid).translation, J, H

    def bare_jacobian() -> object:
        cjj(model, data, qp)
        return gfj(model, data, fid, LWA)

    cases = [
        ("kinematics", lambda: robot.kinematics(q), bare_kinematics),
        ("jacobian", lambda: robot.jacobian(q), bare_jacobian),
        ("mass_matrix", lambda: robot.mass_matrix(q), lambda: pin.crba(model, data, qp)),
        ("nonlinear_effects", lambda: robot.nonlinear_effects(q, v),
         lambda: pin.nonLinearEffects(model, data, qp, v)),
        ("forward_dynamics", lambda: robot.forward_dynamics(q, v, tau),
         lambda: pin.aba(model, data, qp, v, tau)),
    ]
    return [(name, *paired(fn, base, number, repeat)) for name, fn, base in cases]


def batch_row(robot: Robot, size: int, repeat: int) -> tuple[float, float, float, float]:
    rng = np.random.default_rng(1)
    lim = np.clip(robot.q_limits, -np.pi, np.pi)
    Q = rng.uniform(lim[:, 0], lim[:, 1], size=(size, robot.n))
    number = max(1, 20_000 // size)
    call, single, _ = paired(lambda: robot.kinematics_batch(Q), lambda: robot.kinematics(Q[0]),
                             number, repeat)
    per_row = call / size
    ga_seconds = call * 1e-6 * GA_STEPS * GA_GENERATIONS
    return call, per_row, per_row / single, ga_seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=15, help="repeats (medians) [15]")
    parser.add_argument("--number", type=int, default=2000, help="calls per repeat [2000]")
    parser.add_argument("--batch", type=int, default=1440, help="rows of the batch [1440]")
    args = parser.parse_args()
    robots = [Robot.planar_3r(),
              Robot.from_example_robot_data("panda", "panda_hand_tcp", output="position")]

    print(f"Robot layer vs bare Pinocchio (pin {pin.__version__}), median of {args.repeat} "
          f"repeats x {args.number} calls")
    print(f"{'robot':<10} {'call':<18} {'Robot [µs]':>11} {'bare pin [µs]':>14} {'ratio':>7}")
    for robot in robots:
        for name, ours, bare, ratio in single_rows(robot, args.number, args.repeat):
            print(f"{robot.name:<10} {name:<18} {ours:>11.2f} {bare:>14.2f} {ratio:>6.2f}x")
    print()
    print(f"kinematics_batch, B = {args.batch} (GA estimate: {GA_STEPS} steps x "
          f"{GA_GENERATIONS} generations)")
    print(f"{'robot':<10} {'per call [µs]':>14} {'per row [µs]':>13} {'row / kinematics':>17} "
          f"{'GA kinematics [s]':>18}")
    for robot in robots:
        call, per_row, ratio, ga = batch_row(robot, args.batch, args.repeat)
        print(f"{robot.name:<10} {call:>14.1f} {per_row:>13.3f} {ratio:>16.3f}x {ga:>18.2f}")


if __name__ == "__main__":
    main()
