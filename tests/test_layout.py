"""The layout of the outer packages: files under ~500 lines, imports that only point down."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "overact_pin"

#: Layers from the bottom up; a module may import only from its own layer or below.
LAYERS = {
    "paper": 0, "exceptions": 0, "_version": 0, "_workers": 1, "_io": 1, "config": 1,
    "tuning": 3, "hinf": 3, "structured": 3, "plots": 3, "spacecraft": 3,
    "pipeline": 4, "viewer": 5, "cli": 6,
}
CORE = ("robot", "robot_spec", "_validation", "allocators", "kernels", "open_loop", "kinematic",
        "closed_loop", "references", "maneuvers", "identification", "systems", "outputs",
        "directions", "dopri")
OUTER = [p for p in SRC.rglob("*.py") if p.relative_to(SRC).parts[0].removesuffix(".py")
         in LAYERS]


def _room(parts: tuple[str, ...]) -> str:
    return parts[0].removesuffix(".py")


def _imports(path: Path) -> list[tuple[str, bool]]:
    """``(room, is_lazy)`` of every overact_pin module ``path`` imports."""
    rel = path.relative_to(SRC).with_suffix("").parts
    package = rel[:-1] if path.name != "__init__.py" else rel[:-1]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    top = {id(n) for n in tree.body}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level > 0:
            base = package[: len(package) - (node.level - 1)] if node.level > 1 else package
            target = (*base, *(node.module.split(".") if node.module else ()))
            if not target:  # "from . import x" at the top level
                target = tuple(a.name for a in node.names[:1])
            found.append((target[0], id(node) not in top))
    return found


#: The size rule (BRIEF: "a file over ~500 lines says at its top why"): a module docstring
#: sentence such as "Why over 500 lines: ..." or "This file is ~650 lines because ...".
MAX_LINES = 500
REASON = re.compile(r"(?i)\bwhy\b[^.]*\b\d+ lines\b|\b\d+ lines\b[^.]*\bbecause\b")

#: Files over the limit in another helper's area this session (file ownership of the brief),
#: left to their owner; an entry that is now short is simply satisfied. Nothing else may be
#: over the limit silently (structured/engine.py was split: sampling.py, grid.py).
SPLIT_BY_OWNER: dict[str, str] = {}
ALL_SRC = sorted(SRC.rglob("*.py"))


def _stated_reason(path: Path) -> bool:
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
    return bool(REASON.search(" ".join(doc.split())))


@pytest.mark.parametrize("path", ALL_SRC, ids=lambda p: str(p.relative_to(SRC)))
def test_short_file_or_a_reason_at_its_top(path):
    n = len(path.read_text(encoding="utf-8").splitlines())
    if n <= MAX_LINES or path.relative_to(SRC).as_posix() in SPLIT_BY_OWNER:
        return
    assert _stated_reason(path), (f"{path.relative_to(SRC)} has {n} lines and its docstring "
                                  f"does not say why (split it, or state the reason)")


def test_the_reason_pattern_accepts_reasons_and_rejects_mentions(tmp_path):
    ok = ['"""X.\n\nWhy over 500 lines: one concept."""', '"""X.\n\nThis file is ~650 lines\n'
          'because the class is one concept."""']
    bad = ['"""X.\n\nReads the lines of a file."""', '"""X."""', "x = 1"]
    for i, text in enumerate(ok + bad):
        (tmp_path / f"m{i}.py").write_text(text + "\n")
    assert [_stated_reason(tmp_path / f"m{i}.py") for i in range(len(ok + bad))] == [
        True] * len(ok) + [False] * len(bad)


@pytest.mark.parametrize("path", OUTER, ids=lambda p: str(p.relative_to(SRC)))
def test_no_import_upward(path):
    room = _room(path.relative_to(SRC).parts)
    for target, lazy in _imports(path):
        if target in CORE or target == room:
            continue
        if room == "config" and target == "pipeline" and lazy:
            continue  # the deprecated aliases of config.py, resolved on use
        if target in ("plots",) and lazy:
            continue  # results' .plot() delegates to plots (imported on use)
        assert LAYERS[target] <= LAYERS[room], f"{room} imports {target}"


#: Another library's private name: ``np._x``, ``from scipy.x import _y``, ``getattr(m, "_x")``.
PRIVATE = [
    re.compile(r"(^|[^A-Za-z0-9_.])(np|numpy|scipy|pymoo|pin|pinocchio|meshcat|control|zmq|"
               r"tornado)(\.[A-Za-z0-9_]+)*\._[a-z]"),
    re.compile(r"from (numpy|scipy|pymoo|pinocchio|meshcat|control|zmq|tornado)[A-Za-z0-9_.]* "
               r"import (.*[ ,(])?_[a-z]"),
    re.compile(r"getattr\([^,]+, *[\"']_[a-z]"),
]


def test_private_name_patterns_catch_what_they_should():
    bad = ["x = np.linalg._umath_linalg", "from scipy.integrate._ivp import rk",
           'getattr(np.linalg, "_umath_linalg")', "zs._private"]
    assert all(any(p.search(b) for p in PRIVATE) for b in bad[:3])
    assert not any(p.search("np.linalg.cholesky(a)") for p in PRIVATE)


@pytest.mark.parametrize("path", OUTER, ids=lambda p: str(p.relative_to(SRC)))
def test_no_private_name_of_another_library(path):
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        assert not any(p.search(line) for p in PRIVATE), f"{path.name}:{n}: {line.strip()}"
