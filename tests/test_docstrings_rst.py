"""Every public docstring is valid reST after napoleon, in seconds instead of a docs build.

The docs site is built with ``-W`` in CI (a five-minute build); this test parses the same
docstrings the way autodoc + napoleon see them (numpy style) with docutils and fails on the
first warning, so a ``|x|`` read as a substitution, a table column too narrow or a title
underline too short is found by the test suite, with the object's name.
"""

from __future__ import annotations

import importlib
import inspect
import io
import sys
from pathlib import Path

import pytest

docutils_core = pytest.importorskip("docutils.core")
napoleon = pytest.importorskip("sphinx.ext.napoleon")
napoleon_docstring = pytest.importorskip("sphinx.ext.napoleon.docstring")

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "docs" / "_ext"))
overact_docs = pytest.importorskip("overact_docs")

#: reST roles and directives of Sphinx that plain docutils does not know (not errors here).
_SPHINX_ONLY = ("Unknown interpreted text role", "Unknown directive type", 'No role entry for',
                'No directive entry for', "Unknown target name")


def _docstrings():
    config = napoleon.Config(napoleon_numpy_docstring=True, napoleon_google_docstring=False,
                             napoleon_use_ivar=True, napoleon_use_rtype=False)
    for modname in overact_docs.public_modules():
        module = importlib.import_module(modname)
        items = [(modname, module)]
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != modname:
                continue
            if inspect.isclass(obj) or inspect.isfunction(obj):
                items.append((f"{modname}.{name}", obj))
                if inspect.isclass(obj):
                    for mname, member in vars(obj).items():
                        if not mname.startswith("_") and (inspect.isfunction(member)
                                                          or isinstance(member, property)):
                            items.append((f"{modname}.{name}.{mname}", member))
        for qual, obj in items:
            doc = inspect.getdoc(obj)
            if doc:
                what = "module" if inspect.ismodule(obj) else (
                    "class" if inspect.isclass(obj) else "function")
                yield qual, str(napoleon_docstring.NumpyDocstring(doc, config, what=what))


def _problems(text: str) -> list[str]:
    stream = io.StringIO()
    docutils_core.publish_doctree(text, settings_overrides={
        "report_level": 2, "halt_level": 5, "warning_stream": stream})
    return [ln for ln in stream.getvalue().splitlines()
            if any(f"({level}" in ln for level in ("WARNING", "ERROR", "SEVERE"))
            and not any(s in ln for s in _SPHINX_ONLY)]


def test_public_docstrings_are_valid_rest():
    bad = []
    for qual, text in _docstrings():
        problems = _problems(text)
        if problems:
            bad.append(f"{qual}: {problems[0]}")
    assert not bad, "docstrings the -W docs build rejects:\n" + "\n".join(bad)
