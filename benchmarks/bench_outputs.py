"""Cost of the output objects' batched kinematics against today's planar position batch.

Run: ``python benchmarks/bench_outputs.py [--repeat 9] [--batch 1440]``

Per row µs of ``kinematics_batch`` on B random configurations (default 1440 = the genetic
tuning's 40 individuals × 36 directions), interleaved in each repeat so machine load affects
all alike; medians, and the median of the per-repeat ratios against the baseline
``Robot.planar_3r().kinematics_batch`` (vectorised numpy pass, m = 2, n = 3):

- ``cmg momentum (Robot)``: ``Robot.cmg_pyramid().kinematics_batch`` (m = 3, n = 4), what the
  manoeuvre suite and the tuning call: the cluster's locked model has each rotor frame on one
  gimbal joint, so :class:`~overact_pin.outputs.weighted_axes.SingleJointAxes` applies (the
  joint placements and axes read from the Pinocchio model once; per call, the (B, 8) cosines
  and sines times three constant matrices). Issue 13's target: ≤ 3× the planar row;
- ``cmg momentum (rotation pass, rotors free)``: :class:`WeightedFrameAxes` on the full model
  (4 rotor frames, nv = 8, two joints per frame): the vectorised rotation pass
  (:class:`~overact_pin.outputs.batch_rotations.BatchRotations`);
- ``cmg momentum (Pinocchio Hessian)``: the generic per-row pass (``Output.kinematics_batch``);
- ``panda pose``: :class:`FramePose` of the Panda's TCP (m = 6, nv = 9), per-row pass.
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings
from collections.abc import Callable

import numpy as np

from overact_pin import Robot
from overact_pin.outputs import FramePose, Output
from overact_pin.systems import cmg


def per_row(fn: Callable[[], object], rows: int) -> float:
    """Seconds per row of one call of ``fn``."""
    t0 = time.perf_counter()
    fn()
    return (time.perf_counter() - t0) / rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=9)
    parser.add_argument("--batch", type=int, default=1440)
    args = parser.parse_args()
    B, rng = args.batch, np.random.default_rng(0)

    planar = Robot.planar_3r()
    Qp = rng.uniform(-np.pi, np.pi, (B, 3))
    model = cmg.build_model()
    out = cmg.momentum_output(model)
    data = model.createData()
    Qc = np.stack([cmg.configuration(model, d, r)
                   for d, r in rng.uniform(-np.pi, np.pi, (B, 2, 4))])
    import example_robot_data as erd

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pmodel = erd.load("panda").model
    pose, pdata = FramePose(pmodel, "panda_hand_tcp"), pmodel.createData()
    Qa = rng.uniform(pmodel.lowerPositionLimit, pmodel.upperPositionLimit, (B, pmodel.nq))

    cluster = Robot.cmg_pyramid()
    Qg = rng.uniform(-np.pi, np.pi, (B, 4))
    cases: dict[str, Callable[[], object]] = {
        "planar position (baseline)": lambda: planar.kinematics_batch(Qp),
        "cmg momentum (Robot)": lambda: cluster.kinematics_batch(Qg),
        "cmg momentum (rotation pass, rotors free)": lambda: out.kinematics_batch(data, Qc),
        "cmg momentum (Pinocchio Hessian)": lambda: Output.kinematics_batch(out, data, Qc),
        "panda pose": lambda: pose.kinematics_batch(pdata, Qa),
    }
    for fn in cases.values():
        fn()  # warm up
    times: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(args.repeat):
        for name, fn in cases.items():
            times[name].append(per_row(fn, B))
    base = times["planar position (baseline)"]
    print(f"kinematics_batch, B = {B}, {args.repeat} interleaved repeats")
    print(f"{'output':42s} {'µs/row':>9s} {'× planar':>9s}")
    for name, ts in times.items():
        ratio = statistics.median(t / b for t, b in zip(ts, base, strict=True))
        print(f"{name:42s} {statistics.median(ts) * 1e6:9.2f} {ratio:9.1f}")


if __name__ == "__main__":
    main()
