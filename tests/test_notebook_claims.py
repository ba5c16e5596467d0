"""What the prose of notebooks 02 and 05 states, against a fresh computation (issue 10 item 11).

The prose is the markdown of ``notebooks/_build.py`` (what the committed notebooks are, checked
by test_notebooks.py). Each test finds a stated number in that text (so rewording the prose
without the number fails here) and recomputes it from the package; the statements about a run's
results (which allocator is faster, closed loop better than open loop, …) are asserted in the
notebook's own cells, which test_notebooks.py executes.
"""

from __future__ import annotations

import inspect
import re
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from overact_pin import ReproduceConfig, Robot, available_allocators, paper, simulate_closed_loop
from overact_pin.allocators.ekf_filter import SINGLE, Structure, ekf_update
from overact_pin.maneuvers import ManeuverSuite
from scripts import load_script

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"


def _cells(name: str):
    return load_script("notebooks/_build.py").NOTEBOOKS[name]


def _prose(name: str) -> str:
    return "\n".join(c.source for c in _cells(name) if c.cell_type == "markdown")


NB02, NB05 = _prose("02_allocators"), _prose("05_closed_loop")


def _found(pattern: str, text: str) -> re.Match[str]:
    match = re.search(pattern, text)
    assert match, f"the prose no longer states {pattern!r}"
    return match


# ---------------------------------------------------------------------------------------- 02
def test_nb02_state_transition_is_what_the_filter_does_per_sample():
    """"its state transition A = 2/3, 4/9, 1/2 per sample": one EKF step that ignores its
    measurements (R = 1e30) and gets no command maps the state v to A v, block by block."""
    stated = [Fraction(s) for s in _found(r"\$A\$ = (\d+/\d+), (\d+/\d+), (\d+/\d+) per sample",
                                          NB02).groups()]
    robot = Robot.planar_3r()
    st = Structure(robot.n, robot.m)
    qd, rd = np.full(st.N, 1e-4), np.full(st.N, 1e30)
    _, J, T = robot.kinematics(np.array([0.1, 0.5, 0.5]))
    v = np.linspace(0.5, 1.5, st.N)
    post, *_ = ekf_update(st, SINGLE, v.copy(), np.diag(qd), J, T, np.zeros(robot.m),
                          st.work((), qd, rd), (1000.0, 5.0, 0.0))
    ratio = post / v
    blocks = [ratio[:robot.n], ratio[robot.n:2 * robot.n], ratio[2 * robot.n:]]
    for block, a in zip(blocks, stated, strict=True):
        np.testing.assert_allclose(block, float(a), rtol=1e-12)


def test_nb02_allocator_table_and_count_are_the_registry():
    table = re.findall(r"^\| `([a-z_]+)` \|", NB02, re.M)
    assert sorted(table) == available_allocators()
    words = {"three": 3, "four": 4, "five": 5, "six": 6, "seven": 7}
    count = _found(r"EKF allocator .*? and (\w+) classical ones", NB02.replace("\n", " "))
    assert words[count.group(1)] == len(available_allocators()) - 1


def test_nb02_sampling_and_suite_settings():
    text = NB02.replace("\n", " ")
    assert float(_found(r"\$T_s = ([\d.]+)\$ s", text).group(1)) == paper.TS
    suite = ManeuverSuite()
    assert float(_found(r"\$V = ([\d.]+)\$ m/s", text).group(1)) == suite.speed
    assert float(_found(r"reaches ([\d.]+) % of the reach", text).group(1)) / 100 \
        == suite.saturation_fraction
    assert float(_found(r"\(([\d.]+) s penalty", text).group(1)) == suite.penalty_time
    assert int(_found(r"spec §3 uses (\d+)", text).group(1)) == suite.n_directions
    # "over a 1 cm step": V Ts
    assert float(_found(r"over a ([\d.]+) cm step", text).group(1)) == pytest.approx(
        100 * suite.speed * suite.ts)


def test_nb02_singular_radii_of_the_planar_arm():
    """"the folded singular configuration at |y| = 0.4 m", "exactly stretched, q = 0
    (|y| = 1.2 m, J of rank 1)": the planar arm's singular configurations (every link
    aligned: relative angles 0 or π) and their distances from the base."""
    text = NB02.replace("\n", " ")
    folded = float(_found(r"folded singular configuration at \$\|y\| = ([\d.]+)\$ m", text)[1])
    stretched = float(_found(r"\$\|y\| = ([\d.]+)\$ m, \$J\$ of rank 1", text).group(1))
    robot = Robot.planar_3r()
    radii = set()
    for q2 in (0.0, np.pi):
        for q3 in (0.0, np.pi):
            q = np.array([0.3, q2, q3])
            J = robot.jacobian(q)
            assert np.linalg.matrix_rank(J, tol=1e-9) == 1
            radii.add(round(float(np.linalg.norm(robot.output(q))), 12))
    assert radii == {stretched, folded}
    assert np.linalg.matrix_rank(robot.jacobian(np.zeros(3)), tol=1e-9) == 1
    assert np.linalg.norm(robot.output(np.zeros(3))) == pytest.approx(stretched, abs=1e-12)


# ---------------------------------------------------------------------------------------- 05
def test_nb05_fast_budget():
    """"ReproduceConfig.fast() is the reduced budget (3 generations × 12, 12 directions)"."""
    g, p, d = map(int, _found(r"\((\d+) generations × (\d+), (\d+) directions\)",
                              NB05.replace("\n", " ")).groups())
    fast = ReproduceConfig.fast()
    assert (g, p, d) == (fast.ga.generations, fast.ga.population, fast.suite.n_directions)


def test_nb05_paper_values_and_defaults():
    text = NB05.replace("\n", " ")
    assert float(_found(r"\$T_s = ([\d.]+)\$ s", text).group(1)) == paper.TS
    kp, ki = map(float, _found(r"\$([\d.]+) \+ ([\d.]+)/s\$", text).groups())
    assert (kp, ki) == paper.PI_GAINS
    assert float(_found(r"\\omega_d = ([\d.]+)\$ rad/s", text).group(1)) == paper.TEMPLATE_WD
    # the k_w sweep marks "spec §1 default k_w = 100 rad/s" (a code cell's label)
    default_kw = inspect.signature(simulate_closed_loop).parameters["kw"].default
    source = "\n".join(c.source for c in _cells("05_closed_loop") if c.cell_type == "code")
    assert float(_found(r"default k_w = ([\d.]+) rad/s", source).group(1)) == default_kw
    assert float(_found(r"axvline\(([\d.]+),", source).group(1)) == default_kw
