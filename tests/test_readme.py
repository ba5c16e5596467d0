"""The README's commands, config example and Python snippets are real."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import numpy as np

from overact_pin import ReproduceConfig
from overact_pin.config import from_mapping

README = Path(__file__).resolve().parents[1] / "README.md"
TEXT = README.read_text(encoding="utf-8")


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", TEXT, re.S)


def test_readme_opens_with_the_two_fresh_machine_commands():
    bash = _blocks("bash")
    assert bash[0].strip() == "pip install . && overact-pin reproduce --out overact_pin_out"
    assert bash[1].strip() == 'pip install ".[test]" && python -m pytest'
    # the first two code blocks of the file are these two
    first_two = re.findall(r"```\w*\n(.*?)```", TEXT, re.S)[:2]
    assert first_two == bash[:2]


def test_ci_runs_the_readme_test_command():
    ci = (README.parent / ".ci" / "run").read_text()
    assert "<!-- test-command -->" in TEXT and "test-command" in ci


def test_readme_config_example_is_a_valid_config():
    (toml,) = _blocks("toml")
    cfg = from_mapping(tomllib.loads(toml), ReproduceConfig)
    assert cfg.robot.example_robot_data == "panda"
    assert cfg.closed_loop.model_error == 0.2


def test_readme_quickstart_runs():
    snippet = _blocks("python")[0]
    scope: dict = {}
    exec(compile(snippet, "README quickstart", "exec"), scope)  # noqa: S102
    np.testing.assert_allclose(scope["run"].y[-1], [0.32, 0.01], atol=0.005)  # spec §2
