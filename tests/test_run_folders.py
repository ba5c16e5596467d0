"""Issue 10, items 1, 2, 5, 7: run folders are never mixed or overwritten, saved files are read
by one validated reader, and small lies of the CLI are gone.

Each test is a reproduction from the issue (or the smallest run that shows it) and failed on
the code before the fix.
"""

from __future__ import annotations

import hashlib
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from overact_pin import ReproduceConfig, reproduce
from overact_pin.cli import main
from overact_pin.exceptions import CheckpointError, InvalidInput, OutputError, RunWarning
from overact_pin.pipeline import GAConfig, SuiteConfig
from overact_pin.pipeline.marker import MARKER, claim, read_marker
from overact_pin.tuning import TuningState, tune_allocator, write_checkpoint

TINY_TOML = "[suite]\nn_directions = 6\n\n[ga]\ngenerations = 2\npopulation = 6\n"
TINY = ReproduceConfig(suite=SuiteConfig(n_directions=6), ga=GAConfig(generations=2,
                                                                      population=6))


def snapshot(folder: Path) -> dict[str, str]:
    """SHA-256 of every file under ``folder`` (to check nothing was written or overwritten)."""
    if not folder.exists():
        return {}
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def run_cli(capsys: pytest.CaptureFixture[str], argv: list[str]) -> tuple[int, str]:
    """Run the CLI; return (exit code, stderr), checking a failure is one line, no traceback."""
    code = main(argv)
    captured = capsys.readouterr()
    if code != 0:
        lines = captured.err.strip().splitlines()
        assert len(lines) == 1, captured.err
        assert lines[0].startswith(f"overact-pin {argv[0]}: error: "), captured.err
        assert "Traceback" not in captured.err + captured.out
    return code, captured.err


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished ``reproduce`` run folder (tiny budget), through the CLI."""
    root = tmp_path_factory.mktemp("tiny")
    (root / "tiny.toml").write_text(TINY_TOML)
    out = root / "A"
    assert main(["reproduce", "--config", str(root / "tiny.toml"), "--out", str(out),
                 "--no-progress"]) == 0
    return out


def copy_run(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst)
    return dst


# ------------------------------------------------------------------ item 1: mixed results
def test_tune_refuses_a_reproduce_folder_and_reproduce_stays_unmixed(tiny_run, tmp_path, capsys):
    # the reproduction: reproduce; tune --out A ...; reproduce
    a = copy_run(tiny_run, tmp_path / "A")
    before = snapshot(a)
    code, err = run_cli(capsys, ["tune", "--out", str(a), "--generations", "2",
                                 "--population", "8", "--seed", "9", "--no-progress"])
    assert code == 2
    assert "holds a 'reproduce' run" in err and "--force to replace it" in err
    assert snapshot(a) == before  # nothing written
    seen: list[str] = []
    reproduce(TINY, a, progress=lambda stage, info: seen.append(info["event"]))
    assert seen.count("loaded") == 5 and "start" in seen  # only the report is redone


def test_every_writing_command_refuses_another_commands_folder(tiny_run, tmp_path, capsys):
    a = copy_run(tiny_run, tmp_path / "A")
    before = snapshot(a)
    for argv in (["identify", str(a)],
                 ["design", "--t1", "8", "12", "--t2", "8", "12", "--cmax", "0.5",
                  "--out", str(a)]):
        code, err = run_cli(capsys, argv)
        assert code == 2 and "holds a 'reproduce' run" in err and "--force" in err, err
    assert snapshot(a) == before


def test_reproduce_with_other_settings_is_refused_naming_restart(tiny_run, tmp_path, capsys):
    a = copy_run(tiny_run, tmp_path / "A")
    before = snapshot(a)
    (tmp_path / "other.toml").write_text(TINY_TOML + "\n[design]\nwd = 2.5\n")
    code, err = run_cli(capsys, ["reproduce", "--config", str(tmp_path / "other.toml"),
                                 "--out", str(a), "--no-progress"])
    assert code == 2 and "holds a 'reproduce' run" in err and "--restart" in err
    assert snapshot(a) == before


def test_a_stage_file_changed_since_it_was_saved_is_not_combined(tiny_run, tmp_path):
    a = copy_run(tiny_run, tmp_path / "A")
    other = reproduce(ReproduceConfig(suite=SuiteConfig(n_directions=6),
                                      ga=GAConfig(generations=2, population=6, seed=9)), None)
    other.tuning.save(a / "tuning")  # another run's stage dropped into the folder
    with pytest.raises(CheckpointError, match=r"stage 'tuning'.*tuning\.(json|npz) changed.*"
                                              r"--restart"):
        reproduce(TINY, a)


def test_restart_replaces_another_commands_run_and_its_files(tmp_path, capsys):
    out = tmp_path / "T"
    args = ["tune", "--out", str(out), "--generations", "1", "--population", "4",
            "--no-progress"]
    (tmp_path / "t.toml").write_text('[suite]\nn_directions = 4\n[search]\nform = "tied"\n')
    assert run_cli(capsys, [*args, "--config", str(tmp_path / "t.toml")])[0] == 0
    assert set(read_marker(out)["runs"]) == {"tune"}
    # reproduce --restart replaces the tune run: its files go, none is left to mix
    (tmp_path / "r.toml").write_text(TINY_TOML)
    (out / "my_notes.txt").write_text("mine")  # a user's file in a run folder stays
    code, _ = run_cli(capsys, ["reproduce", "--config", str(tmp_path / "r.toml"), "--out",
                               str(out), "--restart", "--no-progress"])
    assert code == 0
    assert set(read_marker(out)["runs"]) == {"reproduce"}
    assert not (out / "checkpoint.ckpt").exists() and not (out / "pareto.png").exists()
    assert (out / "my_notes.txt").read_text() == "mine"


# ------------------------------------------------------------------ item 2: nothing overwritten
def test_reproduce_never_overwrites_a_users_files(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "report.md").write_text("my own report")
    (out / "results.json").write_text('{"mine": true}')
    before = snapshot(out)
    for extra in ([], ["--restart"]):  # not even with the override
        code, err = run_cli(capsys, ["reproduce", "--fast", "--out", str(out), "--no-progress",
                                     *extra])
        assert code == 2
        assert "not an overact_pin run folder" in err and "report.md" in err
    assert snapshot(out) == before


def test_tune_does_not_overwrite_an_earlier_tune_silently(tmp_path, capsys):
    out = tmp_path / "T"
    base = ["tune", "--out", str(out), "--generations", "1", "--population", "4",
            "--no-progress", "--config", str(tmp_path / "t.toml")]
    (tmp_path / "t.toml").write_text('[suite]\nn_directions = 4\n[search]\nform = "tied"\n')
    assert run_cli(capsys, [*base, "--seed", "1"])[0] == 0
    before = snapshot(out)
    code, err = run_cli(capsys, [*base, "--seed", "2"])
    assert code == 2 and "holds a 'tune' run" in err and "--force" in err
    assert snapshot(out) == before
    assert run_cli(capsys, [*base, "--seed", "1"])[0] == 0  # the same run again is fine
    assert run_cli(capsys, [*base, "--seed", "2", "--force"])[0] == 0
    assert snapshot(out)["tuning.npz"] != before["tuning.npz"]  # replaced: the seed-2 run


def test_identify_adds_beside_saved_results_but_never_overwrites(planar, tmp_path, capsys):
    from overact_pin.maneuvers import ManeuverSuite
    from overact_pin.open_loop import evaluate_open_loop

    run = tmp_path / "run"
    res = tune_allocator(planar, ManeuverSuite(n_directions=4), generations=1, population=4)
    evaluate_open_loop(planar, res.chosen, res.suite).save(run / "open_loop")
    (run / "identification.json").write_text("{}")  # the user's file of that name
    before = snapshot(run)
    code, err = run_cli(capsys, ["identify", str(run)])
    assert code == 2 and "identification.json" in err
    assert snapshot(run) == before
    (run / "identification.json").unlink()
    assert run_cli(capsys, ["identify", str(run)])[0] == 0  # adds, overwrites nothing
    assert set(read_marker(run)["runs"]) == {"identify"}
    code, err = run_cli(capsys, ["identify", str(run), "--window", "0.5"])
    assert code == 2 and "holds a 'identify' run" in err  # another window: refused


def test_marker_rules(tmp_path):
    out = tmp_path / "x"
    claim(out, "tune", "h1", files=["a.json"])
    claim(out, "identify", "h2", files=["b.json"])  # joins a tune run
    with pytest.raises(OutputError, match="holds a 'tune' run"):
        claim(out, "identify", "h2", files=["a.json"])  # would write the tune's file
    assert set(read_marker(out)["runs"]) == {"tune", "identify"}
    (out / MARKER).write_text('{"runs": 3}')
    with pytest.raises(CheckpointError, match="run marker .* corrupted"):
        claim(out, "tune", "h1", files=["a.json"])


# ------------------------------------------------------------------ item 5: one validated reader
@pytest.mark.parametrize("command", ["reproduce", "identify", "view"])
def test_truncated_stage_npz_is_one_line_naming_the_file(tiny_run, tmp_path, capsys, command):
    a = copy_run(tiny_run, tmp_path / "A")
    npz = a / "open_loop.npz"
    npz.write_bytes(npz.read_bytes()[:500])
    argv = {"reproduce": ["reproduce", "--config", str(tiny_run.parent / "tiny.toml"),
                          "--out", str(a), "--no-progress"],
            "identify": ["identify", str(a / "open_loop.json"), "--out", str(tmp_path / "i")],
            "view": ["view", str(a), "--no-open", "--no-wait"]}[command]
    code, err = run_cli(capsys, argv)
    assert code == 2
    if command == "reproduce":  # the checksum of the stage catches it first
        assert "open_loop.npz changed" in err
    else:
        assert "open_loop.npz" in err and "corrupted or truncated" in err


def test_empty_fields_in_open_loop_json_is_a_checkpoint_error(tiny_run, tmp_path, capsys):
    a = copy_run(tiny_run, tmp_path / "A")
    meta = json.loads((a / "open_loop.json").read_text())
    meta["fields"] = {}
    (a / "open_loop.json").write_text(json.dumps(meta))
    code, err = run_cli(capsys, ["identify", str(a / "open_loop.json"), "--out",
                                 str(tmp_path / "i")])
    assert code == 2 and "open_loop.json" in err and "corrupted" in err
    from overact_pin.open_loop import OpenLoopResult

    with pytest.raises(CheckpointError, match="open_loop.json"):
        OpenLoopResult.load(a / "open_loop")


# ------------------------------------------------------------------ item 7: the smaller ones
def test_fast_keeps_n_directions_zero_and_rejects_it(tmp_path, capsys):
    (tmp_path / "c.toml").write_text("[suite]\nn_directions = 0\n")
    code, err = run_cli(capsys, ["reproduce", "--fast", "--config", str(tmp_path / "c.toml"),
                                 "--out", str(tmp_path / "o"), "--no-progress"])
    assert code == 2 and "n_directions = 0" in err
    assert not (tmp_path / "o").exists()


def test_search_space_is_validated_in_its_own_terms_before_the_folder(tmp_path, capsys):
    (tmp_path / "c.toml").write_text('[search.bounds]\n"Qd_v1" = [-600.0, 300.0]\n')
    for command in ("reproduce", "tune"):
        out = tmp_path / command
        code, err = run_cli(capsys, [command, "--config", str(tmp_path / "c.toml"), "--out",
                                     str(out), "--no-progress"])
        assert code == 2, err
        assert "Qd_v1[0]" in err and "lower = -600.0 (log10)" in err and "qd[" not in err
        assert not out.exists()


def test_workers_are_recorded(tmp_path, capsys):
    (tmp_path / "c.toml").write_text(TINY_TOML)
    out = tmp_path / "o"
    assert run_cli(capsys, ["reproduce", "--config", str(tmp_path / "c.toml"), "--out",
                            str(out), "--workers", "2", "--no-progress"])[0] == 0
    assert "workers = 2" in (out / "reproduce.toml").read_text()
    assert json.loads((out / "results.json").read_text())["config"]["ga"]["workers"] == 2


def test_foreign_checkpoint_in_reproduce_names_restart(tmp_path):
    out = tmp_path / "o"
    from overact_pin.pipeline.folder import TUNING_CHECKPOINT, prepare

    prepare(out, TINY, resume=True)
    write_checkpoint(out / TUNING_CHECKPOINT, "another run", TuningState.empty(genes=16, seed=0))
    with pytest.raises(CheckpointError, match="belongs to another run") as err:
        reproduce(TINY, out)
    assert "--restart" in str(err.value) and "without resume" not in str(err.value)


@pytest.mark.parametrize("rng", ["abc", 1.5, True, -1, [1, "x"]])
def test_tune_allocator_bad_rng_is_invalid_input(planar, rng):
    from overact_pin.maneuvers import ManeuverSuite

    with pytest.raises(InvalidInput, match="rng = "):
        tune_allocator(planar, ManeuverSuite(n_directions=4), generations=1, population=4,
                       rng=rng)


def test_a_chosen_point_that_never_saturates_is_infeasible_and_warned(tmp_path, capsys):
    cfg = ReproduceConfig(suite=SuiteConfig(n_directions=6, t_max=0.3),
                          ga=GAConfig(generations=1, population=4))
    with pytest.warns(RunWarning, match="reaches the saturation radius in 0 of its 6"):
        result = reproduce(cfg, tmp_path / "o")
    s = json.loads((tmp_path / "o" / "results.json").read_text())
    assert s["open_loop"]["chosen"]["feasible"] is False
    assert s["warnings"] == list(result.warnings) and len(result.warnings) == 1
    assert "**Warning.**" in (tmp_path / "o" / "report.md").read_text()
    (tmp_path / "c.toml").write_text("[suite]\nn_directions = 6\nt_max = 0.3\n"
                                     "[ga]\ngenerations = 1\npopulation = 4\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the CLI prints it once, as a line, not a warning
        code = main(["reproduce", "--config", str(tmp_path / "c.toml"), "--out",
                     str(tmp_path / "cli"), "--no-progress"])
    assert code == 0
    err = capsys.readouterr().err
    assert err.count("overact-pin reproduce: warning: the chosen allocator reaches") == 1
    np.testing.assert_equal(s["open_loop"]["chosen"]["directions_reaching_saturation"], 0)
