"""The README's results table is generated from ``results.json`` (tools/readme_table.py).

Issue 10, item 8: the table used to be typed by hand. Here it must equal the script's rendering
of the pinned seed-0 reference (tests/data/reproduce_seed0.json, itself tied to a fresh run by
test_reproduce_reference), and, in a slow test, of a fresh full-budget run.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from scripts import load_script

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "tests" / "data" / "reproduce_seed0.json"


def _tool():
    return load_script("tools/readme_table.py")


tool = _tool()
README = (ROOT / "README.md").read_text(encoding="utf-8")


def test_readme_table_is_generated_from_the_pinned_full_run():
    full = json.loads(REFERENCE.read_text(encoding="utf-8"))["full"]
    assert tool.readme_table(README) == tool.render_table(full)
    # the numbers the issue quoted are what the run gives
    for text in ("2.70°", "4.67 + 9.83/s", "16.5 mm", "47.5 mm", "0.050 |"):
        assert text in tool.readme_table(README)


def test_check_mode_detects_a_hand_edited_table(tmp_path, capsys):
    full = json.loads(REFERENCE.read_text(encoding="utf-8"))["full"]
    results = tmp_path / "results.json"
    results.write_text(json.dumps(full))
    readme = tmp_path / "README.md"
    readme.write_text(README)
    assert tool.main([str(results), "--readme", str(readme), "--check"]) == 0
    readme.write_text(README.replace("2.70°", "2.71°"))
    assert tool.main([str(results), "--readme", str(readme), "--check"]) == 1
    assert tool.main([str(results), "--readme", str(readme)]) == 0  # rewrites it
    assert readme.read_text() == README
    with pytest.raises(ValueError, match="results-table"):
        tool.replace_between_markers("no markers", "x")


@pytest.mark.slow
def test_readme_table_matches_a_fresh_full_budget_run(tmp_path):
    from overact_pin import ReproduceConfig, reproduce

    reproduce(ReproduceConfig(), tmp_path / "full", workers=2)
    fresh = json.loads((tmp_path / "full" / "results.json").read_text(encoding="utf-8"))
    assert tool.readme_table(README) == tool.render_table(fresh)


CMG_REFERENCE = ROOT / "tests" / "data" / "reproduce_cmg.json"


def test_readme_cmg_table_is_generated_from_the_pinned_cluster_run():
    """The CMG section (issue 13's benchmark: the full-budget run's wall time) is the tool's
    rendering of tests/data/reproduce_cmg.json (written by make_reproduce_cmg.py)."""
    ref = json.loads(CMG_REFERENCE.read_text(encoding="utf-8"))
    table = tool.readme_table(README, tool.CMG_BEGIN, tool.CMG_END)
    assert table == tool.render_cluster_table(ref)
    assert f"took {ref['run']['wall_time_s']:.0f} s" in table
    sing = ref["results"]["closed_loop"]["slews"]["singular_slew"]["laws"]
    assert ("not completed" in table) == (not all(r["completed"] for r in sing.values()))


def test_cmg_check_mode(tmp_path):
    results = tmp_path / "cmg.json"
    results.write_text(CMG_REFERENCE.read_text(encoding="utf-8"))
    readme = tmp_path / "README.md"
    readme.write_text(README)
    assert tool.main([str(results), "--readme", str(readme), "--check", "--cluster"]) == 0
    ref = json.loads(CMG_REFERENCE.read_text(encoding="utf-8"))
    ref["run"]["wall_time_s"] += 100.0
    results.write_text(json.dumps(ref))
    assert tool.main([str(results), "--readme", str(readme), "--check", "--cluster"]) == 1


@pytest.mark.slow
def test_cmg_reference_matches_a_fresh_full_budget_run(tmp_path):
    """The pinned cluster run is reproducible: a fresh run gives every number but the times."""
    from overact_pin import ReproduceConfig, RobotSpec, reproduce

    reproduce(ReproduceConfig(robot=RobotSpec(builtin="cmg_pyramid")), tmp_path / "cmg",
              workers=2)
    fresh = json.loads((tmp_path / "cmg" / "results.json").read_text(encoding="utf-8"))
    pinned = json.loads(CMG_REFERENCE.read_text(encoding="utf-8"))["results"]
    # config records the workers count; backend (per stage) says how, not what, was computed
    drop = ("timings_s", "config", "backend")

    def numbers(node, path=""):
        if isinstance(node, dict):
            for k in sorted(node):
                if path or k not in drop:
                    yield from numbers(node[k], f"{path}/{k}")
        elif isinstance(node, list):
            for i, v in enumerate(node):
                yield from numbers(v, f"{path}[{i}]")
        else:
            yield path, node

    got, want = dict(numbers(fresh)), dict(numbers(pinned))
    assert got.keys() == want.keys()
    for key, value in want.items():  # round-off of other helpers' refactors: 1e-9 relative
        if isinstance(value, float):
            assert got[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
        else:
            assert got[key] == value, key
