"""The package's top level: ``__all__``, the lazy map and the real exports agree."""

from __future__ import annotations

import ast
import importlib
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
