"""Benchmark of overact_pin.structured: the general tuner against today's tools.

Run: ``python benchmarks/bench_structured.py [--repeats N]``. Prints:

1. the paper's PI problem (box [8, 12]^2, c_max = 0.66) through the general tool
   (:func:`overact_pin.hinf.synthesize_pi`, now a thin case of ``tune_structured``) against the
   dedicated Nelder-Mead implementation it replaced
   (:func:`overact_pin.hinf.reference.synthesize_pi_reference`), alternated within each
   repeat, wall and CPU time (target ratio <= 1.5);
2. a 10-parameter MIMO problem (2x2 decoupling gain + two PIDs with a fixed derivative filter)
   on the coupled model of spec §5 over 27 models (t1, t2, c grid 3 x 3 x 3), with 2 workers
   (target <= 10 s), today's defaults against the settings before (an active set of models,
   BFGS restarts before the bundle polish, 20 points per decade: ``active=True,
   polish="full", points_per_decade=20``), alternated;
3. the objective evaluation of one candidate of that problem (every requirement on every model:
   grid, peak refinement, stability) against a loop over the same models of python-control
   ``frequency_response`` on the same grid + ``control.norm`` per requirement, with the closed
   loops built by ``control.interconnect`` per candidate (as an optimiser must) and prebuilt
   (target >= 20x).

Every figure is the median of ``--repeats`` runs; the machine load (1-minute load average over
the core count) is printed with them, since other jobs share the machine.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
import warnings

import control
import numpy as np

from overact_pin.hinf import synthesize_pi
from overact_pin.hinf.reference import synthesize_pi_reference
from overact_pin.structured import PID, Gain, Margins, ModelSet, Sensitivity, tune_structured
from overact_pin.structured.problem import StructuredProblem

BOX = ((8.0, 12.0), (8.0, 12.0))
C_PAPER = 0.66


def coupled(t1, t2, c):
    Cc = np.array([[1.0, c], [c, 1.0]])
    A = np.block([[-t2 * Cc, np.zeros((2, 2))], [np.eye(2), np.zeros((2, 2))]])
    B = np.vstack([t1 * Cc, np.zeros((2, 2))])
    C = np.hstack([np.zeros((2, 2)), np.eye(2)])
    return control.ss(A, B, C, np.zeros((2, 2)), inputs=["u1", "u2"], outputs=["y1", "y2"])


def err():
    return control.ss([], np.zeros((0, 4)), np.zeros((2, 0)), [[1, 0, -1, 0], [0, 1, 0, -1]],
                      inputs=["r1", "r2", "y1", "y2"], outputs=["e1", "e2"])


def mimo_problem():
    s = control.tf("s")
    plants = ModelSet.grid(coupled, {"t1": (8.0, 12.0), "t2": (8.0, 12.0), "c": (-0.5, 0.5)},
                           points=3, certify_points=None)
    blocks = [Gain("D", ["v1", "v2"], ["u1", "u2"]),
              PID("K1", "e1", "v1", kp=1.0, ki=0.5, kd=0.01, tf=0.01),
              PID("K2", "e2", "v2", kp=1.0, ki=0.5, kd=0.01, tf=0.01)]
    reqs = [Sensitivity(("y1", "y2"), max_gain=s**2 / (s**2 + 4.2 * s + 9)),
            Margins("u1", gain_margin=6.0, phase_margin=45.0, hard=True),
            Margins("u2", gain_margin=6.0, phase_margin=45.0, hard=True)]
    kw = dict(inputs=["r1", "r2"], points=["y1", "y2", "u1", "u2"])
    return [plants, err(), *blocks], reqs, kw


def load() -> str:
    la = os.getloadavg()[0]
    return f"load {la:.2f} on {os.cpu_count()} cores"


def main() -> None:
    # the closed loops built for the baseline leave r1, r2 unused: python-control warns
    warnings.filterwarnings("ignore", message="Unused input", category=UserWarning)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--parts", default="123", help="which parts to run (default 123)")
    args = parser.parse_args()
    r = args.repeats
    if "1" in args.parts:
        paper(r)
    if "2" in args.parts or "3" in args.parts:
        mimo(r, args.parts)


def paper(r: int) -> None:
    """Part 1: the paper's problem, general tool against the dedicated reference."""
    t_gen, t_old, c_gen, c_old = [], [], [], []
    for _ in range(r):
        t0, c0 = time.perf_counter(), time.process_time()
        new = synthesize_pi(*BOX, C_PAPER)
        t_gen.append(time.perf_counter() - t0)
        c_gen.append(time.process_time() - c0)
        t0, c0 = time.perf_counter(), time.process_time()
        old = synthesize_pi_reference(*BOX, C_PAPER)
        t_old.append(time.perf_counter() - t0)
        c_old.append(time.process_time() - c0)
    g, o = statistics.median(t_gen), statistics.median(t_old)
    cg, co = statistics.median(c_gen), statistics.median(c_old)
    print(f"paper PI problem, median of {r} ({load()}):")
    print(f"  synthesize_pi (general tool)  wall {g:7.3f} s  cpu {cg:7.3f} s  gains "
          f"{new.kp:.5f} {new.ki:.5f}  gamma {new.gamma_perf:.8f}")
    print(f"  reference (Nelder-Mead)       wall {o:7.3f} s  cpu {co:7.3f} s  gains "
          f"{old.kp:.5f} {old.ki:.5f}  gamma {old.gamma_perf:.8f}")
    print(f"  ratio general / reference: wall {g / o:.2f}, cpu {cg / co:.2f} (target <= 1.5)")


def mimo(r: int, parts: str) -> None:
    """Parts 2 and 3: the MIMO problem over 27 models, and the evaluation per candidate."""
    systems, reqs, kw = mimo_problem()
    prob = StructuredProblem(systems, reqs, **kw)
    x = prob.initial
    if "2" in parts:  # the MIMO problem over 27 models, 2 workers
        # the settings before session 3's speed-up (an active set of models from the start,
        # BFGS restarts before the bundle polish, a grid of 20 points per decade) against
        # today's defaults, alternated
        contenders = {"defaults (27 models, bundle, 10 per decade)": {},
                      "before (active set, BFGS + bundle, 20/dec)": dict(
                          active=True, polish="full", points_per_decade=20)}
        times: dict[str, list[float]] = {k: [] for k in contenders}
        out = {}
        for _ in range(r):
            for name, extra in contenders.items():
                t0 = time.perf_counter()
                out[name] = tune_structured(systems, reqs, n_starts=4, rng=0, workers=2,
                                            **kw, **extra)
                times[name].append(time.perf_counter() - t0)
        print(f"MIMO, {x.size} parameters, {prob.net.n_models} models, 2 workers, 4 starts, "
              f"median of {r} ({load()}), target <= 10 s:")
        for name, res in out.items():
            print(f"  {name:45s} {statistics.median(times[name]):6.2f} s  feasible "
                  f"{res.feasible}, soft {res.soft_value:.6f}, hard {res.hard_value:.6f}, "
                  f"certification rounds {res.rounds}")
        first, second = (statistics.median(v) for v in times.values())
        print(f"  ratio before / defaults: {second / first:.2f}")
        x = next(iter(out.values())).x
    if "3" not in parts:
        return
    # 3. objective evaluation per candidate
    eng = prob.engines[0]
    omega = eng.omega
    labels = list(systems[0].labels)

    def build():
        blocks = [b.system(x[sl]) for b, sl in zip(prob.net.blocks, prob.net.param_slices,
                                                   strict=True)]
        out = []
        for lab in labels:
            G = coupled(**lab)
            for k in (1, 2):  # S at u_k for the margins, plus S at y for the template
                inj = control.summing_junction([f"u{k}c", f"d{k}"], f"u{k}")
                D = blocks[0].copy()
                D.output_labels = ["u1c" if k == 1 else "u1", "u2c" if k == 2 else "u2"]
                out.append(control.interconnect([G, err(), D, blocks[1], blocks[2], inj],
                                                inplist=[f"d{k}"], outlist=[f"u{k}"]))
            injy = control.ss([], np.zeros((0, 4)), np.zeros((2, 0)),
                              [[1, 1, 0, 0], [0, 0, 1, 1]], inputs=["y1c", "dy1", "y2c", "dy2"],
                              outputs=["y1", "y2"])
            Gy = G.copy()
            Gy.output_labels = ["y1c", "y2c"]
            out.append(control.interconnect([Gy, err(), blocks[0], blocks[1], blocks[2], injy],
                                            inplist=["dy1", "dy2"], outlist=["y1", "y2"]))
        return out

    def baseline(systems_cl):
        worst = 0.0
        for sysc in systems_cl:
            fr = control.frequency_response(sysc, omega)
            worst = max(worst, float(np.max(np.abs(fr.magnitude))))
            worst = max(worst, float(control.norm(sysc, "inf")))
        return worst

    pre = build()
    times: dict[str, list[float]] = {"ours": [], "pc_built": [], "pc_prebuilt": []}
    for _ in range(r):
        t0 = time.perf_counter()
        for _ in range(20):
            eng.evaluate(x)
        times["ours"].append((time.perf_counter() - t0) / 20)
        t0 = time.perf_counter()
        baseline(build())
        times["pc_built"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        baseline(pre)
        times["pc_prebuilt"].append(time.perf_counter() - t0)
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"objective per candidate, {len(labels)} models x {len(reqs)} requirements, "
          f"{omega.size} frequencies ({load()}):")
    print(f"  ours (grid + refinement + poles)       {med['ours'] * 1e3:8.2f} ms")
    print(f"  python-control, built per candidate    {med['pc_built'] * 1e3:8.2f} ms  "
          f"ratio {med['pc_built'] / med['ours']:.1f}x (target >= 20x)")
    print(f"  python-control, prebuilt systems       {med['pc_prebuilt'] * 1e3:8.2f} ms  "
          f"ratio {med['pc_prebuilt'] / med['ours']:.1f}x")


if __name__ == "__main__":
    main()
