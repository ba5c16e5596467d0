"""MIMO: the coupled 2x2 model of spec §5 with a decoupling gain and two PIs (slow)."""

from __future__ import annotations

import control
import numpy as np
import pytest
from _bisection import bisection_norm

from overact_pin.structured import PI, Gain, Margins, ModelSet, Sensitivity, tune_structured

T1 = T2 = 10.0
C_MAX = 0.6


def coupled(c, t1=T1, t2=T2):
    """Position plant of spec §5: v' = C_c (t1 u - t2 v), y' = v, C_c = [[1, c], [c, 1]]."""
    Cc = np.array([[1.0, c], [c, 1.0]])
    A = np.block([[-t2 * Cc, np.zeros((2, 2))], [np.eye(2), np.zeros((2, 2))]])
    B = np.vstack([t1 * Cc, np.zeros((2, 2))])
    C = np.hstack([np.zeros((2, 2)), np.eye(2)])
    return control.ss(A, B, C, np.zeros((2, 2)), inputs=["u1", "u2"], outputs=["y1", "y2"])


def err():
    return control.ss([], np.zeros((0, 4)), np.zeros((2, 0)), [[1, 0, -1, 0], [0, 1, 0, -1]],
                      inputs=["r1", "r2", "y1", "y2"], outputs=["e1", "e2"])


@pytest.fixture(scope="module")
def design():
    s = control.tf("s")
    plants = ModelSet.grid(coupled, {"c": (-C_MAX, C_MAX)}, points=3, certify_points=7)
    blocks = [Gain("D", ["v1", "v2"], ["u1", "u2"]), PI("K1", "e1", "v1"),
              PI("K2", "e2", "v2")]
    reqs = [Sensitivity(("y1", "y2"), max_gain=s**2 / (s**2 + 4.2 * s + 9)),
            Margins("u1", gain_margin=6.0, phase_margin=45.0, hard=True),
            Margins("u2", gain_margin=6.0, phase_margin=45.0, hard=True)]
    return tune_structured([plants, err(), *blocks], reqs, inputs=["r1", "r2"],
                           points=["y1", "y2", "u1", "u2"], n_starts=3, rng=0)


def sensitivity_at_input(res, c, k):
    """S at plant input u_k (other loop closed), built with python-control only."""
    K = [res.blocks["D"], res.blocks["K1"], res.blocks["K2"]]
    inj = control.summing_junction([f"u{k}c", f"d{k}"], f"u{k}")
    D = K[0].copy()
    D.output_labels = ["u1c" if k == 1 else "u1", "u2c" if k == 2 else "u2"]
    sysl = control.interconnect([coupled(c), err(), D, K[1], K[2], inj],
                                inplist=[f"d{k}", "r1", "r2"], outlist=[f"u{k}"])
    return sysl[0, 0]


@pytest.mark.slow
def test_mimo_design_is_feasible_on_a_denser_grid(design):
    assert design.feasible
    assert design.values.shape == (3, 7)  # certified on 7 models, optimised on 3
    assert np.all(design.values[1:] <= 1.0)
    alpha0 = Margins("u1", gain_margin=6.0, phase_margin=45.0).alpha
    for c in np.linspace(-C_MAX, C_MAX, 13):  # denser still, built independently
        for k in (1, 2):
            S = control.ss(sensitivity_at_input(design, c, k))
            assert np.linalg.eigvals(S.A).real.max() < 0
            dm = 1.0 / bisection_norm(S.A, S.B, S.C, S.D - 0.5)
            assert dm >= alpha0 * (1 - 1e-6), (c, k)
            w = np.logspace(-3, 3, 2000)
            L = 1 / control.tf(S) - 1  # S = 1 / (1 + L), loop broken at u_k
            dm_ctrl, _, _ = control.disk_margins(L, w)
            assert dm_ctrl == pytest.approx(dm, rel=1e-2)
