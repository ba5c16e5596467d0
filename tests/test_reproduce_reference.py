"""``overact-pin reproduce`` at seed 0 gives the committed key numbers (tests/data), to 1e-12."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from overact_pin.cli import main

REFERENCE = Path(__file__).parent / "data" / "reproduce_seed0.json"
VOLATILE = ("timings_s", "backend")


def _diff(ref: object, got: object, where: str, out: list[str], rel: float = 1e-12) -> None:
    if isinstance(ref, dict) and isinstance(got, dict):
        if set(ref) != set(got):
            out.append(f"{where}: keys {sorted(set(ref) ^ set(got))} differ")
        for k in set(ref) & set(got):
            _diff(ref[k], got[k], f"{where}.{k}", out, rel)
    elif isinstance(ref, list) and isinstance(got, list):
        if len(ref) != len(got):
            out.append(f"{where}: length {len(got)} != {len(ref)}")
        for i, (a, b) in enumerate(zip(ref, got, strict=False)):
            _diff(a, b, f"{where}[{i}]", out, rel)
    elif (isinstance(ref, float) and isinstance(got, (int, float))
          and not isinstance(got, bool)):
        if not math.isclose(ref, got, rel_tol=rel, abs_tol=rel):
            out.append(f"{where}: {got!r} != {ref!r}")
    elif ref != got:
        out.append(f"{where}: {got!r} != {ref!r}")


def test_diff_finds_a_change():
    out: list[str] = []
    _diff({"a": [1.0, "x"], "b": 2}, {"a": [1.0 + 1e-9, "x"], "b": 2, "c": 0}, "", out)
    assert len(out) == 2


@pytest.mark.slow
@pytest.mark.parametrize("budget", ["fast", "full"])
def test_reproduce_matches_reference(budget, tmp_path, capsys, monkeypatch):
    # the reference numbers are the numpy backend's (the reference implementation)
    monkeypatch.setenv("OVERACT_PIN_BACKEND", "numpy")
    ref = json.loads(REFERENCE.read_text(encoding="utf-8"))[budget]
    out = tmp_path / budget
    args = ["reproduce", "--out", str(out), "--workers", "2", "--no-progress"]
    assert main(args + (["--fast"] if budget == "fast" else [])) == 0
    capsys.readouterr()
    got = json.loads((out / "results.json").read_text(encoding="utf-8"))
    got = {k: v for k, v in got.items() if k not in VOLATILE}
    problems: list[str] = []
    _diff(ref, got, "results", problems)
    assert not problems, "\n".join(problems)


@pytest.mark.slow
def test_reproduce_numba_backend_near_reference(tmp_path, capsys, monkeypatch):
    """The compiled backend: same tuning (chosen individual, front), the same numbers to 1e-10.

    The kernels' round-off differs from numpy's (other summation orders, closed-form planar
    kinematics): ~1e-16 per step, amplified along the open-loop runs near the singular
    boundary to ~1.5e-12 relative on the chosen design's maximum deviation (measured), hence
    the 1e-10 bound here; the discrete outcomes (indices, feasibility, counts) are equal.
    """
    monkeypatch.setenv("OVERACT_PIN_BACKEND", "numba")
    ref = json.loads(REFERENCE.read_text(encoding="utf-8"))["fast"]
    out = tmp_path / "numba"
    assert main(["reproduce", "--out", str(out), "--workers", "2", "--no-progress",
                 "--fast"]) == 0
    capsys.readouterr()
    got = json.loads((out / "results.json").read_text(encoding="utf-8"))
    # the stages with kernels ran on numba; the design and the ramps run numpy whatever it is
    assert got["backend"] == {"tuning": "numba", "open_loop": "numba",
                              "identification": "numpy", "design": "numpy",
                              "closed_loop": "numpy"}
    got = {k: v for k, v in got.items() if k not in VOLATILE}
    problems: list[str] = []
    _diff(ref, got, "results", problems, rel=1e-10)
    assert not problems, "\n".join(problems)
