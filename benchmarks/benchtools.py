"""What the closed-loop benchmark scripts share: timers, alternating rounds, the arm's scenario.

The scripts import it by name (``from benchtools import ...``): ``python benchmarks/x.py`` puts
``benchmarks/`` first on ``sys.path``. ``tests/test_benchtools.py`` checks it.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Mapping
from typing import Any

import control
import numpy as np

from overact_pin import Robot
from overact_pin.allocators import make_allocator
from overact_pin.maneuvers import ManeuverSuite
from overact_pin.open_loop import evaluate_open_loop
from overact_pin.paper import PI_KI, PI_KP
from overact_pin.references import Ramp

PAPER_PI = control.tf([PI_KP, PI_KI], [1, 0])  # paper §5: K = 6.56 + 13.74/s


def timed(fn: Callable[[], object]) -> tuple[float, float, object]:
    """Wall and CPU seconds of one call, and its result."""
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - w0, time.process_time() - c0, out


def per_call_us(fn: Callable[[], object], number: int) -> float:
    """Mean µs per call over ``number`` back-to-back calls."""
    t0 = time.perf_counter()
    for _ in range(number):
        fn()
    return (time.perf_counter() - t0) / number * 1e6


def alternate(contenders: Mapping[str, Callable[[], object]], repeat: int
              ) -> tuple[dict[str, list[float]], dict[str, list[float]], dict[str, object]]:
    """Run every contender once per round, ``repeat`` rounds, so that load affects all alike.

    Returns the wall and the CPU seconds of each run by contender, and each contender's last
    result.
    """
    wall: dict[str, list[float]] = {k: [] for k in contenders}
    cpu: dict[str, list[float]] = {k: [] for k in contenders}
    last: dict[str, object] = {}
    for _ in range(repeat):
        for name, fn in contenders.items():
            w, c, last[name] = timed(fn)
            wall[name].append(w)
            cpu[name].append(c)
    return wall, cpu, last


def per_call_medians(pieces: Mapping[str, Callable[[], object]], repeat: int,
                     number: Callable[[str], int]) -> dict[str, float]:
    """Median µs per call of each piece over ``repeat`` alternating rounds.

    ``number(name)`` is how many back-to-back calls one round times.
    """
    times: dict[str, list[float]] = {k: [] for k in pieces}
    for _ in range(repeat):
        for name, fn in pieces.items():
            times[name].append(per_call_us(fn, number(name)))
    return {name: statistics.median(t) for name, t in times.items()}


def planar_ramp(slope: float = 0.3) -> tuple[Robot, Any, Ramp, np.ndarray]:
    """The arm's closed-loop scenario: planar arm, EKF (defaults), ramp on its worst direction.

    The direction is the EKF's worst open-loop one (Stage 3, N = 36); the paper's 1 m/s ramp
    leaves the 1.2 m workspace after 1.2 s, so the benchmarks' 3 s runs use ``slope`` [m/s].
    Returns the robot, the allocator, the ramp and the direction.
    """
    robot = Robot.planar_3r()
    ol = evaluate_open_loop(robot, "ekf", ManeuverSuite())
    direction = ol.directions[ol.worst_direction]
    return robot, make_allocator("ekf", robot), Ramp(direction=tuple(direction), slope=slope), \
        direction
