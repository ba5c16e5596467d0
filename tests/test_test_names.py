"""Test modules have unique basenames: tests/ has no __init__.py (pytest's rootdir import mode),
so two files called test_x.py in different folders make collection fail for the whole suite."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path


def test_test_module_basenames_are_unique():
    seen: dict[str, list[str]] = defaultdict(list)
    for path in sorted(Path(__file__).resolve().parent.rglob("test_*.py")):
        seen[path.name].append(str(path.relative_to(Path(__file__).resolve().parent)))
    clashes = {name: paths for name, paths in seen.items() if len(paths) > 1}
    assert not clashes, f"rename one of each: {clashes}"
