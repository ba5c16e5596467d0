"""StructuredResult: save / load round trip (JSON + NPZ, no pickle) and bad files."""

import json

import control
import numpy as np
import pytest

from overact_pin.exceptions import CheckpointError, InvalidInput
from overact_pin.structured import (
    PI,
    ComplementarySensitivity,
    ModelSet,
    Sensitivity,
    tune_structured,
)
from overact_pin.structured.result import StructuredResult


@pytest.fixture(scope="module")
def result():
    plants = ModelSet([control.tf([k], [1.0, 2.0, 0.0], inputs="u", outputs="y")
                       for k in (2.0, 3.0)])
    return tune_structured([plants, control.summing_junction(["r", "-y"], "e"),
                            PI("K", "e", "u")],
                           [Sensitivity("y", max_gain=control.tf([2.0, 0.0], [1.0, 1.0])),
                            ComplementarySensitivity("y", bound=1.3, hard=True)],
                           inputs=["r"], points=["y"], n_starts=1)


def test_round_trip(result, tmp_path):
    path = result.save(tmp_path / "r")
    assert path.suffix == ".json" and (tmp_path / "r.npz").exists()
    back = StructuredResult.load(tmp_path / "r")
    for k in ("x", "values", "peak_omega", "cross_check", "spectral_abscissa",
              "optimised_values", "start_values"):
        np.testing.assert_array_equal(getattr(back, k), getattr(result, k))
    for k in ("parameters", "labels", "hard", "worst_model", "model_labels", "soft_value",
              "hard_value", "feasible", "history", "best_start", "rounds"):
        assert getattr(back, k) == getattr(result, k), k
    assert sorted(back.blocks) == sorted(result.blocks)
    a, b = back.blocks["K"], result.blocks["K"]
    assert a.input_labels == b.input_labels and a.output_labels == b.output_labels
    for m in "ABCD":
        np.testing.assert_array_equal(getattr(a, m), getattr(b, m))
    assert back.problem is None
    with pytest.raises(InvalidInput, match="no problem attached"):
        back.frequency_response(0)


def test_infinite_values_survive(result, tmp_path):
    import dataclasses

    r = dataclasses.replace(result, hard_value=-np.inf,
                            history=((1.0, np.inf), (np.nan,)))
    back = StructuredResult.load(r.save(tmp_path / "r"))
    assert back.hard_value == -np.inf and back.history[0] == (1.0, np.inf)
    assert np.isnan(back.history[1][0])


def test_bad_files(result, tmp_path):
    with pytest.raises(CheckpointError, match="not found"):
        StructuredResult.load(tmp_path / "missing")
    path = result.save(tmp_path / "r")
    meta = json.loads(path.read_text())
    meta["kind"] = "PIDesign"
    (tmp_path / "k.json").write_text(json.dumps(meta))
    (tmp_path / "k.npz").write_bytes((tmp_path / "r.npz").read_bytes())
    with pytest.raises(CheckpointError, match="'PIDesign'.*expected a 'StructuredResult'"):
        StructuredResult.load(tmp_path / "k")
    meta["kind"] = "StructuredResult"
    del meta["fields"]["rounds"]
    (tmp_path / "k.json").write_text(json.dumps(meta))
    with pytest.raises(CheckpointError, match="corrupted: KeyError"):
        StructuredResult.load(tmp_path / "k")
    (tmp_path / "t.json").write_text(path.read_text())
    (tmp_path / "t.npz").write_bytes((tmp_path / "r.npz").read_bytes()[:50])
    with pytest.raises(CheckpointError, match="corrupted or truncated"):
        StructuredResult.load(tmp_path / "t")
