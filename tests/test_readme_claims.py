"""The README's sentences on run time and joint velocity limits, tied to runs (issue 10 item 8).

- The run time is a measurement: ``benchmarks/bench_reproduce.py --record`` writes it with the
  machine's load and core count to ``benchmarks/records/bench_reproduce.json``, and the README
  sentence must be that record's rendering (no figure typed by hand).
- "the closed loop of the table commands up to 11.1 rad/s … 16.5 mm becomes 16.1 mm": the
  closed loop of the pinned seed-0 full-budget run (tests/data/reproduce_seed0.json, itself tied
  to a fresh run by test_reproduce_reference.py) rebuilt from its recorded allocator and PI,
  without and with ``rate_limits=True``.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import control
import numpy as np

from overact_pin import Ramp, Robot, make_allocator, simulate_closed_loop
from overact_pin.allocators import EKFParams
from overact_pin.paper import GA_GENERATIONS, GA_POPULATION
from scripts import load_script

ROOT = Path(__file__).resolve().parents[1]
README = " ".join((ROOT / "README.md").read_text(encoding="utf-8").split())
RECORD = ROOT / "benchmarks" / "records" / "bench_reproduce.json"
PINNED = json.loads((ROOT / "tests" / "data" / "reproduce_seed0.json").read_text())["full"]


def _bench():
    return load_script("benchmarks/bench_reproduce.py")


def test_run_time_sentence_is_the_recorded_measurement():
    record = json.loads(RECORD.read_text(encoding="utf-8"))
    assert record["budget"] == {"generations": GA_GENERATIONS, "population": GA_POPULATION,
                                "directions": 36}  # the paper's budget, the README's table
    assert record["workers"] == 2 and record["repeats"] >= 3
    sentence = _bench().readme_sentence(record)
    assert sentence in README
    assert str(record["workers"]) in sentence and f"{record['cpu_count']}-core" in sentence
    assert not re.search(r"about \d+ s", README)  # no unmeasured figure beside it


def test_readme_sentence_changes_with_the_record():
    bench = _bench()
    record = json.loads(RECORD.read_text(encoding="utf-8"))
    slower = {**record, "total_wall_s": {k: v + 10.0 for k, v in record["total_wall_s"].items()}}
    assert bench.readme_sentence(slower) != bench.readme_sentence(record)
    assert bench.readme_sentence(slower) not in README


def _pinned_closed_loop(rate_limits: bool):
    robot = Robot.planar_3r()
    chosen = PINNED["tuning"]["chosen_params"]
    params = EKFParams(qd=tuple(chosen["qd"]), rd=tuple(chosen["rd"]), kappa=chosen["kappa"],
                       kappa_gain=chosen["kappa_gain"],
                       kappa_exponent=chosen["kappa_exponent"])
    design, run = PINNED["design"], PINNED["closed_loop"]
    pi = control.tf([design["kp"], design["ki_per_s"]], [1.0, 0.0])
    return simulate_closed_loop(robot, make_allocator("ekf", robot, params=params), pi,
                                Ramp(tuple(run["direction"]), slope=1.0), run["duration_s"],
                                rate_limits=rate_limits)


def test_velocity_limit_sentence_is_what_the_pinned_closed_loop_does():
    limit = float(re.search(r"planar arm's (\d+) rad/s is a setting of its URDF", README)[1])
    peak = re.search(r"commands up to ([\d.]+) rad/s", README)[1]
    before, after = re.search(r"path deviation ([\d.]+) mm becomes ([\d.]+) mm", README).groups()
    np.testing.assert_array_equal(Robot.planar_3r().velocity_limits, limit)
    free = _pinned_closed_loop(rate_limits=False)
    np.testing.assert_allclose(free.max_path_deviation,
                               PINNED["closed_loop"]["max_path_deviation_closed_m"], rtol=1e-9)
    assert f"{np.abs(free.qdot_d).max():.1f}" == peak and float(peak) > limit
    assert f"{free.max_path_deviation * 1e3:.1f}" == before
    assert before in README.split("<!-- results-table -->")[1]  # the table's number
    limited = _pinned_closed_loop(rate_limits=True)
    assert f"{limited.max_path_deviation * 1e3:.1f}" == after != before


def test_the_recorded_warm_command_meets_its_bound():
    """Issue 16: ``reproduce`` at the full budget, warm cache, 2 workers, within 5 s (2 cores).

    The record holds both readings: the run inside one process and the command in a fresh
    process (its imports and numba's cache load included); the bound holds for the command.
    """
    record = json.loads(RECORD.read_text(encoding="utf-8"))
    assert record["workers"] == 2 and record["cpu_count"] == 2
    assert record["cli_bytecode_compiled"]  # as after pip install, not an uncompiled checkout
    assert record["total_wall_s"]["2"] < record["cli_wall_s"] <= 5.0, record["cli_wall_s"]
