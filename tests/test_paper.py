"""paper.py holds the paper's values, and the layers that use them agree with it."""

from __future__ import annotations

import numpy as np

from overact_pin import paper


def test_values_and_their_users_agree():
    from overact_pin import hinf
    from overact_pin.allocators.base import DEFAULT_TS
    from overact_pin.maneuvers import ManeuverSuite
    from overact_pin.pipeline import PAPER, DesignConfig, GAConfig
    from overact_pin.robot_spec import PAPER_Q0

    assert paper.PI_GAINS == (6.56, 13.74) and hinf.PAPER_GAINS == paper.PI_GAINS
    assert (hinf.DEFAULT_XI, hinf.DEFAULT_WD) == (paper.TEMPLATE_XI, paper.TEMPLATE_WD)
    assert (paper.TEMPLATE_XI, paper.TEMPLATE_WD) == (0.7, 3.0)
    assert (DesignConfig().xi, DesignConfig().wd) == (0.7, 3.0)
    assert (GAConfig().generations, GAConfig().population) == (10, 40)
    assert PAPER == {"kp": 6.56, "ki": 13.74, "c_max": 0.66, "generations": 10,
                     "population": 40, "xi": 0.7, "wd": 3.0}
    # copies still held by the core modules
    assert np.array_equal(PAPER_Q0, paper.Q0_PLANAR_3R)
    assert DEFAULT_TS == ManeuverSuite().ts == paper.TS
    assert ManeuverSuite().speed == paper.MANOEUVRE_SPEED
