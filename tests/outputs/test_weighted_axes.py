"""WeightedFrameAxes h(q) = Σ w_i R_i a_i: against finite differences and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from overact_pin.exceptions import InvalidInput, UnknownName
from overact_pin.outputs import WeightedFrameAxes
from overact_pin.systems import cmg


def test_panda_weighted_axes_against_finite_differences(
    panda_model, fd_check, random_configurations
):
    """Frames on one chain (ancestor/descendant pairs), arbitrary axes and weights."""
    frames = ["panda_link3", "panda_link5", "panda_hand_tcp"]
    axes = [(1.0, 0.0, 0.0), (0.3, -0.4, 0.5), (0.0, 0.0, 2.0)]
    out = WeightedFrameAxes(panda_model, frames, axes, [0.7, -1.3, 2.0])
    qs = random_configurations(panda_model, np.random.default_rng(0), 4)
    wj, wh, ws = fd_check(out, panda_model, qs)
    assert wj < 1e-7 and wh < 1e-7 and ws < 1e-12
    data = panda_model.createData()
    y = out.value(data, qs[0])
    R = [data.oMf[panda_model.getFrameId(f)].rotation for f in frames]
    np.testing.assert_allclose(y, sum(w * r @ np.array(a) for w, r, a in
                                      zip([0.7, -1.3, 2.0], R, axes, strict=True)), atol=1e-15)


def test_cmg_momentum_with_rotor_angles(fd_check):
    model = cmg.build_model()
    out = cmg.momentum_output(model)
    rng = np.random.default_rng(1)
    qs = [cmg.configuration(model, rng.uniform(-3, 3, 4), rng.uniform(-3, 3, 4))
          for _ in range(5)]
    wj, wh, ws = fd_check(out, model, qs)
    assert wj < 1e-7 and wh < 1e-7 and ws < 1e-12


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"weights": [1.0] * 3}, InvalidInput, r"weights has shape \(3,\), expected \(4,\)"),
        ({"axes": [(0, 1, 0)] * 3}, InvalidInput, r"axes has shape \(3, 3\)"),
        ({"axes": [(0, 1, 0)] * 3 + [(0, 0, 0)]}, InvalidInput, "zero axis"),
        ({"weights": [1.0, 1.0, np.inf, 1.0]}, InvalidInput, "non-finite"),
        ({"frames": ["rotor1_link", "rotor2_link", "rotor3_link", "rotor9"]}, UnknownName,
         "rotor9.*rotor1_link"),
        ({"frames": []}, InvalidInput, "non-empty"),
        ({"frames": "rotor1_link"}, InvalidInput, "non-empty sequence"),
    ],
)
def test_bad_input(kwargs, error, match):
    model = cmg.build_model()
    args = {"frames": list(cmg.ROTOR_FRAMES), "axes": [(0, 1, 0)] * 4, "weights": [1.0] * 4}
    args.update(kwargs)
    with pytest.raises(error, match=match):
        WeightedFrameAxes(model, args["frames"], args["axes"], args["weights"])
