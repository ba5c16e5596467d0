"""The runnable examples in the spacecraft sub-package's docstrings."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ["attitude", "cluster", "compare", "design", "dynamics", "identify", "integrators",
           "model", "plotting", "slew", "steering"]


@pytest.mark.parametrize("name", MODULES)
def test_doctests(name):
    module = importlib.import_module(f"overact_pin.spacecraft.{name}")
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0


def test_package_doctest():
    import overact_pin.spacecraft as pkg

    result = doctest.testmod(pkg)
    assert result.attempted > 0 and result.failed == 0
