"""``overact-pin design``: robust structured H∞ PI (or PID) of the outer loop (paper §5).

Designs K(s) for the per-axis model t1/(s (s + t2)) over the box ``--t1 LO HI`` x ``--t2 LO HI``
(see :func:`overact_pin.hinf.synthesize_pi`), prints the gains, the achieved γ = ‖S/S_des‖∞ and
the margin on ‖T_c‖∞ < 1/c_max, and writes ``design.json`` (+ ``design.npz``, loadable with
:meth:`overact_pin.hinf.PIDesign.load`) and ``design.png`` (paper Fig 11) to ``--out``: a new or
empty folder, a design run of the same settings, or the folder of a ``tune``/``identify`` run
(:mod:`overact_pin.pipeline.marker`; ``--force`` replaces another run).

Example
-------
``overact-pin design --t1 8 12 --t2 8 12 --cmax 0.66 --out runs/design``
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..paper import C_MAX, TEMPLATE_WD, TEMPLATE_XI

#: File names written by the command.
OUTPUT = "design"
FIGURE = "design.png"
#: Everything the command may write (recorded in the run marker).
FILES = (f"{OUTPUT}.json", f"{OUTPUT}.npz", FIGURE)


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``design`` sub-command."""
    p = sub.add_parser(
        "design",
        help="robust H-infinity PI/PID for a box of (t1, t2) models and a coupling bound c_max",
        description="Minimise the worst-case ||S/S_des||_inf over the (t1, t2) box subject to "
                    "||T_c||_inf < 1/c_max and stability (paper §5); write design.json and the "
                    "paper's Fig 11 (design.png).",
    )
    p.add_argument("--t1", nargs=2, type=float, metavar=("LO", "HI"), required=True,
                   help="bounds of t1 [1/s] (LO = HI: no uncertainty)")
    p.add_argument("--t2", nargs=2, type=float, metavar=("LO", "HI"), required=True,
                   help="bounds of t2 [1/s]")
    p.add_argument("--cmax", type=float, required=True,
                   help=f"cross-coupling bound c_max, 0 <= c_max < 1 (paper: {C_MAX})")
    p.add_argument("--xi", type=float, default=TEMPLATE_XI,
                   help=f"template damping (default {TEMPLATE_XI}, paper §5)")
    p.add_argument("--wd", type=float, default=TEMPLATE_WD,
                   help=f"template bandwidth [rad/s] (default {TEMPLATE_WD:g}, paper §5)")
    p.add_argument("--structure", default="pi",
                   help="'pi' (kp + ki/s, default) or 'pid' (kp + ki/s + kd s/(1 + s/n_f))")
    p.add_argument("--n-f", type=float, default=None,
                   help="PID derivative filter [rad/s] (default 10 max(wd, t2_hi))")
    p.add_argument("--gamma-max", type=float, default=None,
                   help="required level: fail unless ||S/S_des||_inf <= GAMMA_MAX")
    p.add_argument("--seed", type=int, default=0, help="seed of the random starts (default 0)")
    p.add_argument("--out", default="design_run",
                   help="output folder: empty, or a design run of the same settings, or beside a "
                        "tune/identify run (default: design_run)")
    p.add_argument("--force", action="store_true",
                   help="replace the run in --out (another command's, or other settings')")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Design, print the gains and margins, write design.json and design.png."""
    from ..hinf import synthesize_pi
    from ..pipeline.marker import claim, settings_digest
    from ..plots import save_figure

    settings = {k: getattr(args, k) for k in ("t1", "t2", "cmax", "xi", "wd", "structure",
                                              "n_f", "gamma_max", "seed")}
    d = synthesize_pi(tuple(args.t1), tuple(args.t2), args.cmax, xi=args.xi, wd=args.wd,
                      rng=args.seed, structure=args.structure, n_f=args.n_f,
                      gamma_max=args.gamma_max)
    out = claim(Path(args.out), "design", settings_digest(settings), files=FILES,
                overwrite=args.force)  # after the design: bad input writes nothing
    json_path = d.save(out / OUTPUT)
    fig_path = save_figure(d.plot(), out / FIGURE)

    k = f"{d.kp:.6g} + {d.ki:.6g}/s"
    if d.structure == "pid":
        k += f" + {d.kd:.6g} s/(1 + s/{d.n_f:.6g})"
    print(f"robust {d.structure.upper()} for t1 in [{d.t1_bounds[0]:g}, {d.t1_bounds[1]:g}], "
          f"t2 in [{d.t2_bounds[0]:g}, {d.t2_bounds[1]:g}] 1/s, c_max = {d.c_max:g}, "
          f"xi = {d.xi:g}, wd = {d.wd:g} rad/s")
    print(f"  K(s) = {k}")
    print(f"  gamma = ||S/S_des||_inf = {d.gamma_perf:.6g}   (worst model t1 = "
          f"{d.worst_perf_model[0]:g}, t2 = {d.worst_perf_model[1]:g})")
    print(f"  ||T_c||_inf = {d.gamma_coupling:.6g} < 1/c_max = {d.coupling_bound:.6g}   "
          f"(margin {d.coupling_margin:.3g}, {100 * d.coupling_margin_rel:.3g} %; worst model "
          f"t1 = {d.worst_coupling_model[0]:g}, t2 = {d.worst_coupling_model[1]:g})")
    print(f"  stable on the {len(d.models)}-model check grid; slowest closed-loop pole at "
          f"the vertices: Re = {d.vertex_poles.real.max():.4g} rad/s")
    print(f"  wrote {json_path}, {json_path.with_suffix('.npz')}, {fig_path}")
    return 0
