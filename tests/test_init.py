"""The package's top level: ``__all__``, the lazy map and the real exports agree."""

from __future__ import annotations

import ast
import importlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

import overact_pin

INIT = Path(overact_pin.__file__)


def _type_checking_imports() -> dict[str, str]:
    """``{name: module}`` of the imports under ``if TYPE_CHECKING:`` in ``__init__.py``."""
    tree = ast.parse(INIT.read_text(encoding="utf-8"))
    found: dict[str, str] = {}
    for node in tree.body:
        if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING":
            for imp in node.body:
                assert isinstance(imp, ast.ImportFrom) and imp.level == 1
                for alias in imp.names:
                    found[alias.asname or alias.name] = imp.module or ""
    return found


def test_all_is_unique_and_covers_the_lazy_map():
    names = overact_pin.__all__
    assert len(names) == len(set(names))
    assert set(overact_pin._LAZY) <= set(names)
    eager = set(names) - set(overact_pin._LAZY)
    for name in eager:  # the rest is imported eagerly
        assert name in vars(overact_pin), name


def test_lazy_map_and_type_checking_imports_agree():
    assert _type_checking_imports() == overact_pin._LAZY


@pytest.mark.parametrize("name", sorted(overact_pin._LAZY))
def test_every_lazy_name_imports_from_its_module(name):
    value = getattr(overact_pin, name)
    module = importlib.import_module(f"overact_pin.{overact_pin._LAZY[name]}")
    assert value is getattr(module, name)
    assert name in dir(overact_pin)


def test_unknown_attribute_is_an_attribute_error():
    with pytest.raises(AttributeError, match="has no attribute 'nope'"):
        overact_pin.nope  # noqa: B018


# --- what importing costs: heavy libraries load where they are first used -------------------
#: Libraries a plain ``import overact_pin`` and the CLI's start-up (``overact-pin --help``) do
#: not import: each costs 0.1-1 s, and python-control pulls in scipy.signal and pyplot.
HEAVY = ("numpy", "scipy", "matplotlib", "control", "slycot", "pinocchio", "pymoo", "numba",
         "meshcat", "dask", "tqdm")


def _imported_after(code: str) -> set[str]:
    """Top-level packages in ``sys.modules`` of a fresh interpreter after running ``code``."""
    probe = (f"{code}\nimport sys\n"
             "print(' '.join(sorted({m.split('.')[0] for m in sys.modules})))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         check=True, env={**os.environ, "PYTHONPATH": str(INIT.parents[1])})
    return set(out.stdout.split())


def test_plain_import_loads_no_heavy_library():
    assert _imported_after("import overact_pin").isdisjoint(HEAVY)


def test_cli_start_up_loads_no_heavy_library():
    # every sub-command's parser is built (what `overact-pin --help` does)
    loaded = _imported_after("from overact_pin.cli import build_parser\nbuild_parser()")
    assert loaded.isdisjoint(HEAVY), sorted(loaded & set(HEAVY))


def test_planar_reproduce_path_does_not_import_the_cluster_pipeline():
    probe = ("import sys, overact_pin.pipeline.run, overact_pin.pipeline.report\n"
             "print(' '.join(m for m in sys.modules if m.startswith('overact_pin.')))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         check=True, env={**os.environ, "PYTHONPATH": str(INIT.parents[1])})
    loaded = set(out.stdout.split())
    assert "overact_pin.pipeline.run" in loaded  # the probe ran
    # (cluster_layout, the names of a cluster run folder's files, is tiny and shared)
    cluster = {"overact_pin.pipeline.cluster", "overact_pin.pipeline.cluster_report",
               "overact_pin.pipeline.cluster_compare"}
    assert not {m for m in loaded if m in cluster or m.startswith("overact_pin.spacecraft")}


def test_pipeline_lazy_map_matches_its_type_checking_imports_and_all():
    import overact_pin.pipeline as pipeline

    tree = ast.parse(Path(pipeline.__file__).read_text(encoding="utf-8"))
    found: dict[str, str] = {}
    for node in tree.body:
        if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING":
            for imp in node.body:
                assert isinstance(imp, ast.ImportFrom) and imp.level == 1
                for alias in imp.names:
                    found[alias.asname or alias.name] = imp.module or ""
    assert found == pipeline._LAZY
    assert sorted(pipeline.__all__) == sorted(pipeline._LAZY)
    for name, module in pipeline._LAZY.items():
        assert getattr(pipeline, name) is getattr(
            importlib.import_module(f"overact_pin.pipeline.{module}"), name)
    with pytest.raises(AttributeError, match="has no attribute 'nope'"):
        pipeline.nope  # noqa: B018
