"""The bad inputs of issue 10 (run folders, saved files, configs, the CLI), as one table.

Every case runs through the CLI (one line on stderr, exit 2, no traceback, nothing written or
overwritten under the test's folder) and, where a library call is the natural entry point,
through the Python API (the exception class and a fragment of its message).

The robot-model cases here are those that already give a clear error; the physical validation
of masses and joint limits is tested beside the robot model.
"""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from overact_pin import ReproduceConfig, Robot, reproduce
from overact_pin.cli import main
from overact_pin.exceptions import (
    CheckpointError,
    ConfigError,
    InvalidInput,
    OutputError,
    RobotFileNotFound,
    RobotModelError,
    UnknownName,
)
from overact_pin.pipeline import GAConfig, SuiteConfig, TuningConfig
from overact_pin.pipeline.marker import claim

TINY_TOML = "[suite]\nn_directions = 4\n\n[ga]\ngenerations = 1\npopulation = 4\n"
TUNE_TOML = '[suite]\nn_directions = 4\n\n[search]\nform = "tied"\n'


def snapshot(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _cfg(tmp: Path, text: str) -> str:
    (tmp / "c.toml").write_text(text)
    return str(tmp / "c.toml")


def _user_folder(tmp: Path) -> Path:
    out = tmp / "mine"
    out.mkdir()
    (out / "report.md").write_text("my report")
    (out / "results.json").write_text("{}")
    return out


def _tune_folder(tmp: Path) -> Path:
    """A folder marked as a tune run of TUNE_TOML (as ``tune`` leaves it), no files yet."""
    from overact_pin.cli.tune import FILES
    from overact_pin.pipeline.schema import load_tuning_config

    (tmp / "t.toml").write_text(TUNE_TOML)
    cfg = load_tuning_config(tmp / "t.toml")
    return claim(tmp / "tuned", "tune", cfg.settings_hash(), files=FILES)


def _saved_open_loop(tmp: Path) -> Path:
    from overact_pin.maneuvers import ManeuverSuite
    from overact_pin.open_loop import evaluate_open_loop

    robot = Robot.planar_3r()
    evaluate_open_loop(robot, "ekf", ManeuverSuite(n_directions=2, t_max=0.2)).save(
        tmp / "saved" / "open_loop")
    return tmp / "saved" / "open_loop"


def _truncated_npz(tmp: Path) -> str:
    base = _saved_open_loop(tmp)
    npz = base.with_suffix(".npz")
    npz.write_bytes(npz.read_bytes()[:300])
    return str(base.with_suffix(".json"))


def _empty_fields(tmp: Path) -> str:
    import json

    base = _saved_open_loop(tmp)
    meta = json.loads(base.with_suffix(".json").read_text())
    meta["fields"] = {}
    base.with_suffix(".json").write_text(json.dumps(meta))
    return str(base.with_suffix(".json"))


def _checkpoint(tmp: Path, data: bytes) -> Path:
    out = _tune_folder(tmp)
    (out / "checkpoint.ckpt").write_bytes(data)
    return out


def _v2_truncated(tmp: Path) -> Path:
    from overact_pin.tuning import TuningState, write_checkpoint

    p = tmp / "x.ckpt"
    write_checkpoint(p, "h", TuningState.empty(genes=6, seed=0))
    data = p.read_bytes()
    p.unlink()
    return _checkpoint(tmp, data[:50])  # cut inside the header line


def _planar_urdf(tmp: Path, old: str, new: str) -> str:
    """The planar arm's URDF with its first ``old`` replaced by ``new``, written under ``tmp``."""
    text = (Path(__file__).resolve().parents[1] / "urdf" / "planar_3r.urdf").read_text()
    assert old in text
    (tmp / "bad.urdf").write_text(text.replace(old, new, 1))
    return str(tmp / "bad.urdf")


Setup = Callable[[Path], list[str]]

#: (id, setup returning argv, message fragment). Every case must fail with exit 2.
CLI_CASES: list[tuple[str, Setup, str]] = [
    ("config-typo", lambda t: ["reproduce", "--config", _cfg(t, "[ga]\ngeneration = 3\n"),
                               "--out", str(t / "o")], "unknown key 'ga.generation'"),
    ("config-type", lambda t: ["reproduce", "--config", _cfg(t, "[ga]\ngenerations = 'x'\n"),
                               "--out", str(t / "o")], "ga.generations"),
    ("config-unknown-table", lambda t: ["reproduce", "--config", _cfg(t, "[plots]\ndpi = 1\n"),
                                        "--out", str(t / "o")], "unknown key 'plots'"),
    ("config-nan-kw", lambda t: ["reproduce", "--config", _cfg(t, "[closed_loop]\nkw = nan\n"),
                                 "--out", str(t / "o")], "kw = nan, expected > 0"),
    ("config-nan-speed", lambda t: ["reproduce", "--config", _cfg(t, "[suite]\nspeed = nan\n"),
                                    "--out", str(t / "o")], "speed = nan"),
    ("config-not-toml", lambda t: ["reproduce", "--config", _cfg(t, "[ga\n"), "--out",
                                   str(t / "o")], "c.toml"),
    ("config-missing", lambda t: ["reproduce", "--config", str(t / "none.toml"), "--out",
                                  str(t / "o")], "none.toml"),
    ("fast-zero-directions", lambda t: ["reproduce", "--fast", "--config",
                                        _cfg(t, "[suite]\nn_directions = 0\n"), "--out",
                                        str(t / "o")], "n_directions = 0"),
    ("log10-bounds", lambda t: ["reproduce", "--config",
                                _cfg(t, '[search.bounds]\n"Qd_v1" = [-600.0, 300.0]\n'),
                                "--out", str(t / "o")], "lower = -600.0 (log10)"),
    ("tune-log10-decades", lambda t: ["tune", "--config",
                                      _cfg(t, "[search]\ndecades = 400.0\n"), "--out",
                                      str(t / "o")], "(log10)"),
    ("workers-zero", lambda t: ["reproduce", "--workers", "0", "--out", str(t / "o")],
     "--workers 0"),
    ("generations-zero", lambda t: ["tune", "--generations", "0", "--out", str(t / "o")],
     "generations = 0"),
    ("unknown-robot", lambda t: ["tune", "--example-robot", "nope", "--ee-frame", "x",
                                 "--out", str(t / "o")], "no robot 'nope'"),
    ("missing-urdf", lambda t: ["info", "--urdf", str(t / "none.urdf"), "--ee-frame", "tip"],
     "none.urdf"),
    ("output-under-a-file", lambda t: ["reproduce", "--fast", "--out",
                                       str(_cfg(t, "x") + "/o")], "cannot create output folder"),
    ("foreign-folder-reproduce", lambda t: ["reproduce", "--fast", "--out",
                                            str(_user_folder(t))], "not an overact_pin run"),
    ("foreign-folder-restart", lambda t: ["reproduce", "--fast", "--restart", "--out",
                                          str(_user_folder(t))], "not an overact_pin run"),
    ("foreign-folder-tune", lambda t: ["tune", "--out", str(_user_folder(t))],
     "not an overact_pin run"),
    ("foreign-folder-design", lambda t: ["design", "--t1", "8", "12", "--t2", "8", "12",
                                         "--cmax", "0.5", "--out", str(_user_folder(t))],
     "not an overact_pin run"),
    ("tune-run-folder-reproduce", lambda t: ["reproduce", "--fast", "--out",
                                             str(_tune_folder(t))], "holds a 'tune' run"),
    ("tune-other-settings", lambda t: ["tune", "--config", _cfg(t, TUNE_TOML), "--seed", "5",
                                       "--out", str(_tune_folder(t))], "--force to replace"),
    ("checkpoint-garbage", lambda t: ["tune", "--config", _cfg(t, TUNE_TOML), "--resume",
                                      "--out", str(_checkpoint(t, b"garbage"))],
     "is not an overact_pin tuning checkpoint"),
    ("checkpoint-v1", lambda t: ["tune", "--config", _cfg(t, TUNE_TOML), "--resume", "--out",
                                 str(_checkpoint(t, b"overact_pin tuning checkpoint v1\nx"))],
     "without --resume"),
    ("checkpoint-truncated", lambda t: ["tune", "--config", _cfg(t, TUNE_TOML), "--resume",
                                        "--out", str(_v2_truncated(t))],
     "is corrupted (unreadable header)"),
    ("truncated-npz-identify", lambda t: ["identify", _truncated_npz(t), "--out",
                                          str(t / "o")], "corrupted or truncated"),
    ("truncated-npz-view", lambda t: ["view", _truncated_npz(t), "--no-open", "--no-wait"],
     "corrupted or truncated"),
    ("empty-fields-identify", lambda t: ["identify", _empty_fields(t), "--out", str(t / "o")],
     "its fields are not a saved OpenLoopResult"),
    ("identify-missing", lambda t: ["identify", str(t / "nope")], "not found"),
    ("view-nothing", lambda t: ["view", str(_cfg(t, "") and t), "--no-open", "--no-wait"],
     "no viewable result"),
    ("negative-mass", lambda t: ["info", "--urdf", _planar_urdf(t, 'mass value="1.0"',
                                                                'mass value="-1.0"'),
                                 "--ee-frame", "ee"], "link 'link1' has mass -1 kg"),
    ("nan-joint-origin", lambda t: ["info", "--urdf", _planar_urdf(t, 'xyz="0.4 0 0"',
                                                                   'xyz="nan 0 0"'),
                                    "--ee-frame", "ee"], "<origin> xyz = 'nan 0 0' holds NaN"),
    ("design-cmax", lambda t: ["design", "--t1", "8", "12", "--t2", "8", "12", "--cmax", "1.5",
                               "--out", str(t / "o")], "c_max"),
]


@pytest.mark.parametrize(("setup", "match"), [c[1:] for c in CLI_CASES],
                         ids=[c[0] for c in CLI_CASES])
def test_cli_bad_input(setup, match, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a default --out would land here (and be seen)
    argv = setup(tmp_path)
    if argv[0] in ("reproduce", "tune"):
        argv.append("--no-progress")
    before = snapshot(tmp_path)
    assert main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"overact-pin {argv[0]}: error: ")
    assert match in lines[0], lines[0]
    assert "Traceback" not in captured.err + captured.out
    assert snapshot(tmp_path) == before  # nothing written, nothing overwritten


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_cli_read_only_output_folder(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        assert main(["reproduce", "--fast", "--out", str(ro), "--no-progress"]) == 2
        assert "not writable" in capsys.readouterr().err
    finally:
        ro.chmod(0o700)


def _api_cases() -> list[tuple[str, Callable[[Path], object], type[Exception], str]]:
    from overact_pin.maneuvers import ManeuverSuite
    from overact_pin.open_loop import OpenLoopResult
    from overact_pin.tuning import SearchSpace, read_checkpoint, tune_allocator

    tiny = ReproduceConfig(suite=SuiteConfig(n_directions=4),
                           ga=GAConfig(generations=1, population=4))
    robot = Robot.planar_3r()
    return [
        ("config-typo", lambda t: ReproduceConfig.from_mapping({"ga": {"generation": 3}}),
         ConfigError, "did you mean 'generations'"),
        ("ga-workers", lambda t: GAConfig(workers=0), ConfigError, "ga.workers = 0"),
        ("log10-bounds", lambda t: SearchSpace.default(robot, bounds={"Qd_v1": (-600, 300)}),
         InvalidInput, "lower = -600.0 (log10)"),
        ("log10-decades", lambda t: SearchSpace.default(robot, decades=400.0), InvalidInput,
         "(log10)"),
        ("reproduce-log10", lambda t: reproduce(ReproduceConfig(
            search=TuningConfig().search.__class__(bounds={"Qd_v1": (-600.0, 300.0)})),
            t / "o"), InvalidInput, "lower = -600.0"),
        ("reproduce-foreign-folder", lambda t: reproduce(tiny, _user_folder(t)), OutputError,
         "not an overact_pin run folder"),
        ("reproduce-unwritable", lambda t: reproduce(tiny, "/proc/overact_pin_no"),
         OutputError, "/proc/overact_pin_no"),
        ("reproduce-progress", lambda t: reproduce(tiny, None, progress=3), InvalidInput,
         "progress = 3"),
        ("unknown-robot", lambda t: Robot.from_example_robot_data("nope", "x"), UnknownName,
         "no robot 'nope'"),
        ("missing-urdf", lambda t: Robot.from_urdf(t / "none.urdf", "tip"), RobotFileNotFound,
         "none.urdf"),
        ("empty-urdf", lambda t: Robot.from_urdf(_cfg(t, ""), "tip"), RobotModelError,
         "cannot parse"),
        ("negative-mass", lambda t: Robot.from_urdf(
            _planar_urdf(t, 'mass value="1.0"', 'mass value="-1.0"'), "ee"), RobotModelError,
         "link 'link1' has mass -1 kg, expected > 0"),
        ("zero-mass", lambda t: Robot.from_urdf(
            _planar_urdf(t, 'mass value="1.0"', 'mass value="0"'), "ee"), RobotModelError,
         "link 'link1' has mass 0 kg but a non-zero inertia"),
        ("indefinite-inertia", lambda t: Robot.from_urdf(
            _planar_urdf(t, 'ixx="0.0002"', 'ixx="-0.0002"'), "ee"), RobotModelError,
         "not positive definite"),
        ("nan-mass", lambda t: Robot.from_urdf(
            _planar_urdf(t, 'mass value="1.0"', 'mass value="nan"'), "ee"), RobotModelError,
         "<mass> value = 'nan' holds NaN"),
        ("nan-joint-limit", lambda t: Robot.from_urdf(
            _planar_urdf(t, 'lower="-6.283185307"', 'lower="nan"'), "ee"), RobotModelError,
         "<limit> lower = 'nan' holds NaN"),
        ("rng-string", lambda t: tune_allocator(robot, ManeuverSuite(n_directions=4),
                                                generations=1, population=4, rng="abc"),
         InvalidInput, "rng = 'abc'"),
        ("truncated-npz", lambda t: OpenLoopResult.load(_truncated_npz(t)), CheckpointError,
         "open_loop.npz"),
        ("empty-fields", lambda t: OpenLoopResult.load(_empty_fields(t)), CheckpointError,
         "open_loop.json"),
        ("checkpoint-garbage", lambda t: read_checkpoint(_cfg(t, "garbage"), "h"),
         CheckpointError, "not an overact_pin tuning checkpoint"),
    ]


@pytest.mark.parametrize("case", _api_cases(), ids=lambda c: c[0])
def test_api_bad_input(case, tmp_path):
    _, call, error, match = case
    before = snapshot(tmp_path)
    with pytest.raises(error) as err:
        call(tmp_path)
    assert match in str(err.value)
    created = set(snapshot(tmp_path)) - set(before)
    assert not (tmp_path / "o").exists()
    assert {Path(c).parts[0] for c in created} <= {"saved", "c.toml", "mine", "bad.urdf"}


def test_sigint_mid_run_is_one_line_and_resumes(tmp_path):
    """SIGINT during the tuning: exit 130, one line, and the rerun resumes to the same numbers."""
    cfg = _cfg(tmp_path, "[suite]\nn_directions = 6\n\n[ga]\ngenerations = 6\npopulation = 8\n")
    out = tmp_path / "o"
    cmd = [sys.executable, "-m", "overact_pin.cli", "reproduce", "--config", cfg, "--out",
           str(out), "--no-progress"]
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1] / "src")}
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env)
    ckpt = out / "stages" / "tuning_checkpoint.ckpt"
    deadline = time.monotonic() + 120
    while not ckpt.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    if proc.returncode == 0:
        pytest.skip("the run finished before the signal arrived")
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "overact-pin reproduce: interrupted"
    assert "Traceback" not in err
    assert not (out / "results.json").exists()
    assert main(["reproduce", "--config", cfg, "--out", str(out), "--no-progress"]) == 0
    assert main(["reproduce", "--config", cfg, "--out", str(tmp_path / "straight"),
                 "--no-progress"]) == 0
    import json

    def numbers(p: Path) -> dict:
        d = json.loads((p / "results.json").read_text())
        d.pop("timings_s")
        return d

    assert numbers(out) == numbers(tmp_path / "straight")
