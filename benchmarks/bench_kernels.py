"""Compiled kernels (numba) against the numpy implementations, measured in one run.

Prints, with the machine's load average at the start and the end:

1. cold start: the first use of every kernel with an empty numba cache (a fresh
   ``NUMBA_CACHE_DIR`` in a subprocess), then the same in a second subprocess (warm cache:
   loading only); wall and CPU seconds;
2. one EKF step, planar arm and Panda: numpy ``EKF.step``, the compiled ``ekf_step`` fed by
   Pinocchio's ``Robot.kinematics``, the fused planar ``ekf_step_planar`` (kinematics in the
   kernel), and pink's ``solve_ik`` (DAQP, one position ``FrameTask``; ``pip install pin-pink
   daqp``, skipped otherwise), alternated round by round;
3. the paper's GA budget, 10 generations × 40 individuals × 36 directions (random individuals
   of the default search space, seeded): numpy ``evaluate_batch`` (1 process, and 2 processes
   each on half of a generation as the tuner's ``workers=2``) against the compiled
   ``evaluate_planar_batch`` (1 and 2 threads);
4. the planar closed loop's right-hand side: Pinocchio's RNEA + ABA through
   ``Robot.unchecked_dynamics`` (what ``closed_loop`` calls) against ``closed_loop_rhs``; and
   3 s of the closed loop's integration (300 intervals of 0.01 s): ``overact_pin.dopri.dopri5`` on
   the Pinocchio right-hand side against the compiled ``dopri5_planar_interval``.

Usage::

    python benchmarks/bench_kernels.py [--repeat 9] [--generations 10] [--sections 1234]

The machine may be shared: compare the ratios of one run (medians), not runs.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from overact_pin import Robot
from overact_pin.allocators import EKFParams, make_allocator
from overact_pin.maneuvers import ManeuverSuite
from overact_pin.open_loop import evaluate_batch
from overact_pin.tuning import SearchSpace

TS = 0.01

WARM_ALL = """
import time
t0 = time.perf_counter(); c0 = time.process_time()
import numpy as np
from overact_pin import Robot
from overact_pin.allocators import EKFParams
from overact_pin.maneuvers import ManeuverSuite
from overact_pin.kernels import classical as kc, ekf, maneuver, planar, planar_dynamics as pd
r = Robot.planar_3r()
t1 = time.perf_counter(); c1 = time.process_time()
geom = planar.planar_geometry(r)
maneuver.evaluate_planar_batch(r, [EKFParams()], ManeuverSuite(n_directions=2), geometry=geom)
t2 = time.perf_counter(); c2 = time.process_time()
p = EKFParams.default(3, 2); qd, rd = np.array(p.qd), np.array(p.rd)
kap = np.array([1000.0, 5.0, 1.0]); q = np.zeros(3); w = np.zeros(2)
_, J, H = r.kinematics(q); H = np.ascontiguousarray(H)
ekf.ekf_step(np.zeros(8), np.diag(qd), J, H, w, qd, rd, kap)
ekf.ekf_step_planar(q, w, np.zeros(8), np.diag(qd), qd, rd, kap, geom)
ekf.ekf_batch(np.zeros((1, 8)), np.diag(qd)[None], J[None], H[None], w[None], qd[None],
              rd[None], kap[None])
inert = pd.planar_inertia(r); g = pd.planar_gravity(r)
pd.closed_loop_rhs(np.zeros(6), np.zeros(3), 50.0, geom, inert, inert, g)
from overact_pin.dopri import TABLEAU_A, TABLEAU_B, TABLEAU_C, TABLEAU_E, dopri5
from overact_pin.kernels.dopri5 import dopri5_planar_interval
dopri5_planar_interval(np.zeros(6), 0.0, 0.01, 1e-4, 1e-7, TABLEAU_A, TABLEAU_B, TABLEAU_C,
                       TABLEAU_E, np.ones(3), np.zeros(3), np.zeros(3), False, 100.0, geom,
                       inert, inert, g)
one = np.ones(1)
kc.pinv_step(J, w, 1e-12); kc.dls_step(J, w, 0.01, False, 0.05); kc.gp_step(J, H, w, 1.0, 1e-12)
kc.pinv_batch(J[None], w[None], one); kc.dls_batch(J[None], w[None], one, one > 0, one)
kc.gp_batch(J[None], H[None], w[None], one, one)
t3 = time.perf_counter(); c3 = time.process_time()
print(f"{t1 - t0:.2f} {c1 - c0:.2f} {t2 - t1:.2f} {c2 - c1:.2f} {t3 - t2:.2f} {c3 - c2:.2f}")
"""


def cold_start() -> None:
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ("cold (empty cache)", "warm (cache loaded)"):
            out = subprocess.run([sys.executable, "-c", WARM_ALL], env=env, check=True,
                                 capture_output=True, text=True).stdout.split()
            t = [float(x) for x in out]
            print(f"  {label:<20} imports {t[0]:5.2f} s wall ({t[1]:5.2f} CPU) | manoeuvre "
                  f"kernel + planar {t[2]:5.2f} s ({t[3]:5.2f}) | all other kernels "
                  f"{t[4]:5.2f} s ({t[5]:5.2f}) | total {t[0] + t[2] + t[4]:5.2f} s wall "
                  f"({t[1] + t[3] + t[5]:5.2f} CPU)")


def alternate(contenders: dict[str, Callable[[], object]], number: int,
              repeat: int) -> dict[str, float]:
    """Median over ``repeat`` rounds of the mean time of ``number`` calls [µs], alternated."""
    runs: dict[str, list[float]] = {k: [] for k in contenders}
    for fn in contenders.values():
        fn()
    for _ in range(repeat):
        for name, fn in contenders.items():
            t0 = time.perf_counter()
            for _ in range(number):
                fn()
            runs[name].append((time.perf_counter() - t0) / number * 1e6)
    return {k: statistics.median(v) for k, v in runs.items()}


def pink_step(robot: Robot, q: np.ndarray, ydot: np.ndarray) -> Callable[[], object] | None:
    try:
        import pink
        from pink.tasks import FrameTask
    except ImportError:
        return None
    import pinocchio as pin

    configuration = pink.Configuration(robot.model, robot.model.createData(),
                                       robot.pin_configuration(q))
    cost = [1.0 if r in robot.rows else 0.0 for r in range(3)]
    task = FrameTask(robot.ee_frame, position_cost=cost, orientation_cost=0.0)
    target = configuration.get_transform_frame_to_world(robot.ee_frame).copy()
    shift = np.zeros(3)
    shift[list(robot.rows)] = ydot * TS
    target.translation = target.translation + shift
    task.set_target(pin.SE3(target))
    qp = robot.pin_configuration(q)

    def step() -> object:
        configuration.update(qp)
        return pink.solve_ik(configuration, [task], TS, solver="daqp")

    return step


def _ekf_contenders(rname: str, robot: Robot, q: np.ndarray,
                    u: np.ndarray) -> dict[str, Callable[[], object]]:
    from overact_pin.kernels.ekf import ekf_step, ekf_step_planar
    from overact_pin.kernels.planar import planar_geometry

    alloc = make_allocator("ekf", robot, ts=TS)
    alloc.reset(q)
    p = alloc.params
    qd, rd = np.array(p.qd), np.array(p.rd)
    kap = np.array([p.kappa_gain, p.kappa_exponent, 1.0])
    state = {"v": np.zeros(len(qd)), "P": np.diag(qd)}
    w = u * TS
    kinematics = robot.kinematics

    def numba_pin(state: dict[str, np.ndarray] = state) -> object:
        _, J, H = kinematics(q)
        v, P, _, _ = ekf_step(state["v"], state["P"], J, np.ascontiguousarray(H), w, qd, rd,
                              kap)
        state["v"], state["P"] = v, P
        return v

    contenders: dict[str, Callable[[], object]] = {
        "numpy EKF.step": lambda a=alloc: a.step(q, u),
        "numba ekf_step (+ Robot.kinematics)": numba_pin,
    }
    if rname == "planar_3r":
        geom = planar_geometry(robot)

        def fused(state: dict[str, np.ndarray] = state, geom: np.ndarray = geom) -> object:
            v, P, _, _ = ekf_step_planar(q, w, state["v"], state["P"], qd, rd, kap, geom)
            state["v"], state["P"] = v, P
            return v

        contenders["numba ekf_step_planar (kinematics inside)"] = fused
    pk = pink_step(robot, q, u)
    if pk is not None:
        contenders["pink solve_ik (daqp, one FrameTask)"] = pk
    return contenders


def ekf_steps(repeat: int) -> None:
    robots = {
        "planar_3r": (Robot.planar_3r(), np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3]),
                      np.array([1.0, 0.0])),
        "panda": (Robot.from_example_robot_data("panda", "panda_hand_tcp", output="position"),
                  np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8]), np.array([0.1, 0.0, 0.05])),
    }
    for rname, (robot, q, u) in robots.items():
        contenders = _ekf_contenders(rname, robot, q, u)
        res = alternate(contenders, 400, repeat)
        print(f"  {rname}:")
        base = res.get("pink solve_ik (daqp, one FrameTask)")
        for k, t in res.items():
            extra = f"  {t / base:5.3f} × pink" if base else ""
            print(f"    {k:<44} {t:8.2f} µs{extra}   {res['numpy EKF.step'] / t:5.1f}× "
                  "faster than numpy")
        if base is None:
            print("    (pink skipped: pip install pin-pink daqp)")


def _numpy_chunk(args: tuple[list[EKFParams], ManeuverSuite]) -> np.ndarray:
    params, suite = args
    return evaluate_batch(Robot.planar_3r(), params, suite).criteria


def ga_budget(generations: int) -> None:
    from overact_pin.kernels.maneuver import evaluate_planar_batch
    from overact_pin.kernels.planar import planar_geometry

    robot = Robot.planar_3r()
    suite = ManeuverSuite(n_directions=36)
    space = SearchSpace.default(robot)
    rng = np.random.default_rng(2017)
    lo, hi = np.asarray(space.lower), np.asarray(space.upper)
    gens = [[space.to_params(g) for g in lo + (hi - lo) * rng.uniform(size=(40, space.size))]
            for _ in range(generations)]
    geom = planar_geometry(robot)
    t0 = time.perf_counter()
    radius = suite.saturation_radius(robot)  # the numpy path recomputes it per evaluation
    t_radius = time.perf_counter() - t0
    evaluate_planar_batch(robot, gens[0][:1], suite, geometry=geom)  # compiled / loaded
    times: dict[str, float] = {}
    worst = 0.0
    with ProcessPoolExecutor(max_workers=2) as pool:
        list(pool.map(_numpy_chunk, [(gens[0][:1], suite)] * 2))  # workers started
        t_numpy1 = t_numpy2 = t_numba1 = t_numba2 = 0.0
        for params in gens:  # contenders alternate generation by generation
            t0 = time.perf_counter()
            ev = evaluate_batch(robot, params, suite)
            t1 = time.perf_counter()
            list(pool.map(_numpy_chunk, [(params[:20], suite), (params[20:], suite)]))
            t2 = time.perf_counter()
            k1 = evaluate_planar_batch(robot, params, suite, geometry=geom, radius=radius,
                                       workers=1)
            t3 = time.perf_counter()
            evaluate_planar_batch(robot, params, suite, geometry=geom, radius=radius,
                                  workers=2)
            t4 = time.perf_counter()
            t_numpy1 += t1 - t0
            t_numpy2 += t2 - t1
            t_numba1 += t3 - t2
            t_numba2 += t4 - t3
            ok = ~(np.abs(k1.deviation_deg - ev.deviation_deg) > 1e-10).any(axis=1)
            if ok.any():
                worst = max(worst, float(np.abs(k1.criteria - ev.criteria)[ok].max()))
    times = {"numpy, 1 process": t_numpy1, "numpy, 2 processes": t_numpy2,
             "numba, 1 thread": t_numba1, "numba, 2 threads": t_numba2}
    print(f"  {generations} generations × 40 individuals × 36 directions (total seconds):")
    for k, t in times.items():
        print(f"    {k:<22} {t:7.2f} s")
    print(f"    ratios: numpy 1 proc / numba 1 thread = {t_numpy1 / t_numba1:.1f}×, "
          f"numpy 2 procs / numba 2 threads = {t_numpy2 / t_numba2:.1f}× (target ≥ 4×)")
    print(f"    criteria agreement on individuals whose rows all agree to 1e-10: {worst:.2g}")
    print(f"    (suite.saturation_radius costs {t_radius:.2f} s per call; the numpy path pays it "
          "once per evaluate_batch call, the numba runs above got it precomputed)")


def closed_loop_rhs_cost(repeat: int) -> None:
    from overact_pin.kernels.planar import planar_geometry
    from overact_pin.kernels.planar_dynamics import closed_loop_rhs, planar_gravity, planar_inertia

    robot = Robot.planar_3r()
    model = robot.with_inertia_scale([1.2, 0.8, 1.1])
    geom, inert, inert_m, g = (planar_geometry(robot), planar_inertia(robot),
                               planar_inertia(model), planar_gravity(robot))
    forward = robot.unchecked_dynamics()[1]
    inverse = model.unchecked_dynamics()[0]
    x = np.array([2.6, 2.1, 2.1, 0.3, -0.2, 0.5])
    qdot_d = np.array([1.0, -0.5, 0.2])
    kw, n = 50.0, 3

    def pin_rhs() -> object:
        q, v = x[:n], x[n:]
        return np.concatenate((v, forward(q, v, inverse(q, v, kw * (qdot_d - v)))))

    res = alternate({"Pinocchio RNEA + ABA (closed_loop today)": pin_rhs,
                     "numba closed_loop_rhs": lambda: closed_loop_rhs(x, qdot_d, kw, geom, inert,
                                                                      inert_m, g)},
                    2000, repeat)
    a, b = res.values()
    for k, t in res.items():
        print(f"    {k:<44} {t:8.2f} µs")
    print(f"    ratio {a / b:.1f}×")
    # 3 s simulated: the integration part of the closed loop
    from overact_pin.closed_loop import DEFAULT_ATOL, DEFAULT_KW, DEFAULT_RTOL
    from overact_pin.dopri import TABLEAU_A, TABLEAU_B, TABLEAU_C, TABLEAU_E, dopri5
    from overact_pin.kernels.dopri5 import dopri5_planar_interval

    held = {"qdot_d": qdot_d}

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        q, v = x[:n], x[n:]
        return np.concatenate((v, forward(q, v, inverse(q, v, DEFAULT_KW * (held["qdot_d"]
                                                                           - v)))))

    x0 = np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3, 0.0, 0.0, 0.0])
    cmds = [np.sin(0.05 * k + np.arange(n)) for k in range(300)]

    def run_numpy() -> np.ndarray:
        x = x0
        for k in range(300):
            held["qdot_d"] = cmds[k]
            x, _ = dopri5(rhs, x, k * 0.01, (k + 1) * 0.01, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL)
        return x

    zero = np.zeros(3)

    def run_numba() -> np.ndarray:
        x = x0
        for k in range(300):
            x, _, _ = dopri5_planar_interval(x, k * 0.01, (k + 1) * 0.01, DEFAULT_RTOL,
                                             DEFAULT_ATOL, TABLEAU_A, TABLEAU_B,
                                             TABLEAU_C, TABLEAU_E, cmds[k], zero, zero,
                                             False, DEFAULT_KW, geom, inert, inert_m, g)
        return x

    res = alternate({"numpy dopri5 + Pinocchio, 3 s simulated": run_numpy,
                     "numba dopri5_planar_interval, 3 s simulated": run_numba}, 1, repeat)
    a, b = res.values()
    for k, t in res.items():
        print(f"    {k:<44} {t / 1e3:8.2f} ms = {3.0 / (t * 1e-6):7.0f}× real time")
    print(f"    ratio {a / b:.1f}×; free-running 3 s, max |x_numba − x_numpy| = "
          f"{float(np.abs(run_numba() - run_numpy()).max()):.2g}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=9)
    parser.add_argument("--generations", type=int, default=10)
    parser.add_argument("--sections", default="1234",
                        help="which sections to run, e.g. 24 (default: all)")
    args = parser.parse_args()
    print(f"load average at start: {os.getloadavg()}  (cores: {os.cpu_count()})")
    if "1" in args.sections:
        print("1. cold start / warm cache (subprocesses):")
        cold_start()
    if "2" in args.sections:
        print("2. one EKF step (medians):")
        ekf_steps(args.repeat)
    if "3" in args.sections:
        print("3. GA budget:")
        ga_budget(args.generations)
    if "4" in args.sections:
        print("4. planar closed loop: right-hand side and 3 s of integration (medians):")
        closed_loop_rhs_cost(args.repeat)
    print(f"load average at end: {os.getloadavg()}")


if __name__ == "__main__":
    main()
