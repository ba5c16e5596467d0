"""Wall time of the closed-loop simulation on the planar arm (plain script).

Run: ``python benchmarks/bench_closed_loop.py [--repeat 9] [--duration 3.0]``

Scenario: the paper's planar arm, the EKF allocator (default parameters), the paper's PI
K = 6.56 + 13.74/s (Tustin), a ramp along the EKF's worst open-loop direction (Stage 3, N = 36)
at 0.3 m/s — the paper's 1 m/s ramp leaves the 1.2 m workspace after 1.2 s, so a 3 s run uses a
slower one (0.9 m travelled).

Table 1, one ``simulate_closed_loop`` run of ``--duration`` simulated seconds per variant:
median wall and CPU time over the repeats, the speed against real time (simulated / wall), the
ratio against the exact-ZOH lag model (``dynamics="lag"``) measured in the same run (each repeat
runs every variant in turn, so machine load affects all alike; the ratio is the median of the
per-repeat ratios), and the ODE right-hand-side evaluations per sample. Target: the default
rigid-body run (RK45, the default driver) ≥ 60× faster than real time (3 s in ≤ 50 ms).

Table 2, per call [µs], median over the repeats: the pieces of one sample of the rigid-body
loop — the right-hand side (one ``Robot.inverse_dynamics`` for the low-level torque on the
model, one ``Robot.forward_dynamics`` on the true robot) against the bare Pinocchio calls the
Robot methods wrap, one interval's integration (``solve_ivp`` RK45 vs the default driver of the
same RK45 steps), and the
allocator's step.
"""

from __future__ import annotations

import argparse
import os
import statistics
from collections.abc import Callable

import numpy as np
import pinocchio as pin
from benchtools import PAPER_PI, alternate, per_call_medians, planar_ramp

from overact_pin.allocators import make_allocator
from overact_pin.closed_loop import simulate_closed_loop
from overact_pin.closed_loop.plant import RigidBody, integrate
from overact_pin.maneuvers import PAPER_Q0

TARGET_SPEEDUP = 60.0  # the target: 3 s simulated in <= 50 ms


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=9)
    parser.add_argument("--duration", type=float, default=3.0)
    args = parser.parse_args()

    robot, alloc, ramp, direction = planar_ramp(0.3)
    T = args.duration

    variants: dict[str, dict[str, object]] = {
        "rigid, RK45, default": {},
        "rigid, RK45 through solve_ivp": {"integrator": "solve_ivp:RK45"},
        "rigid, RK45, model_error=0.2": {"model_error": 0.2},
        "rigid, solve_ivp:RK45, model_error=0.2": {"model_error": 0.2,
                                                   "integrator": "solve_ivp:RK45"},
        "lag (exact ZOH of the ideal loop)": {"dynamics": "lag"},
        "kinematic (q+ = q + Ts qd)": {"dynamics": "kinematic"},
    }
    base = "lag (exact ZOH of the ideal loop)"
    for kw in variants.values():  # warm up
        simulate_closed_loop(robot, alloc, PAPER_PI, ramp, 0.1, **kw)  # type: ignore[arg-type]
    wall, cpu, last = alternate(
        {name: lambda kw=kw: simulate_closed_loop(robot, alloc, PAPER_PI, ramp, T,
                                                  **kw)  # type: ignore[arg-type]
         for name, kw in variants.items()}, args.repeat)
    evals = {name: res.rhs_evaluations / res.n_steps  # type: ignore[attr-defined]
             for name, res in last.items()}

    print(f"planar arm, EKF, K = 6.56 + 13.74/s, ramp 0.3 m/s along {np.round(direction, 3)}, "
          f"{T:g} s simulated, {args.repeat} repeats, load average "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(f"{'variant':36s} {'wall [ms]':>10s} {'cpu [ms]':>9s} {'x real time':>12s} "
          f"{'/ lag':>7s} {'rhs/sample':>11s}")
    for name in variants:
        w = statistics.median(wall[name]) * 1e3
        c = statistics.median(cpu[name]) * 1e3
        ratio = statistics.median(a / b for a, b in zip(wall[name], wall[base], strict=True))
        print(f"{name:36s} {w:10.1f} {c:9.1f} {T / (w / 1e3):11.0f}x {ratio:6.2f}x "
              f"{evals[name]:11.1f}")
    w_default = statistics.median(wall["rigid, RK45, default"])
    w_ivp = statistics.median(wall["rigid, RK45 through solve_ivp"])
    print(f"target >= {TARGET_SPEEDUP:g}x real time ({T / TARGET_SPEEDUP * 1e3:.0f} ms): "
          f"RK45 (default) {'met' if T / w_default >= TARGET_SPEEDUP else 'MISSED'} "
          f"({T / w_default:.0f}x); the same steps through solve_ivp: {T / w_ivp:.0f}x")

    # ------------------------------------------------------------------ table 2: pieces
    q = np.array(PAPER_Q0)
    v = np.array([0.3, -0.5, 0.8])
    a = np.array([1.0, 2.0, -1.0])
    x = np.concatenate((q, v))
    model, data = robot.model, robot.data
    plant = RigidBody(robot, robot, 100.0)
    plant.qdot_d = np.array([0.5, -0.2, 0.1])
    pinv = make_allocator("pinv", robot)
    pieces: dict[str, Callable[[], object]] = {
        "RHS evaluation (inverse + forward dynamics)": lambda: plant(0.0, x),
        "  Robot.inverse_dynamics": lambda: robot.inverse_dynamics(q, v, a),
        "  bare pin.rnea": lambda: pin.rnea(model, data, q, v, a),
        "  Robot.forward_dynamics": lambda: robot.forward_dynamics(q, v, a),
        "  bare pin.aba": lambda: pin.aba(model, data, q, v, a),
        "one interval, solve_ivp RK45": lambda: integrate(plant, x, 0.0, 0.01,
                                                            "solve_ivp:RK45", 1e-4, 1e-7),
        "one interval, RK45 (default driver)": lambda: integrate(plant, x, 0.0, 0.01, "RK45",
                                                                   1e-4, 1e-7),
        "EKF allocator step": lambda: alloc.step(q, np.array([0.3, 0.1])),
        "pinv allocator step": lambda: pinv.step(q, np.array([0.3, 0.1])),
    }
    alloc.reset(q)
    medians = per_call_medians(pieces, args.repeat,
                               lambda name: 200 if "interval" in name else 2000)
    print()
    print(f"{'per call':44s} {'[µs]':>8s}")
    for name, us in medians.items():
        print(f"{name:44s} {us:8.2f}")
    nfev = integrate(plant, x, 0.0, 0.01, "RK45", 1e-4, 1e-7)[1]
    print(f"(one interval here takes {nfev} right-hand-side evaluations)")


if __name__ == "__main__":
    main()
