"""The README's sentence on the cold start is a measurement (issue 16 item 4).

``benchmarks/bench_cold_start.py --record`` writes the medians of cold (empty numba cache) and
warm runs of ``reproduce`` at the paper's budget, with the machine's load and core count, to
``benchmarks/records/bench_cold_start.json``; the README sentence must be that record's
rendering (no figure typed by hand), and the record must be consistent in itself.
"""

from __future__ import annotations

import json
import statistics
from pathlib import Path

from overact_pin import ReproduceConfig
from overact_pin.paper import GA_GENERATIONS, GA_POPULATION
from scripts import load_script

ROOT = Path(__file__).resolve().parents[1]
README = " ".join((ROOT / "README.md").read_text(encoding="utf-8").split())
RECORD = ROOT / "benchmarks" / "records" / "bench_cold_start.json"


def _bench():
    return load_script("benchmarks/bench_cold_start.py")


def _record():
    return json.loads(RECORD.read_text(encoding="utf-8"))


def test_cold_start_sentence_is_the_recorded_measurement():
    record = _record()
    assert record["budget"] == {"generations": GA_GENERATIONS, "population": GA_POPULATION,
                                "directions": 36}  # the paper's budget, the README's table
    # the README's first command: reproduce with its default workers
    assert record["workers"] == ReproduceConfig().ga.workers and record["repeats"] >= 3
    assert _bench().readme_sentence(record) in README


def test_the_record_is_the_median_of_its_runs():
    record = _record()
    runs = record["runs"]
    assert len(runs["cold"]) == len(runs["warm"]) == record["repeats"]
    for field, kind, key in (("cold_wall_s", "cold", "wall_s"), ("cold_cpu_s", "cold", "cpu_s"),
                             ("compile_cpu_s", "cold", "compile_cpu_s"),
                             ("warm_wall_s", "warm", "wall_s"), ("warm_cpu_s", "warm", "cpu_s")):
        assert record[field] == statistics.median(r[key] for r in runs[kind])
    # a warm run compiles nothing; a cold one compiles the manoeuvre kernel
    assert all(r["compile_cpu_s"] == 0.0 and r["kernels"] == {} for r in runs["warm"])
    assert all("overact_pin.kernels.maneuver.maneuver_rows" in r["kernels"]
               for r in runs["cold"])
    assert 0.0 < record["compile_share"] < 1.0


def test_cold_start_sentence_changes_with_the_record():
    bench = _bench()
    record = _record()
    slower = {**record, "cold_wall_s": record["cold_wall_s"] + 10.0}
    assert bench.readme_sentence(slower) != bench.readme_sentence(record)
    assert bench.readme_sentence(slower) not in README


def test_the_recorded_cold_start_meets_its_bound():
    """Issue 16 item 4: the first ``reproduce`` after an install stays under 20 s (2 cores)."""
    record = _record()
    assert record["cpu_count"] == 2  # the machine class the bound is stated for
    assert record["cold_wall_s"] < 20.0, record["cold_wall_s"]
    assert record["warm_wall_s"] < record["cold_wall_s"]  # later runs load the cache
