"""benchmarks/benchtools.py: the timers and rounds the closed-loop benchmark scripts share."""

from __future__ import annotations

import importlib.util
import time
from pathlib import Path

import pytest

from overact_pin.paper import PI_KI, PI_KP

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("benchtools", ROOT / "benchmarks" / "benchtools.py")
assert _spec is not None and _spec.loader is not None
bt = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bt)


def test_timed_returns_the_result_and_counts_a_sleep_as_wall_time_only():
    wall, cpu, out = bt.timed(lambda: time.sleep(0.05) or "done")
    assert out == "done"
    assert wall >= 0.05 and cpu < wall


def test_per_call_us_calls_the_function_number_times():
    calls = []
    us = bt.per_call_us(lambda: calls.append(1), 7)
    assert len(calls) == 7 and us > 0


def test_alternate_runs_each_contender_once_a_round_in_turn():
    order: list[str] = []
    wall, cpu, last = bt.alternate({"a": lambda: order.append("a") or 1,
                                    "b": lambda: order.append("b") or 2}, 3)
    assert order == ["a", "b"] * 3
    assert {k: len(v) for k, v in wall.items()} == {"a": 3, "b": 3} == {
        k: len(v) for k, v in cpu.items()}
    assert last == {"a": 1, "b": 2}


def test_per_call_medians_asks_each_piece_its_number_of_calls():
    calls = {"x": 0, "y": 0}

    def bump(k):
        calls[k] += 1

    medians = bt.per_call_medians({"x": lambda: bump("x"), "y": lambda: bump("y")}, 2,
                                  lambda name: 5 if name == "x" else 3)
    assert calls == {"x": 10, "y": 6}
    assert set(medians) == {"x", "y"} and all(v > 0 for v in medians.values())


def test_paper_pi_is_the_papers_controller():
    num, den = bt.PAPER_PI.num[0][0], bt.PAPER_PI.den[0][0]
    assert list(num) == [PI_KP, PI_KI] and list(den) == [1, 0]
    assert (PI_KP, PI_KI) == pytest.approx((6.56, 13.74))
