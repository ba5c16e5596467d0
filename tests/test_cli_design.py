"""Tests of ``overact-pin design`` (overact_pin.cli.design)."""

from __future__ import annotations

import json

import pytest

from overact_pin.cli import main
from overact_pin.hinf import PIDesign

ARGS = ["design", "--t1", "8", "12", "--t2", "8", "12", "--cmax", "0.66"]


def test_design_writes_files(tmp_path, capsys):
    assert main([*ARGS, "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "K(s) = " in out and "gamma = " in out and "margin" in out
    for name in ("design.json", "design.npz", "design.png"):
        assert (tmp_path / name).stat().st_size > 0
    meta = json.loads((tmp_path / "design.json").read_text())
    assert meta["kind"] == "PIDesign" and meta["fields"]["feasible"] is True
    d = PIDesign.load(tmp_path / "design")
    assert f"{d.kp:.6g} + {d.ki:.6g}/s" in out
    assert d.gamma_coupling < 1 / 0.66


def test_design_pid(tmp_path, capsys):
    assert main([*ARGS, "--structure", "pid", "--n-f", "60", "--out", str(tmp_path)]) == 0
    d = PIDesign.load(tmp_path / "design")
    assert d.structure == "pid" and d.n_f == 60.0 and d.kd > 0
    assert "s/(1 + s/60)" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--cmax", "1.5"], "c_max = 1.5, expected 0 <= c_max < 1"),
        (["--t1", "12", "8"], "t1_bounds = (12, 8): lower bound > upper bound"),
        (["--xi", "0"], "xi = 0.0, expected a finite value > 0"),
        (["--structure", "pd"], "structure = 'pd' is not one of ['pi', 'pid']"),
        (["--gamma-max", "2"], "gamma_max = 2 cannot be met"),
    ],
)
def test_design_bad_input(tmp_path, capsys, extra, message):
    assert main([*ARGS, *extra, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("overact-pin design: error: ")
    assert message in err
    assert not (tmp_path / "design.json").exists()
