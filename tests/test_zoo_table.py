"""Every fixed-base arm of example-robot-data (issue 17 item 5), and the README's zoo table.

The README table between ``<!-- zoo-table:begin -->`` and ``<!-- zoo-table:end -->`` is
``benchmarks/zoo.py``'s :func:`format_table` of the rows of ``tests/data/zoo_table.json``, which
the script wrote (``python benchmarks/zoo.py --json tests/data/zoo_table.json --readme``). The
slow tests re-run the survey and compare with the stored rows.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "zoo_table.json"


def _zoo():
    spec = importlib.util.spec_from_file_location("zoo_survey", ROOT / "benchmarks" / "zoo.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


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
#: says little). Measured in the stored run: 1.3–8.2 on the arms that meet it.
EKF_DEVIATION_FACTOR = 10.0

#: Floor of the pseudo-inverse's deviation in the comparison [deg].
PINV_DEVIATION_FLOOR = 1.0

#: The arms that miss issue 17 item 5 in the stored run. Every arm saturates in every direction
#: for both allocators since the general saturation rule (envelope along d, joint limits); the
#: SO-100 and SO-101 miss the deviation factor (ratios 10.6 and 12.3): with finger_edu (ratio
#: 6.3) the smallest arms of the zoo (reach 0.34–0.45 m, σ(J(q0)) = 0.10–0.29 m/rad), on which
#: the untuned EKF is already 11–13° off d at its FIRST step from q0 (far from any singularity;
#: the pseudo-inverse 1.5–2.4°), against 1–3° on the UR10, Panda, Kinova and Baxter
#: (σ 0.30–1.08 m/rad): its joint-rate pseudo-measurement weights
#: (Rd's m2, m3) are absolute numbers [rad²/s²] while the tracking term scales with J, so on a
#: small arm the prior pulls q̇ off the least-squares direction (issue 13 item 2 made only κ
#: scale-free). ``test_the_shortfall_is_the_ekf_s_first_step`` checks that evidence.
SHORT_OF_ITEM_5 = frozenset({"so100", "so101"})

#: The first-step deviation [deg] that separates the two groups above.
FIRST_STEP_SMALL, FIRST_STEP_LARGE = 3.0, 10.0


def _meets_item_5(row: dict) -> bool:
    full = all(row[a]["saturated"] == row[a]["directions"] for a in zoo.SUITE_ALLOCATORS)
    close = (row["ekf"]["regular_deviation_deg"]
             <= EKF_DEVIATION_FACTOR * max(row["pinv"]["regular_deviation_deg"],
                                           PINV_DEVIATION_FLOOR))
    return full and close


def test_item_5_criterion_on_the_stored_run():
    assert {r["robot"] for r in ROWS if not _meets_item_5(r)} == SHORT_OF_ITEM_5
    for r in ROWS:  # saturation in every direction holds everywhere
        for alloc in zoo.SUITE_ALLOCATORS:
            assert r[alloc]["saturated"] == r[alloc]["directions"], (r["robot"], alloc)


def test_the_shortfall_is_the_ekf_s_first_step():
    for name in SHORT_OF_ITEM_5:
        assert BY_NAME[name]["ekf"]["first_step_deviation_deg"] > FIRST_STEP_LARGE
        assert BY_NAME[name]["pinv"]["first_step_deviation_deg"] < 2.0
    for name in ("ur10", "panda", "kinova", "baxter"):
        assert BY_NAME[name]["ekf"]["first_step_deviation_deg"] < FIRST_STEP_SMALL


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
    if name in SHORT_OF_ITEM_5:  # see SHORT_OF_ITEM_5: the untuned EKF's first step
        assert not _meets_item_5(row)
        assert row["ekf"]["first_step_deviation_deg"] > FIRST_STEP_LARGE
    else:
        assert _meets_item_5(row), (row["pinv"], row["ekf"])
