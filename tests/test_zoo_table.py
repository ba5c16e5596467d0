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


#: The stated factor of issue 17 item 5: the untuned EKF's largest deviation within this factor
#: of the pseudo-inverse's.
EKF_DEVIATION_FACTOR = 3.0

#: The arms that miss issue 17 item 5 in the stored run (a manoeuvre short of the saturation, or
#: the untuned EKF's deviation beyond the factor): the saturation sphere is not these arms'
#: workspace boundary, and the untuned EKF (scale-free κ) still deviates more than 3× the
#: pseudo-inverse on the UR arms (issue 13 item 5: the general saturation). When those land and
#: the table is regenerated, this set shrinks and this test says so.
SHORT_OF_ITEM_5 = frozenset({
    "ur3", "ur5", "ur5_limited", "ur10", "ur10_limited", "kinova", "z1", "so100", "so101",
    "talos_arm", "bravo7_no_ee", "baxter", "tiago_no_hand",
})


def _meets_item_5(row: dict) -> bool:
    full = all(row[a]["saturated"] == row[a]["directions"] for a in zoo.SUITE_ALLOCATORS)
    close = (row["ekf"]["max_deviation_deg"]
             <= EKF_DEVIATION_FACTOR * row["pinv"]["max_deviation_deg"])
    return full and close


def test_item_5_criterion_on_the_stored_run():
    assert {r["robot"] for r in ROWS if not _meets_item_5(r)} == SHORT_OF_ITEM_5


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
        np.testing.assert_allclose(got["max_deviation_deg"], want["max_deviation_deg"],
                                   rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(got["mean_time_to_saturation"],
                                   want["mean_time_to_saturation"], rtol=1e-9, atol=1e-9)
    return row


@pytest.mark.slow
@pytest.mark.parametrize("name", zoo.ZOO)
def test_zoo_robot_matches_the_stored_run(name):
    """Load with defaults, every allocator steps finitely, the suites give the stored numbers."""
    _check_row(name)
