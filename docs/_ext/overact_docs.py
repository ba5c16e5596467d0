"""Sphinx extension that writes the generated sources of the overact_pin site.

Nothing in the site lists modules, names or numbers by hand:

- ``api/index.rst``: one autosummary entry per public module or sub-package, found with
  :mod:`pkgutil` (a module whose name starts with ``_`` is private), and one row per name of
  ``overact_pin.__all__`` linking to the module page that documents it. Autosummary then writes
  one page per module from ``_templates/autosummary/module.rst``.
- ``notebooks/*.ipynb``: copies of the committed notebooks, executed by myst-nb.
- ``_generated/reproduce/``: a run of the public CLI, ``overact-pin reproduce``, whose
  ``report.md`` and figures the "differences from the paper" and "getting started" pages include.

At the end of reading, every name of ``overact_pin.__all__`` must be a documented Python object,
else the build warns (an error with ``-W``).
"""

from __future__ import annotations

import hashlib
import importlib
import os
import pkgutil
import re
import shutil
import subprocess
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

PACKAGE = "overact_pin"
DOCS = Path(__file__).resolve().parents[1]
ROOT = DOCS.parent
GENERATED = DOCS / "_generated"
RUN_DIR = GENERATED / "reproduce"
API_DIR = DOCS / "api"
NOTEBOOKS_SRC = ROOT / "notebooks"
NOTEBOOKS_DST = DOCS / "notebooks"

#: Names of ``__all__`` that are not classes, functions or exceptions of a module.
DATA_NAMES = ("__version__",)


# ---------------------------------------------------------------------- discovery
def public_modules(package: str = PACKAGE) -> list[str]:
    """Return the dotted names of the public modules and sub-packages of ``package``, sorted.

    Parameters
    ----------
    package : str
        Importable package name.

    Returns
    -------
    list of str
        ``package`` itself is not included; a module is private when any component of its name
        starts with ``_`` (``overact_pin._io``, ``overact_pin.cli._robot``, ``cli.__main__``).
    """
    root = importlib.import_module(package)
    names = []
    for info in pkgutil.walk_packages(root.__path__, prefix=f"{package}.",
                                      onerror=_raise):
        if any(part.startswith("_") for part in info.name.split(".")):
            continue
        names.append(info.name)
    return sorted(names)


def _raise(name: str) -> None:
    raise ImportError(f"cannot import {name} while listing the public modules")


def documenting_module(name: str, package: str = PACKAGE) -> str:
    """Return the public module whose page documents ``package.name``.

    Parameters
    ----------
    name : str
        A name of ``package.__all__``.
    package : str
        Importable package name.

    Returns
    -------
    str
        The object's ``__module__`` (a class or function), else ``package`` itself (data such
        as ``__version__``).
    """
    if name in DATA_NAMES:
        return package
    module = getattr(getattr(importlib.import_module(package), name), "__module__", None)
    return module if isinstance(module, str) else package


def api_index(package: str = PACKAGE) -> str:
    """Return the reST source of the API index of ``package``.

    Parameters
    ----------
    package : str
        Importable package name.

    Returns
    -------
    str
        The index: an autosummary that generates one page per public module, then the package
        docstring and a table of ``__all__`` (each row a link to the object on its module's
        page).
    """
    module = importlib.import_module(package)
    title = "API reference"
    lines = [
        ".. This file is written by docs/_ext/overact_docs.py at every build: do not edit.",
        "",
        title,
        "=" * len(title),
        "",
        f"One page per public module of ``{package}``; the names most programs need are also",
        f"importable from ``{package}`` itself (:ref:`below <public-names>`).",
        "",
        ".. autosummary::",
        "   :toctree: generated",
        "   :template: autosummary/module.rst",
        "",
    ]
    lines += [f"   {name}" for name in public_modules(package)]
    lines += [
        "",
        ".. _public-names:",
        "",
        f"The ``{package}`` package",
        "-" * (len(package) + 16),
        "",
        f".. automodule:: {package}",
        "   :no-members:",
        "",
        ".. py:data:: __version__",
        "   :type: str",
        "",
        f"   The installed version of {package}.",
        "",
        f"Everything below is importable from ``{package}`` directly (``from {package} import",
        "Robot``); each name links to its documentation on the page of the module that defines",
        "it.",
        "",
        ".. list-table::",
        "   :header-rows: 1",
        "   :widths: 30 30",
        "",
        "   * - name",
        "     - defined in",
    ]
    for name in _public_names(module):
        if name in DATA_NAMES:
            continue
        where = documenting_module(name, package)
        lines += [f"   * - :py:obj:`{package}.{name} <{where}.{name}>`",
                  f"     - :py:mod:`{where}`"]
    return "\n".join(lines) + "\n"


def _public_names(module: Any) -> list[str]:
    return sorted(module.__all__)


# ---------------------------------------------------------------------- generation
def source_hash(package: str = PACKAGE) -> str:
    """Return a digest of the package's Python sources and data (what a run depends on).

    Parameters
    ----------
    package : str
        Importable package name.

    Returns
    -------
    str
        Hex digest over the relative paths and bytes of every file of the package.
    """
    root = Path(importlib.import_module(package).__file__ or "").parent
    digest = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def write_if_changed(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically unless it already holds exactly that.

    Parameters
    ----------
    path : pathlib.Path
        Destination; its folder is created.
    text : str
        Content (UTF-8).
    """
    if path.exists() and path.read_text(encoding="utf-8") == text:
        return  # an unchanged source is not re-read by Sphinx
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def copy_notebooks(src: Path = NOTEBOOKS_SRC, dst: Path = NOTEBOOKS_DST) -> list[str]:
    """Mirror ``src/*.ipynb`` into ``dst`` (removing notebooks no longer in ``src``).

    Parameters
    ----------
    src, dst : pathlib.Path
        The committed notebooks; the folder the site reads them from.

    Returns
    -------
    list of str
        The notebook names (stems), sorted.
    """
    dst.mkdir(parents=True, exist_ok=True)
    names = sorted(p.stem for p in src.glob("*.ipynb"))
    for old in dst.glob("*.ipynb"):
        if old.stem not in names:
            old.unlink()
    for name in names:
        write_if_changed(dst / f"{name}.ipynb",
                         (src / f"{name}.ipynb").read_text(encoding="utf-8"))
    return names


def reproduce_command(out: Path) -> list[str]:
    """Return the public CLI command the site's numbers come from (the paper's full budget).

    Parameters
    ----------
    out : pathlib.Path
        Output folder of the run.

    Returns
    -------
    list of str
        ``python -m overact_pin.cli reproduce --out OUT --no-progress`` (the README's first
        command, with another folder and no progress bar).
    """
    return [sys.executable, "-m", f"{PACKAGE}.cli", "reproduce", "--out", str(out),
            "--no-progress"]


def run_reproduce(out: Path = RUN_DIR) -> Path:
    """Run ``overact-pin reproduce`` into ``out`` unless it already holds a run of this code.

    Parameters
    ----------
    out : pathlib.Path
        Output folder, owned by the docs build. A run made by other sources (another
        :func:`source_hash`) is replaced (``--restart``).

    Returns
    -------
    pathlib.Path
        The run's ``report.md``.

    Raises
    ------
    RuntimeError
        If the command fails; its output is in the message.
    """
    stamp = out / ".source-hash"
    current = source_hash()
    report = out / "report.md"
    if report.exists() and stamp.exists() and stamp.read_text(encoding="utf-8") == current:
        return report
    cmd = reproduce_command(out)
    if out.exists() and not (out / "overact_pin_run.json").exists():
        shutil.rmtree(out)  # the docs build's own folder, from a version without run markers
    if out.exists():
        cmd.append("--restart")
    env = dict(os.environ, MPLBACKEND="Agg")
    res = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
    if res.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({res.returncode}):\n{res.stdout}{res.stderr}")
    write_if_changed(stamp, current)
    return report


def _generate(app: Any, config: Any) -> None:
    """Write every generated source before Sphinx looks for sources (``config-inited``)."""
    os.environ.pop("OVERACT_PIN_VIEWER", None)  # the notebooks' browser-viewer cells stay off
    write_if_changed(API_DIR / "index.rst", api_index())
    copy_notebooks()
    run_reproduce()
    # notebook outputs cached by myst-nb belong to one version of the package's sources
    cache = Path(config.nb_execution_cache_path)
    stamp = GENERATED / "notebook-cache-source-hash"
    current = source_hash()
    _STALE_NOTEBOOKS.clear()
    if not stamp.exists() or stamp.read_text(encoding="utf-8") != current:
        shutil.rmtree(cache, ignore_errors=True)
        write_if_changed(stamp, current)
        _STALE_NOTEBOOKS.append(True)


#: Set by :func:`_generate` when the package changed since the notebooks were last executed.
_STALE_NOTEBOOKS: list[bool] = []


def _outdated_notebooks(app: Any, env: Any, added: Any, changed: Any,
                        removed: Any) -> list[str]:
    """Re-read (so re-execute) every notebook page when the package's sources changed."""
    if not _STALE_NOTEBOOKS:
        return []
    return sorted(d for d in env.found_docs if d.startswith(f"{NOTEBOOKS_DST.name}/"))


def missing_names(documented: Iterable[str], package: str = PACKAGE) -> list[str]:
    """Return the names of ``package.__all__`` with no documented object.

    Parameters
    ----------
    documented : iterable of str
        Full names of the documented Python objects (``overact_pin.robot.Robot``).
    package : str
        Importable package name.

    Returns
    -------
    list of str
        A name counts as documented when ``package.NAME`` or its defining module's
        ``MODULE.NAME`` is among ``documented``.
    """
    have = set(documented)
    module = importlib.import_module(package)
    return [name for name in _public_names(module)
            if f"{package}.{name}" not in have
            and f"{documenting_module(name, package)}.{name}" not in have]


def missing_run_files(page: Path, run_dir: Path) -> list[str]:
    """Return the output files a page names (````name.ext```` in its text) absent from a run.

    Parameters
    ----------
    page : pathlib.Path
        A reST page describing ``overact-pin reproduce``'s output folder.
    run_dir : pathlib.Path
        A folder written by that command.

    Returns
    -------
    list of str
        Names of ``.json``, ``.md``, ``.toml``, ``.png`` files the page mentions that the run
        did not write, sorted.
    """
    named = set(re.findall(r"``([\w-]+\.(?:json|md|toml|png))``", page.read_text("utf-8")))
    return sorted(name for name in named if not (run_dir / name).is_file())


def _check_getting_started(app: Any, env: Any) -> None:
    """Warn when the getting-started page names a file the reproduce run did not write."""
    from sphinx.util import logging

    for name in missing_run_files(DOCS / "getting_started.rst", RUN_DIR):
        logging.getLogger(__name__).warning(
            "getting_started.rst names %s, which overact-pin reproduce did not write", name)


def _check_public_names(app: Any, env: Any) -> None:
    """Warn (an error with ``-W``) for a public name without a page (``env-check-consistency``)."""
    from sphinx.util import logging

    documented = env.get_domain("py").objects
    modules = set(public_modules())
    for name in missing_names(documented):
        where = documenting_module(name)
        why = ("it has no docstring, or it is not a class, function or exception" if
               where in modules or where == PACKAGE else f"{where} is private (no page)")
        logging.getLogger(__name__).warning(
            "%s.%s is in %s.__all__ but no page documents it: %s", PACKAGE, name, PACKAGE, why)


#: Docstrings of attributes, data and properties as written, kept from napoleon (see below).
_PROSE: dict[str, list[str]] = {}
_PROSE_KINDS = ("attribute", "data", "property")


def _keep_prose(app: Any, what: str, name: str, obj: Any, options: Any,
                lines: list[str]) -> None:
    """Remember a section-less attribute docstring before napoleon reads it.

    Napoleon reads the first line of an attribute's docstring as ``type: description`` and so
    turns ``Template damping [rad/s] (paper §5: xi = 0.7)`` into a type field; the package
    writes these docstrings as plain prose.
    """
    if what in _PROSE_KINDS and not any(re.fullmatch(r"-{3,}", line.strip()) for line in lines):
        _PROSE[name] = list(lines)


def _restore_prose(app: Any, what: str, name: str, obj: Any, options: Any,
                   lines: list[str]) -> None:
    """Put back the docstring :func:`_keep_prose` kept, after napoleon ran."""
    if name in _PROSE:
        lines[:] = _PROSE.pop(name)


def setup(app: Any) -> dict[str, Any]:
    """Register the generation step and the public-name check."""
    app.connect("config-inited", _generate)  # before Sphinx lists the sources
    app.connect("autodoc-process-docstring", _keep_prose, priority=400)  # napoleon: 500
    app.connect("autodoc-process-docstring", _restore_prose, priority=600)
    app.connect("env-get-outdated", _outdated_notebooks)
    app.connect("env-check-consistency", _check_public_names)
    app.connect("env-check-consistency", _check_getting_started)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
