"""Benchmark of overact_pin.hinf: synthesis wall time and the vectorised frequency evaluation.

Run: ``python benchmarks/bench_hinf.py [--repeats N]``. Prints one table:

- wall time of ``synthesize_pi`` on the 3 x 3 (t1, t2) grid with 2000 frequencies (box
  [8, 12]^2, c_max = 0.66), including the exact slycot check on the 7 x 7 grid;
- cost per candidate (gains) of evaluating |S/S_des| and |T_c| on the 9 models x 2000
  frequencies: the vectorised polynomial evaluation (grid only, and grid + peak refinement as
  the optimiser uses it; one candidate at a time and 16 at once) against a loop of python-control
  ``frequency_response`` over the same models and frequencies (with the transfer functions
  built per candidate, as an optimiser must, and prebuilt).

Every figure is the median of ``--repeats`` runs. Targets: vectorised >= 7x faster per
candidate; whole synthesis <= 2 s.
"""

from __future__ import annotations

import argparse
import statistics
import time

import control
import numpy as np

from overact_pin import hinf

BOX = ((8.0, 12.0), (8.0, 12.0))
C_MAX = 0.66
N_FREQ = 2000


def median_times(contenders: dict, repeats: int) -> dict:
    """Median over ``repeats`` of the mean time of ``inner`` calls of each contender [s].

    ``contenders`` maps a name to ``(fn, inner)``; the contenders are timed in turn within each
    repeat, so a change of machine load affects all of them alike and the ratios stay fair.
    """
    times: dict = {name: [] for name in contenders}
    for _ in range(repeats):
        for name, (fn, inner) in contenders.items():
            t0 = time.perf_counter()
            for _ in range(inner):
                fn()
            times[name].append((time.perf_counter() - t0) / inner)
    return {name: statistics.median(t) for name, t in times.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    r = args.repeats

    models = hinf._model_grid(*BOX, (3, 3))
    omega = hinf.default_frequencies(BOX[1], hinf.DEFAULT_WD, n_f=None, n_freq=N_FREQ)
    struct = hinf.ControllerStructure.pi()
    fam = hinf._Family(struct, models, hinf.DEFAULT_XI, hinf.DEFAULT_WD, omega)
    gains = np.array([6.56, 13.74])
    batch = np.tile(gains, (16, 1)) * np.linspace(0.8, 1.2, 16)[:, None]

    def loop_pc(prebuilt=None):
        peak = 0.0
        systems = prebuilt or [s for t1, t2 in models
                               for s in hinf.closed_loop_transfers(struct, gains, t1, t2)]
        for sys in systems:
            peak = max(peak, float(np.max(control.frequency_response(sys, omega).magnitude)))
        return peak

    prebuilt = [s for t1, t2 in models for s in hinf.closed_loop_transfers(struct, gains, t1, t2)]
    # same answer from both (grid maxima of the 18 responses)
    mag = np.concatenate(fam.magnitudes(gains[None]), axis=1)
    assert np.isclose(mag.max(), loop_pc(prebuilt), rtol=1e-12)

    t = median_times({
        "pc": (loop_pc, 5),
        "pc_pre": (lambda: loop_pc(prebuilt), 5),
        "grid": (lambda: fam.magnitudes(gains[None]), 100),
        "peaks": (lambda: fam.peaks(gains[None]), 100),
        "batch": (lambda: fam.peaks(batch), 10),
    }, r)
    t_pc, t_pc_pre, t_grid, t_peaks = t["pc"], t["pc_pre"], t["grid"], t["peaks"]
    t_batch = t["batch"] / len(batch)
    t_synth = median_times({"synth": (lambda: hinf.synthesize_pi(*BOX, C_MAX, grid=(3, 3),
                                                                 n_freq=N_FREQ), 1)},
                           max(3, r // 2))["synth"]
    d = hinf.synthesize_pi(*BOX, C_MAX, grid=(3, 3), n_freq=N_FREQ)

    rows = [
        ("python-control frequency_response loop (TFs built per candidate)", t_pc, None),
        ("python-control frequency_response loop (TFs prebuilt)", t_pc_pre, None),
        ("vectorised, grid only", t_grid, t_pc_pre / t_grid),
        ("vectorised, grid + peak refinement (optimiser)", t_peaks, t_pc_pre / t_peaks),
        ("vectorised, grid + refinement, 16 candidates at once", t_batch, t_pc_pre / t_batch),
    ]
    print(f"hinf benchmark: box t1, t2 in {list(BOX[0])} x {list(BOX[1])}, c_max = {C_MAX}, "
          f"{len(models)} models x {N_FREQ} frequencies, median of {r} repeats")
    print(f"{'per candidate (9 models x 2 transfers)':<66}{'time':>12}{'speed-up':>10}")
    for name, t, ratio in rows:
        print(f"{name:<66}{t * 1e3:>9.3f} ms{'' if ratio is None else f'{ratio:>9.1f}x':>10}")
    print(f"{'ratio, python-control prebuilt / vectorised with refinement':<66}"
          f"{t_pc_pre / t_peaks:>12.1f}x   (target >= 7x)")
    print(f"{'synthesize_pi, 3x3 grid, 2000 frequencies, 7x7 exact check':<66}"
          f"{t_synth:>10.3f} s   (target <= 2 s)")
    print(f"  -> kp = {d.kp:.5g}, ki = {d.ki:.5g}, gamma = {d.gamma_perf:.5g}, "
          f"||T_c|| = {d.gamma_coupling:.5g} < {d.coupling_bound:.5g}")


if __name__ == "__main__":
    main()
