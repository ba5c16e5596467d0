"""``overact-pin reproduce --robot NAME --fast`` end to end on arms of the zoo (issue 17 item 4).

Slow (about half a minute per arm): the fast budget's tuning, identification, H∞ PI design and
closed-loop validation on the UR5 and UR10 and the Kinova (continuous joints), each loaded with
its defaults: the PI is feasible (coupling below its bound), the closed loop stays finite and
follows the ramp better than the open loop; likewise the so100 (floating root locked with
``--fixed-base``). Under the general saturation rule (issue 13 item 5) their manoeuvres end at
the envelope along d or at a joint limit.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from overact_pin.cli import main


@pytest.mark.slow
@pytest.mark.parametrize("args", [
    ["ur5"], ["ur10"], ["kinova"], ["so100", "--fixed-base"],
], ids=["ur5", "ur10", "kinova", "so100"])
def test_reproduce_fast_on_an_arm(tmp_path, capsys, args):
    out = tmp_path / "run"
    code = main(["reproduce", "--robot", *args, "--fast", "--out", str(out), "--no-progress"])
    assert code == 0, capsys.readouterr().err
    res = json.loads((out / "results.json").read_text())
    assert res["robot"] == args[0]
    design = res["design"]
    assert design["feasible"] and design["kp"] > 0 and design["ki_per_s"] > 0
    assert design["gamma_coupling"] < design["coupling_bound"]
    closed = res["closed_loop"]
    assert np.isfinite([closed["max_path_deviation_closed_m"],
                        closed["final_tracking_error_closed_m"]]).all()
    assert closed["max_path_deviation_closed_m"] < closed["max_path_deviation_open_m"]


def test_fixed_base_needs_a_robot(capsys):
    assert main(["reproduce", "--fixed-base", "--out", "unused"]) != 0
    assert "--fixed-base needs --robot NAME" in capsys.readouterr().err
