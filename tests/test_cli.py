"""Every ``overact-pin`` command: a happy path, and a bad input that is one line, exit code 2.

The deeper behaviour of each command is tested beside its library code (test_tuning,
test_identification, test_pipeline, test_viewer, test_cli_design); this file checks the shared
contract of the CLI: every command is registered, and bad input never shows a traceback.
"""

from __future__ import annotations

import pytest

from overact_pin._version import __version__
from overact_pin.cli import COMMANDS, EXIT_ERROR, build_parser, interrupted_inside, main


def test_every_command_is_registered():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")  # argparse's public listing
    assert tuple(sub.choices) == COMMANDS


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"overact-pin {__version__}"


def test_no_command_prints_the_help_and_fails(capsys):
    assert main([]) == EXIT_ERROR
    assert "COMMAND" in capsys.readouterr().err


def test_info_happy_path(capsys):
    assert main(["info"]) == 0
    out = capsys.readouterr().out
    assert "planar_3r" in out and "y(q0) =" in out and "det(J Jᵀ)(q0)" in out


def test_design_happy_path(tmp_path, capsys):
    code = main(["design", "--t1", "8", "12", "--t2", "12", "16", "--cmax", "0.66",
                 "--out", str(tmp_path)])
    assert code == 0
    assert "K(s)" in capsys.readouterr().out or (tmp_path / "design.json").exists()


@pytest.mark.parametrize(("argv", "match"), [
    (["info", "--urdf", "/nonexistent/robot.urdf", "--ee-frame", "ee"], "robot.urdf"),
    (["design", "--t1", "8", "12", "--t2", "12", "16", "--cmax", "1.5"], "c_max"),
    (["tune", "--generations", "0"], "generations = 0"),
    (["identify", "/nonexistent/run"], "/nonexistent/run"),
    (["view", "/nonexistent/run", "--no-open", "--no-wait"], "/nonexistent/run"),
    (["reproduce", "--workers", "0", "--no-progress"], "--workers 0"),
])
def test_bad_input_is_one_line_exit_2_no_traceback(argv, match, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # commands with a default --out write nothing elsewhere
    assert main(argv) == EXIT_ERROR
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"overact-pin {argv[0]}: error: ")
    assert match in lines[0]
    assert "Traceback" not in captured.err + captured.out


def test_a_bad_backend_in_the_environment_is_one_line_naming_it(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("OVERACT_PIN_BACKEND", "Numba")
    out = tmp_path / "out"
    assert main(["reproduce", "--fast", "--out", str(out), "--no-progress"]) == EXIT_ERROR
    captured = capsys.readouterr()
    assert captured.err.strip() == ("overact-pin reproduce: error: OVERACT_PIN_BACKEND='Numba' "
                                    "is unknown; valid backends: numba, numpy")
    assert not out.exists()  # refused before the folder is touched


def test_an_interrupt_inside_a_compiled_kernel_is_one_line(monkeypatch, capsys):
    """SIGINT while a numba kernel runs reaches Python as a SystemError caused by the
    KeyboardInterrupt (seen in test_bad_inputs' SIGINT test): exit 130 and one line."""
    from overact_pin.cli import info

    def kernel(args):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as e:
            raise SystemError("CPUDispatcher(...) returned a result with an exception set") from e

    monkeypatch.setattr(info, "run", kernel)
    assert main(["info"]) == 130
    assert capsys.readouterr().err.strip() == "overact-pin info: interrupted"
    assert not interrupted_inside(SystemError("another"))

    def other(args):
        raise SystemError("a real one")

    monkeypatch.setattr(info, "run", other)
    with pytest.raises(SystemError, match="a real one"):
        main(["info"])
