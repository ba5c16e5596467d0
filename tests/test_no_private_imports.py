"""No module of the package reaches into another library's private names (issue 11).

The patterns are those of the project's private-names hook: a private attribute or module of
numpy, scipy, pymoo, Pinocchio, meshcat or python-control (``np.linalg._umath_linalg``,
``from scipy.integrate._ivp import ...``), a private name fetched with ``getattr``, and the
tableau attributes of scipy's RK45 class (a copy of its internals).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"

PATTERNS = [
    r"(^|[^A-Za-z0-9_.])(np|numpy|scipy|pymoo|pin|pinocchio|meshcat|control)(\.[A-Za-z0-9_]+)*\._[a-z]",
    r"from (numpy|scipy|pymoo|pinocchio|meshcat|control)[A-Za-z0-9_.]* import (.*[ ,(])?_[a-z]",
    r"getattr\([^,]+, *[\"']_[a-z]",
    r"RK45\.(A|B|C|E)\b",
]


def offences(text: str) -> list[str]:
    found = []
    for number, line in enumerate(text.splitlines(), 1):
        for pattern in PATTERNS:
            if re.search(pattern, line):
                found.append(f"{number}: {line.strip()}")
    return found


def test_the_source_uses_no_private_names() -> None:
    files = sorted(SRC.rglob("*.py"))
    assert len(files) > 20  # the package was found
    bad = {str(f.relative_to(SRC)): offences(f.read_text(encoding="utf-8")) for f in files}
    assert {k: v for k, v in bad.items() if v} == {}


@pytest.mark.parametrize("line", [
    "gufunc = getattr(getattr(np.linalg, \"_umath_linalg\", None), \"cholesky_lo\", None)",
    "L = np.linalg._umath_linalg.cholesky_lo(M)",
    "from scipy.integrate._ivp.rk import RK45",
    "from scipy.integrate import _ivp",
    "A, B = RK45.A, RK45.B",
    "x = pin._pinocchio_pywrap",
])
def test_the_patterns_catch_known_offences(line: str) -> None:
    assert offences(line)


@pytest.mark.parametrize("line", [
    "self._hot = np.zeros(3)",
    "from scipy.integrate import solve_ivp",
    "x = np.linalg.cholesky(M)",
    "obj._private = 1",
])
def test_the_patterns_leave_own_private_names_alone(line: str) -> None:
    assert not offences(line)
