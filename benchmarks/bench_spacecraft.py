"""Wall time of a 60 s spacecraft slew on the full multibody dynamics (plain script).

Run: ``python benchmarks/bench_spacecraft.py [--repeat 3] [--duration 60]``

Scenarios (default integrator: the package's adaptive Dormand–Prince at rtol 3e-7, ~12
right-hand sides per sample; the former default RK4 × 2, 8 per sample, beside it):
the nominal 30° slew about x from δ = 0, and the slew through the elliptic singularity
(:func:`overact_pin.spacecraft.singular_slew`), each with the SR-dither inverse and the
pseudo-inverse, and the singular slew with the EKF allocator (registry, on
``Robot.cmg_pyramid``). Baseline, in the same run: the planar arm's 3 s closed loop of
``benchmarks/bench_closed_loop.py`` (EKF, K = 6.56 + 13.74/s, ramp at 0.3 m/s along the EKF's
worst direction), per simulated second. Each repeat runs every contender in turn, so machine load
affects all alike; medians over the repeats, ratios per repeat then median.

Table 1: wall and CPU time per run, speed against real time (simulated / wall, and simulated /
CPU — the CPU figure is the one that does not depend on how many other processes share the
2 cores), and the ratio of wall per simulated second against the planar arm's. Target: ≥ 20×
faster than real time. Table 2: per-call cost of the pieces of one sample [µs].
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
from collections.abc import Callable

import numpy as np
from benchtools import PAPER_PI, alternate, per_call_medians, planar_ramp

from overact_pin.closed_loop import simulate_closed_loop
from overact_pin.spacecraft import (
    JointRateLoops,
    PseudoInverse,
    Slew,
    SRDitherSteering,
    build_spacecraft,
    simulate_slew,
    singular_slew,
)
from overact_pin.spacecraft.compare import steering_law

TARGET_SPEEDUP = 20.0  # issue 14: a 60 s slew >= 20x faster than real time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--duration", type=float, default=60.0)
    args = parser.parse_args()
    T = args.duration
    load0 = os.getloadavg()

    sc = build_spacecraft()
    nominal = Slew((1.0, 0.0, 0.0), math.radians(30.0))
    singular = singular_slew()
    sr, pinv = SRDitherSteering(h0=sc.h0), PseudoInverse(h0=sc.h0)
    contenders: dict[str, tuple[Callable[[], object], float]] = {
        "30° slew, SR dither": (lambda: simulate_slew(sc, sr, nominal, duration=T), T),
        "30° slew, pinv": (lambda: simulate_slew(sc, pinv, nominal, duration=T), T),
        "30° slew, SR dither, RK4 x2": (lambda: simulate_slew(sc, sr, nominal, duration=T,
                                                             integrator="rk4"), T),
        "singular slew, SR dither": (lambda: simulate_slew(sc, sr, singular, duration=T), T),
        "singular slew, pinv (stalls)": (lambda: simulate_slew(sc, pinv, singular, duration=T), T),
        "singular slew, EKF": (lambda: simulate_slew(sc, steering_law("ekf", sc), singular,
                                                     duration=T), T),
    }
    robot, alloc, ramp, _ = planar_ramp(0.3)
    base = "planar arm 3 s closed loop (baseline)"
    contenders[base] = (lambda: simulate_closed_loop(robot, alloc, PAPER_PI, ramp, 3.0), 3.0)

    for fn, _ in contenders.values():  # warm up
        fn()
    wall, cpu, info = alternate({name: fn for name, (fn, _sim) in contenders.items()},
                                args.repeat)
    load1 = os.getloadavg()
    print(f"spacecraft (100 kg bus diag(10, 11, 9) kg m^2, 4 CMGs of h0 = {sc.h0:g} N m s), "
          f"{T:g} s simulated, Ts = 10 ms, default integrator dopri5; {args.repeat} repeats; load "
          f"average {load0[0]:.2f} before, {load1[0]:.2f} after, on {os.cpu_count()} cores")
    print(f"{'contender':38s} {'wall [s]':>9s} {'cpu [s]':>8s} {'x rt (wall)':>12s} "
          f"{'x rt (cpu)':>11s} {'wall/s vs arm':>14s}")
    base_per_s = [w / 3.0 for w in wall[base]]
    for name, (_fn, sim) in contenders.items():
        w = statistics.median(wall[name])
        c = statistics.median(cpu[name])
        ratio = statistics.median(a / sim / b for a, b in zip(wall[name], base_per_s,
                                                               strict=True))
        print(f"{name:38s} {w:9.3f} {c:8.3f} {sim / w:11.1f}x {sim / c:10.1f}x {ratio:13.2f}x")
    w_sr = statistics.median(wall["30° slew, SR dither"])
    c_sr = statistics.median(cpu["30° slew, SR dither"])
    print(f"target >= {TARGET_SPEEDUP:g}x real time (60 s in <= {T / TARGET_SPEEDUP:.1f} s): "
          f"30° SR-dither slew {T / w_sr:.1f}x on the wall clock "
          f"({'met' if T / w_sr >= TARGET_SPEEDUP else 'MISSED'}), {T / c_sr:.1f}x in CPU time "
          f"({'met' if T / c_sr >= TARGET_SPEEDUP else 'MISSED'})")
    for name in [n for n in contenders if n != base]:
        res = info[name]
        print(f"  {name}: slew time {res.slew_time:.2f} s, final error "  # type: ignore[attr-defined]
              f"{res.final_error_deg:.3g}°, drift "  # type: ignore[attr-defined]
              f"{res.momentum_drift:.2g} N m s, rhs/sample "  # type: ignore[attr-defined]
              f"{res.rhs_evaluations / (len(res.t) - 1):.0f}")  # type: ignore[attr-defined]

    # ------------------------------------------------------------------ table 2: pieces
    dyn = JointRateLoops(sc.model, sc.actuated_v, np.full(8, 100.0))
    q = sc.configuration(delta=[0.3, -0.5, 1.0, 0.2], attitude=[0.1, 0.2, 0.3, 0.9])
    v = sc.velocity(omega=[0.05, -0.03, 0.02], delta_dot=[0.2, 0.1, -0.3, 0.4])
    cmd = np.r_[0.1, 0.2, -0.1, 0.3, np.full(4, sc.rotor_speed)]
    f = dyn.interval_rhs(q, cmd)
    z = np.r_[0.001 * v, v]
    d = np.array([0.3, -0.5, 1.0, 0.2])
    hd = np.array([0.1, -0.2, 0.05])
    pieces: dict[str, Callable[[], object]] = {
        "right-hand side (rnea + aba + dIntegrate)": lambda: f(0.0, z),
        "one 10 ms interval (default dopri5)": lambda: dyn.step(q, v, cmd, 0.01),
        "one 10 ms interval (RK4 x2)": lambda: dyn.step(q, v, cmd, 0.01, method="rk4"),
        "pinv steering law": lambda: pinv(d, hd, 1.0),
        "SR-dither steering law": lambda: sr(d, hd, 1.0),
    }
    medians = per_call_medians(pieces, 5, lambda name: 300 if "interval" in name else 3000)
    print()
    print(f"{'per call':44s} {'[µs]':>8s}")
    for name, us in medians.items():
        print(f"{name:44s} {us:8.1f}")


if __name__ == "__main__":
    main()
