"""Fixtures of the spacecraft tests.

- ``sc``: the default spacecraft of :func:`overact_pin.spacecraft.build_spacecraft` (the bus
  and the four-CMG pyramid), built once per test module.
"""

from __future__ import annotations

import pytest

from overact_pin.spacecraft import Spacecraft, build_spacecraft


@pytest.fixture(scope="module")
def sc() -> Spacecraft:
    """The default spacecraft (100 kg bus, four CMGs), one per module."""
    return build_spacecraft()
