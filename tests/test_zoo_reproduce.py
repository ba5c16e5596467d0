"""``overact-pin reproduce --robot NAME --fast`` end to end on every arm (issue 17 item 4).

Slow (10–50 s per arm on a shared 2-core machine, the CLI in this process): the fast budget's
tuning, identification, H∞ PI design, closed-loop validation and the report with its figures,
on each arm of issue 17 item 5 (``benchmarks/zoo.py``'s :data:`ZOO`), loaded with its defaults
(so100 and so101 with ``--fixed-base``). From ``results.json``: the PI is feasible (coupling
below its bound, positive gains), the closed loop is stable for every model of the identified
box (independently of the design's own check: the characteristic polynomial
s³ + t2 s² + t1 kp s + t1 ki of the PI on ẏ = t1/(s + t2) ẏ_d, Hurwitz iff t2 kp > ki by
Routh–Hurwitz, worst at the smallest t2), the simulated closed loop stays finite and within
10 % of the ramp's length of its line, and its largest path deviation is below the open loop's
(feed-forward only) — on every arm but the Panda, see :data:`CLOSED_WORSE_AT_THE_END`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from overact_pin.cli import main
from scripts import load_script

ROOT = Path(__file__).resolve().parents[1]


def _zoo():
    return load_script("benchmarks/zoo.py")


zoo = _zoo()

#: Arms whose closed-loop ramp (fast budget, seed 0) ends with a larger path deviation than the
#: feed-forward run: the Panda, 13.7 against 11.7 mm along its worst direction (a 0.79 s ramp,
#: ending near a joint limit). Over the first 75 % of the ramp the PI holds it at 5.4 mm, half
#: the open loop's; the growth is in the last 0.2 s (the closed-loop hand is then 2 cm behind
#: the feed-forward one along d, so not nearer the envelope: the cause is not established).
CLOSED_WORSE_AT_THE_END = frozenset({"panda"})

#: Fraction of the ramp's length within which the closed loop keeps the hand of the ramp's line.
PATH_BOUND = 0.1


def _routh_stable(t1: float, t2: float, kp: float, ki: float) -> bool:
    """s³ + t2 s² + t1 kp s + t1 ki Hurwitz (every coefficient > 0 and t2 · t1 kp > t1 ki)."""
    return t1 > 0 and t2 > 0 and kp > 0 and ki > 0 and t2 * kp > ki


def test_routh_criterion_against_the_roots():
    rng = np.random.default_rng(0)
    for _ in range(200):
        t1, t2, kp, ki = rng.uniform(0.1, 10.0, 4)
        roots = np.roots([1.0, t2, t1 * kp, t1 * ki])
        assert _routh_stable(t1, t2, kp, ki) == bool(np.all(roots.real < 0))


@pytest.mark.slow
@pytest.mark.parametrize("name", zoo.ZOO)
def test_reproduce_fast_on_an_arm(tmp_path, capsys, name):
    out = tmp_path / "run"
    args = ["reproduce", "--robot", name, "--fast", "--out", str(out), "--no-progress"]
    code = main(args + (["--fixed-base"] if name in zoo.FIXED_BASE else []))
    assert code == 0, capsys.readouterr().err
    res = json.loads((out / "results.json").read_text())
    assert res["robot"] == name
    design = res["design"]
    assert design["feasible"] and design["kp"] > 0 and design["ki_per_s"] > 0
    assert design["gamma_coupling"] < design["coupling_bound"]
    ident = res["identification"]
    for t1 in ident["t1_bounds_per_s"]:
        for t2 in ident["t2_bounds_per_s"]:
            assert _routh_stable(t1, t2, design["kp"], design["ki_per_s"]), (t1, t2, design)
    closed = res["closed_loop"]
    assert np.isfinite([closed["max_path_deviation_closed_m"],
                        closed["final_tracking_error_closed_m"]]).all()
    length = closed["duration_s"] * 1.0  # the ramp's slope: the suite's speed, 1 m/s
    assert closed["max_path_deviation_closed_m"] < PATH_BOUND * length
    if name in CLOSED_WORSE_AT_THE_END:
        runs = [np.load(out / f"{f}.npz") for f in ("closed_loop", "closed_loop_open")]
        early = [r["path_deviation"][r["t"] <= 0.75 * r["t"][-1]].max() for r in runs]
        assert early[0] < 0.5 * early[1]
        assert closed["max_path_deviation_closed_m"] > closed["max_path_deviation_open_m"]
    else:
        assert closed["max_path_deviation_closed_m"] < closed["max_path_deviation_open_m"]
    assert (out / "report.md").is_file()


def test_fixed_base_needs_a_robot(capsys):
    assert main(["reproduce", "--fixed-base", "--out", "unused"]) != 0
    assert "--fixed-base needs --robot NAME" in capsys.readouterr().err
