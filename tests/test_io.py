"""_io: atomic writes (an interrupted write leaves the old file), JSON + NPZ round trips."""

from __future__ import annotations

import dataclasses
import json
import os

import numpy as np
import pytest

from overact_pin import _io
from overact_pin.exceptions import CheckpointError, OutputError


@dataclasses.dataclass(frozen=True)
class Inner:
    a: np.ndarray
    label: str


@dataclasses.dataclass(frozen=True)
class Outer:
    x: np.ndarray
    inner: Inner
    parts: list
    scale: float
    missing: float
    extra: dict


FACTORIES = {"Outer": Outer, "Inner": Inner}


def _outer() -> Outer:
    return Outer(x=np.arange(6.0).reshape(2, 3), inner=Inner(np.array([1, 2], dtype=np.int64),
                                                             "in"),
                 parts=[np.ones(2), Inner(np.zeros(1), "p")], scale=0.5, missing=float("nan"),
                 extra={"k": (1, 2)})


def _leftovers(folder):
    return [p.name for p in folder.iterdir() if p.name.endswith(".tmp")]


def test_atomic_write_round_trip_and_mode(tmp_path):
    p = _io.atomic_write_bytes(tmp_path / "sub" / "f.bin", b"\x00\x01")
    assert p.read_bytes() == b"\x00\x01"
    assert _io.atomic_write_text(tmp_path / "t.txt", "é").read_text(encoding="utf-8") == "é"
    j = _io.atomic_write_json(tmp_path / "j.json", {"a": np.float64(1.5), "b": np.arange(2),
                                                    "inf": float("inf")})
    assert json.loads(j.read_text()) == {"a": 1.5, "b": [0, 1], "inf": "inf"}
    mask = os.umask(0)
    os.umask(mask)
    assert p.stat().st_mode & 0o777 == 0o666 & ~mask  # an ordinary file, not mkstemp's 0600
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize("fail_at", ["write", "replace"])
def test_an_interrupted_write_leaves_the_old_file(tmp_path, monkeypatch, fail_at):
    path = tmp_path / "f.json"
    _io.atomic_write_text(path, "old")

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    if fail_at == "replace":
        monkeypatch.setattr(_io.os, "replace", interrupted)
    else:
        monkeypatch.setattr(_io.os, "fsync", interrupted)
    with pytest.raises(KeyboardInterrupt):
        _io.atomic_write_text(path, "new")
    assert path.read_text() == "old"
    assert _leftovers(tmp_path) == []


def test_write_errors_are_output_errors(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OutputError, match=r"cannot create output folder .*file.*: File exists"):
        _io.atomic_write_text(blocker / "f.txt", "x")
    with pytest.raises(OutputError, match="File exists"):
        _io.ensure_dir(blocker)


def test_dataclass_round_trip(tmp_path):
    obj = _outer()
    jpath = _io.save_dataclass(obj, tmp_path / "obj")
    assert jpath.name == "obj.json" and (tmp_path / "obj.npz").exists()
    back = _io.load_dataclass(tmp_path / "obj.json", FACTORIES, kind="Outer")
    np.testing.assert_array_equal(back.x, obj.x)
    np.testing.assert_array_equal(back.inner.a, obj.inner.a)
    assert back.inner.a.dtype == np.int64 and back.inner.label == "in"
    np.testing.assert_array_equal(back.parts[0], np.ones(2))
    assert back.parts[1].label == "p" and back.scale == 0.5
    assert back.missing is None  # NaN is stored as JSON null
    assert back.extra == {"k": [1, 2]}


def test_load_errors(tmp_path):
    with pytest.raises(CheckpointError, match="not found"):
        _io.load_dataclass(tmp_path / "nope", FACTORIES)
    _io.save_dataclass(_outer(), tmp_path / "obj")
    with pytest.raises(CheckpointError, match="is a 'Outer', expected 'Other'"):
        _io.load_dataclass(tmp_path / "obj", FACTORIES, kind="Other")
    with pytest.raises(CheckpointError, match="is corrupted"):
        _io.load_dataclass(tmp_path / "obj", {"Outer": Outer})  # Inner unknown
    (tmp_path / "obj.json").write_text("{not json")
    with pytest.raises(CheckpointError, match="is corrupted"):
        _io.load_dataclass(tmp_path / "obj", FACTORIES)
    (tmp_path / "obj.json").write_text(json.dumps({"format": 99, "fields": {}}))
    with pytest.raises(CheckpointError, match="unknown format"):
        _io.load_dataclass(tmp_path / "obj", FACTORIES)
