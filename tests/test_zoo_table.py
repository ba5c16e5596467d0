"""Every fixed-base arm of example-robot-data (issue 17 item 5), and the README's zoo table.

The README table between ``<!-- zoo-table:begin -->`` and ``<!-- zoo-table:end -->`` is
``benchmarks/zoo.py``'s :func:`format_table` of the rows of ``tests/data/zoo_table.json``, which
the script wrote (``python benchmarks/zoo.py --json tests/data/zoo_table.json --readme``). The
slow tests re-run the survey and compare with the stored rows.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from scripts import load_script

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "zoo_table.json"


def _zoo():
    return load_script("benchmarks/zoo.py")


zoo = _zoo()
ROWS = json.loads(DATA.read_text(encoding="utf-8"))
BY_NAME = {r["robot"]: r for r in ROWS}


def test_readme_table_is_the_scripts_output_of_the_stored_run():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert zoo.read_table(readme) == zoo.format_table(ROWS)


def test_the_stored_run_covers_the_whole_zoo_and_every_robot_loaded():
    assert [r["robot"] for r in ROWS] == list(zoo.ZOO)
    for r in ROWS:
        assert "error" not in r, r
        assert r["m"] == 3 and r["n"] >= 3
        assert set(r["allocators"].values()) == {"ok"}, r["allocators"]


#: The stated factor of issue 17 item 5: away from singularities (:data:`zoo.REGULAR_FRACTION`),
#: the untuned EKF's largest deviation is within this factor of the pseudo-inverse's (at least
#: 1°: the pseudo-inverse's own deviation there is a discretisation error of ~1°, a ratio to it
#: says little). Measured in the stored run: 1.0–6.7 on every arm (the SO-100 and SO-101 were
#: 10.6 and 12.3 before the EKF's output covariances were scaled by the output's own scale).
EKF_DEVIATION_FACTOR = 10.0

#: Floor of the pseudo-inverse's deviation in the comparison [deg].
PINV_DEVIATION_FLOOR = 1.0

#: Largest first-step deviation of the untuned EKF from q0 [deg] (far from any singularity).
#: The SO-100 and SO-101 were 13.0 and 13.1° with the paper's absolute covariances, whose
#: damping λ ≈ 0.1 m/rad equals their smallest singular value of J; with the output blocks
#: scaled (:attr:`overact_pin.Robot.output_scale`, 0.29 on them) every arm is at 0.9–3.0°
#: (measured; the pseudo-inverse 0.5–2.4°).
FIRST_STEP_MAX = 4.0


def _meets_item_5(row: dict) -> bool:
    full = all(row[a]["saturated"] == row[a]["directions"] for a in zoo.SUITE_ALLOCATORS)
    close = (row["ekf"]["regular_deviation_deg"]
             <= EKF_DEVIATION_FACTOR * max(row["pinv"]["regular_deviation_deg"],
                                           PINV_DEVIATION_FLOOR))
    return full and close


def test_item_5_criterion_on_the_stored_run():
    assert [r["robot"] for r in ROWS if not _meets_item_5(r)] == []
    for r in ROWS:  # saturation in every direction holds everywhere
        for alloc in zoo.SUITE_ALLOCATORS:
            assert r[alloc]["saturated"] == r[alloc]["directions"], (r["robot"], alloc)


def test_the_untuned_ekf_s_first_step_follows_the_command_on_every_arm():
    for r in ROWS:
        assert r["ekf"]["first_step_deviation_deg"] < FIRST_STEP_MAX, r["robot"]


def test_the_stored_run_used_the_general_rule():
    for r in ROWS:
        for alloc in zoo.SUITE_ALLOCATORS:
            res = r[alloc]
            assert res["rule"] == "envelope", r["robot"]
            assert len(res["end_reason"]) == res["directions"]
            assert res["saturated"] == sum(e in ("envelope", "joint_limit")
                                           for e in res["end_reason"])


def test_replace_table_round_trips():
    text = f"intro\n{zoo.BEGIN}\nold\n{zoo.END}\ntail\n"
    new = zoo.replace_table(text, "| a |")
    assert zoo.read_table(new) == "| a |" and new.startswith("intro\n") and new.endswith("tail\n")
    with pytest.raises(ValueError, match="README has no"):
        zoo.replace_table("no markers", "x")


def _check_row(name: str) -> dict:
    row = zoo.survey_robot(name)
    stored = BY_NAME[name]
    assert "error" not in row, row.get("error")
    assert (row["n"], row["m"], row["ee_frame"]) == (stored["n"], stored["m"],
                                                     stored["ee_frame"])
    assert set(row["allocators"].values()) == {"ok"}, row["allocators"]  # every allocator steps
    for alloc in zoo.SUITE_ALLOCATORS:
        got, want = row[alloc], stored[alloc]
        assert got["saturated"] == want["saturated"]
        assert got["end_reason"] == want["end_reason"]
        for key in ("regular_deviation_deg", "first_step_deviation_deg"):
            np.testing.assert_allclose(got[key], want[key], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(got["max_deviation_deg"], want["max_deviation_deg"],
                                   rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(got["mean_time_to_saturation"],
                                   want["mean_time_to_saturation"], rtol=1e-9, atol=1e-9)
    return row


@pytest.mark.slow
@pytest.mark.parametrize("name", zoo.ZOO)
def test_zoo_robot_matches_the_stored_run(name):
    """Load with defaults, every allocator steps finitely, the suites give the stored numbers,
    and issue 17 item 5 holds: the pseudo-inverse and the untuned EKF saturate in every
    direction, the EKF's deviation away from singularities within the stated factor."""
    row = _check_row(name)
    for alloc in zoo.SUITE_ALLOCATORS:
        assert row[alloc]["saturated"] == row[alloc]["directions"], (alloc, row[alloc])
    assert _meets_item_5(row), (row["pinv"], row["ekf"])
    assert row["ekf"]["first_step_deviation_deg"] < FIRST_STEP_MAX
