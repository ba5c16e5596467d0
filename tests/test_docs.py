"""The documentation site's sources: every public name and module gets a page, examples run.

These checks need no Sphinx: they test the generator (docs/_ext/overact_docs.py) and the
hand-written pages. The full build, with warnings as errors and the doctest builder, runs in CI
(.ci/run) after the tests.
"""

from __future__ import annotations

import doctest
import re
import runpy
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import overact_pin
from scripts import load_script

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
GETTING_STARTED = DOCS / "getting_started.rst"
README = ROOT / "README.md"


def _generator():
    return load_script("docs/_ext/overact_docs.py")


gen = _generator()


# ---------------------------------------------------------------------- API pages
def test_every_public_name_has_a_page():
    index = gen.api_index()
    modules = gen.public_modules()
    for name in overact_pin.__all__:
        if name in gen.DATA_NAMES:
            assert f".. py:data:: {name}" in index
            continue
        where = gen.documenting_module(name)
        obj = getattr(overact_pin, name)
        assert where in modules, f"{name} is defined in {where}, which has no page"
        assert f":py:obj:`overact_pin.{name} <{where}.{name}>`" in index, name
        # the module page documents it: automodule :members: lists the module's own
        # members that have a docstring
        assert obj.__module__ == where
        assert (obj.__doc__ or "").strip(), f"{where}.{name} has no docstring, so no entry"
    assert gen.missing_names(f"{gen.documenting_module(n)}.{n}"
                             for n in overact_pin.__all__ if n not in gen.DATA_NAMES) == [
        "__version__"]


def test_missing_names_reports_an_undocumented_public_name():
    documented = {f"{gen.documenting_module(n)}.{n}" for n in overact_pin.__all__
                  if n not in gen.DATA_NAMES} | {"overact_pin.__version__"}
    assert gen.missing_names(documented) == []
    assert gen.missing_names(documented - {"overact_pin.robot.model.Robot"}) == ["Robot"]


def test_every_public_module_is_in_the_api_index():
    # independent of pkgutil: the files of the package, private parts left out
    src = Path(overact_pin.__file__).parent
    expected = set()
    for path in src.rglob("*.py"):
        parts = path.relative_to(src).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        if parts and not any(p.startswith("_") for p in parts):
            expected.add(".".join(("overact_pin", *parts)))
    assert set(gen.public_modules()) == expected
    listed = re.findall(r"^   (overact_pin\.\S+)$", gen.api_index(), re.M)
    assert listed == sorted(expected)


def test_a_new_module_gets_a_page_without_a_hand_edit(tmp_path, monkeypatch):
    pkg = tmp_path / "fakepkg"
    for rel, text in {
        "__init__.py": '"""Fake."""\nfrom .a import f\n__all__ = ["f", "__version__"]\n'
                       '__version__ = "1"\n',
        "a.py": '"""A."""\ndef f():\n    """F."""\n',
        "_b.py": "",
        "sub/__init__.py": "",
        "sub/c.py": "",
        "sub/_d.py": "",
        "_priv/__init__.py": "",
        "_priv/e.py": "",
        "__main__.py": "",
    }.items():
        (pkg / rel).parent.mkdir(parents=True, exist_ok=True)
        (pkg / rel).write_text(text)
    monkeypatch.syspath_prepend(str(tmp_path))
    assert gen.public_modules("fakepkg") == ["fakepkg.a", "fakepkg.sub", "fakepkg.sub.c"]
    index = gen.api_index("fakepkg")
    assert ":py:obj:`fakepkg.f <fakepkg.a.f>`" in index
    assert "   fakepkg.sub.c\n" in index and "sub._d" not in index and "_priv" not in index
    for name in [m for m in sys.modules if m == "fakepkg" or m.startswith("fakepkg.")]:
        del sys.modules[name]


def test_attribute_prose_survives_napoleon():
    lines = ["Template damping [rad/s] (paper §5: xi = 0.7)."]
    gen._keep_prose(None, "data", "m.X", None, None, lines)
    lines[:] = ["(paper §5: xi = 0.7).", "", ":type: Template damping [rad/s]"]  # napoleon
    gen._restore_prose(None, "data", "m.X", None, None, lines)
    assert lines == ["Template damping [rad/s] (paper §5: xi = 0.7)."]
    sections = ["Summary.", "", "Returns", "-------", "float"]
    gen._keep_prose(None, "property", "m.p", None, None, sections)
    assert "m.p" not in gen._PROSE  # a property with numpy sections is napoleon's
    function = ["Summary: a colon."]
    gen._keep_prose(None, "function", "m.f", None, None, function)
    assert "m.f" not in gen._PROSE


def test_module_template_documents_members_and_lists_them():
    template = (DOCS / "_templates" / "autosummary" / "module.rst").read_text()
    assert ".. automodule:: {{ fullname }}" in template and ":members:" in template
    assert "classes + exceptions + functions" in template


# ---------------------------------------------------------------------- getting started
def _directive_blocks(text: str, directive: str) -> list[str]:
    """Bodies of ``.. directive`` blocks (the indented lines after it, options dropped)."""
    blocks = []
    pattern = rf"^\.\. {re.escape(directive)}\n((?:[ ]{{3}}.*\n|\n)+)"
    for match in re.finditer(pattern, text, re.M):
        body = [line for line in match.group(1).splitlines()
                if not line.strip().startswith(":")]
        blocks.append(textwrap.dedent("\n".join(body)).strip("\n") + "\n")
    return blocks


def test_getting_started_has_only_doctests_and_the_readme_commands():
    text = GETTING_STARTED.read_text()
    kinds = re.findall(r"^\.\. (code-block|code|sourcecode|doctest|testcode)::(.*)$", text, re.M)
    assert sorted({k for k, _ in kinds}) == ["code-block", "doctest"]
    assert {lang.strip() for k, lang in kinds if k == "code-block"} == {"bash"}
    assert not re.search(r"::\n\n   ", text.replace(".. code-block:: bash\n\n", "")
                         .replace(".. doctest::\n\n", "")), "a literal block that does not run"
    bash = [b.strip() for b in _directive_blocks(text, "code-block:: bash")]
    readme = re.findall(r"```bash\n(.*?)```", README.read_text(), re.S)
    assert bash == [readme[0].strip(), readme[1].strip()]  # the README's two commands


@pytest.mark.slow
def test_getting_started_doctests_run():
    blocks = _directive_blocks(GETTING_STARTED.read_text(), "doctest::")
    assert len(blocks) >= 2
    parser, runner = doctest.DocTestParser(), doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    globs: dict = {}
    for i, block in enumerate(blocks):
        test = parser.get_doctest(block, globs, f"getting_started[{i}]", str(GETTING_STARTED), 0)
        assert test.examples, f"doctest block {i} has no example"
        runner.run(test)
    assert runner.failures == 0 and runner.tries > 5


def test_missing_run_files_names_what_a_run_did_not_write(tmp_path):
    page = tmp_path / "page.rst"
    page.write_text("writes ``report.md``, ``results.json`` and ``fig5_pareto.png``; not_this.md\n")
    (tmp_path / "report.md").write_text("")
    assert gen.missing_run_files(page, tmp_path) == ["fig5_pareto.png", "results.json"]


def test_procedure_page_states_the_package_defaults():
    from overact_pin import ManeuverSuite, ReproduceConfig, Robot, SearchSpace
    text = (DOCS / "procedure.md").read_text()
    suite, config = ManeuverSuite(), ReproduceConfig()
    robot = Robot.planar_3r()
    stated = {
        "$T_s$ = 0.01 s": suite.ts == 0.01,
        "$k_w$ (100 rad/s by default": config.closed_loop.kw == 100.0,
        "16 numbers for the planar arm": SearchSpace.default(robot).size == 16,
        "at speed $V$ (1 m/s)": suite.speed == 1.0,
        "directions (36\nby default)": suite.n_directions == 36,
        "10\ngenerations of 40 individuals": (config.ga.generations, config.ga.population)
        == (10, 40),
        "damping $\\xi$ = 0.7 and bandwidth $\\omega_d$ = 3 rad/s": (config.design.xi,
                                                                config.design.wd) == (0.7, 3.0),
    }
    for phrase, holds in stated.items():
        assert phrase in text, phrase
        assert holds, phrase


# ---------------------------------------------------------------------- configuration
def test_intersphinx_reads_only_vendored_inventories(monkeypatch):
    monkeypatch.setattr(sys, "path", list(sys.path))  # conf.py adds docs/_ext
    conf = runpy.run_path(str(DOCS / "conf.py"))
    mapping = conf["intersphinx_mapping"]
    assert {"python", "numpy", "scipy"} <= set(mapping)
    for name, (url, inventory) in mapping.items():
        assert url.startswith("https://"), name
        path = Path(inventory)
        assert path.is_file() and path.parent == DOCS / "_intersphinx", name
        assert path.read_bytes().startswith(b"# Sphinx inventory version 2\n"), name
    assert "numpydoc" in conf["extensions"] or "sphinx.ext.napoleon" in conf["extensions"]


def test_readme_and_ci_build_the_docs_with_warnings_as_errors():
    readme = README.read_text()
    command = 'pip install ".[docs]" && sphinx-build -W --keep-going -b html docs docs/_build/html'
    assert f"```bash\n{command}\n```" in readme
    ci = (ROOT / ".ci" / "run").read_text()
    assert ci.index('bash -euo pipefail -c "$test_cmd"') < ci.index("python -m sphinx")
    assert "-b html" in ci and "-b doctest" in ci and ci.count("-W --keep-going") >= 2
    gitignore = (ROOT / ".gitignore").read_text().split()
    assert {"/docs/_build/", "/docs/_generated/", "/docs/api/", "/docs/notebooks/"} <= set(
        gitignore)


def test_docs_python_is_ruff_clean():
    if shutil.which("ruff") is None:
        pytest.skip("ruff is not installed (pip install '.[test]')")
    res = subprocess.run([sys.executable, "-m", "ruff", "check", "docs"], cwd=ROOT,
                         capture_output=True, text=True, timeout=300, check=False)
    assert res.returncode == 0, res.stdout + res.stderr
