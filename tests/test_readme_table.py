"""The README's results table is generated from ``results.json`` (tools/readme_table.py).

Issue 10, item 8: the table used to be typed by hand. Here it must equal the script's rendering
of the pinned seed-0 reference (tests/data/reproduce_seed0.json, itself tied to a fresh run by
test_reproduce_reference), and, in a slow test, of a fresh full-budget run.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "tests" / "data" / "reproduce_seed0.json"


def _tool():
    spec = importlib.util.spec_from_file_location("readme_table", ROOT / "tools" /
                                                  "readme_table.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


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
