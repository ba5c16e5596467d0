"""The examples in the docstrings of the packages outside the core run and print what they say."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

PACKAGES = ("tuning", "hinf", "pipeline", "viewer")
MODULES = ("paper", "config", "_io", "plots")


def _modules() -> list[str]:
    names = [f"overact_pin.{m}" for m in MODULES]
    for pkg in PACKAGES:
        mod = importlib.import_module(f"overact_pin.{pkg}")
        names.append(mod.__name__)
        names += [i.name for i in pkgutil.walk_packages(mod.__path__, f"{mod.__name__}.")]
    return names


@pytest.mark.slow
@pytest.mark.parametrize("name", _modules())
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.failed == 0
