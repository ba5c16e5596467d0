"""urdfdom's stderr lines on a bad URDF: captured into the one-line error (issue 10 item 5/CLI)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from overact_pin import Robot
from overact_pin.exceptions import RobotModelError
from overact_pin.robot.native_stderr import captured_stderr, parser_message

#: Well-formed XML whose joint names a child link that does not exist (urdfdom: "Failed to build
#: tree"), and XML that does not parse at all (urdfdom: "XML_ERROR_PARSING").
DANGLING = ('<robot name="x"><link name="a"/><joint name="j" type="revolute"><parent link="a"/>'
            '<child link="b"/><axis xyz="0 0 1"/>'
            '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>')
TRUNCATED = '<robot name="x"><link name="a"/><joint name="j" type="revolute">'
CASES = [
    (DANGLING, r"urdfdom: Failed to build tree: child link \[b\] of joint \[j\] not found\)$"),
    (TRUNCATED, r"urdfdom: Error=XML_ERROR_[A-Z_]+ ErrorID=\d+ .*\)$"),
]


def test_capture_takes_descriptor_2_and_restores_it(capfd):
    with captured_stderr() as out:
        os.write(2, b"native line\n")
    os.write(2, b"after\n")
    assert out.text == "native line\n"
    assert capfd.readouterr().err == "after\n"


def test_capture_restores_descriptor_2_when_the_block_raises(capfd):
    with pytest.raises(ZeroDivisionError), captured_stderr() as out:
        os.write(2, b"before the error\n")
        1 / 0  # noqa: B018
    os.write(2, b"after\n")
    assert out.text == "before the error\n"
    assert capfd.readouterr().err == "after\n"


def test_parser_message_is_one_line_without_source_locations():
    text = ("Error:   Error=XML_ERROR_PARSING ErrorID=15 (0xf) Line number=1\n"
            "         at line 103 in /project/urdfdom/urdf_parser/src/model.cpp\n")
    assert parser_message(text) == "Error=XML_ERROR_PARSING ErrorID=15 (0xf) Line number=1"
    assert parser_message("") == ""


@pytest.mark.parametrize("urdf, match", CASES, ids=["dangling-child", "truncated-xml"])
def test_api_error_carries_the_parser_message_and_nothing_is_printed(urdf, match, capfd):
    with pytest.raises(RobotModelError, match=match) as err:
        Robot.from_urdf(urdf, "a")
    assert str(err.value).startswith("cannot parse the URDF string as URDF: The XML stream does "
                                     "not contain a valid URDF model (urdfdom: ")
    assert capfd.readouterr().err == ""


def test_a_good_urdf_prints_nothing_more(capfd):
    Robot.planar_3r()
    assert capfd.readouterr().err == ""


@pytest.mark.parametrize("urdf, match", CASES, ids=["dangling-child", "truncated-xml"])
def test_cli_prints_exactly_one_line(urdf, match, tmp_path):
    path = tmp_path / "bad.urdf"
    path.write_text(urdf)
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2] / "src"))
    proc = subprocess.run([sys.executable, "-m", "overact_pin.cli", "info", "--urdf", str(path)],
                          capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"overact-pin info: error: cannot parse {str(path)!r} as URDF: ")
    assert re.search(match, lines[0]), lines[0]
    assert proc.stdout == ""
