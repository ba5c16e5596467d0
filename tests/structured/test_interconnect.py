"""The named-signal LFT against python-control's own interconnect, and bad diagrams."""

from __future__ import annotations

import control
import numpy as np
import pytest

from overact_pin.exceptions import InvalidInput, OveractError, UnknownName
from overact_pin.structured.blocks import PI, Gain
from overact_pin.structured.interconnect import Interconnection
from overact_pin.structured.models import Delay, ModelSet

W = np.array([0.05, 0.7, 3.0, 40.0])


def mimo_plant(c=0.3):
    G = control.tf([[[1.0], [c]], [[c], [2.0]]], [[[1.0, 1.0], [1.0, 2.0]], [[1.0, 3.0],
                                                                            [1.0, 0.5]]])
    return control.ss(G, inputs=["u1", "u2"], outputs=["y1", "y2"], name="G")


def diagram():
    G = mimo_plant()
    err = control.ss([], np.zeros((0, 4)), np.zeros((2, 0)), [[1, 0, -1, 0], [0, 1, 0, -1]],
                     inputs=["r1", "r2", "y1", "y2"], outputs=["e1", "e2"], name="err")
    D = Gain("D", ["v1", "v2"], ["u1", "u2"], initial=[[1.0, 0.2], [-0.1, 1.0]])
    K1, K2 = PI("K1", "e1", "v1", kp=1.0, ki=0.5), PI("K2", "e2", "v2", kp=0.8, ki=0.3)
    return G, err, D, K1, K2


def test_closed_loop_matches_control_interconnect():
    G, err, D, K1, K2 = diagram()
    net = Interconnection([G, err], [D, K1, K2], inputs=["r1", "r2"], points=["u1", "u2"])
    x = np.array([1.0, 0.2, -0.1, 1.0, 1.0, 0.5, 0.8, 0.3])
    rows = np.array([net.row("y1", "t"), net.row("y2", "t")])
    A, B, C, Dm = net.closed_loop(x, [net.w_index("r1", "t"), net.w_index("r2", "t")], rows)
    ours = control.ss(A[0], B[0], C[0], Dm[0])
    ref = control.interconnect([G, err, D.system(x[:4]), K1.system(x[4:6]), K2.system(x[6:])],
                               inplist=["r1", "r2"], outlist=["y1", "y2"])
    for w in W:
        np.testing.assert_allclose(ours(1j * w), ref(1j * w), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(A[0])),
                               np.sort_complex(ref.poles()), rtol=1e-8)
    # the frequency form of the LFT agrees with its state space
    Qw, Qu, Ew, Eu = net.frequency(np.zeros(W.size, dtype=np.intp), W)
    K = net.k_frequency(x, W)
    T = Qw + Qu @ K @ np.linalg.solve(np.eye(Eu.shape[-1]) - Eu @ K, Ew)
    for k, w in enumerate(W):
        np.testing.assert_allclose((rows @ T[k])[:, :2], ref(1j * w), rtol=1e-10, atol=1e-12)


def test_sensitivity_at_a_point_is_the_loop_sensitivity():
    G = control.tf([10.0], [1.0, 10.0, 0.0], inputs="u", outputs="y")
    net = Interconnection([G, control.summing_junction(["r", "-y"], "e")], [PI("K", "e", "u")],
                          inputs=["r"], points=["u"])
    x = np.array([3.0, 2.0])
    pp, mp, col = net.point_rows("u", "t")
    S = control.ss(*(m[0] for m in net.closed_loop(x, [col], pp[None])))
    T = control.ss(*(m[0] for m in net.closed_loop(x, [col], mp[None])))
    L = control.tf([3.0, 2.0], [1.0, 0.0]) * G
    for w in W:
        s = 1j * w
        assert complex(S(s)) == pytest.approx(1.0 / (1.0 + complex(L(s))), rel=1e-10)
        assert complex(T(s)) == pytest.approx(complex(L(s)) / (1.0 + complex(L(s))), rel=1e-10)


def test_delay_is_exact_on_the_frequency_axis():
    G = control.tf([1.0], [1.0, 1.0], inputs="ud", outputs="y")
    net = Interconnection([G, Delay(0.2, "u", "ud"), control.summing_junction(["r", "-y"], "e")],
                          [PI("K", "e", "u")], inputs=["r"])
    x = np.array([1.0, 0.5])
    Qw, Qu, Ew, Eu = net.frequency(np.zeros(W.size, dtype=np.intp), W)
    K = net.k_frequency(x, W)
    T = (net.row("y", "t") @ (Qw + Qu @ K @ np.linalg.solve(np.eye(1) - Eu @ K, Ew)))[:, 0]
    L = (1.0 + 0.5 / (1j * W)) * np.exp(-0.2j * W) / (1j * W + 1.0)
    np.testing.assert_allclose(T, L / (1 + L), rtol=1e-12)


def test_model_sets_stack():
    plants = ModelSet([control.tf([k], [1.0, 1.0], inputs="u", outputs="y") for k in (1.0, 2.0,
                                                                                      4.0)])
    net = Interconnection([plants, control.summing_junction(["r", "-y"], "e")],
                          [PI("K", "e", "u")], inputs=["r"])
    assert net.n_models == 3
    A = net.closed_loop(np.array([1.0, 1.0]))[0]
    for j, k in enumerate((1.0, 2.0, 4.0)):
        ref = control.feedback(control.tf([k], [1.0, 1.0]) * control.tf([1.0, 1.0], [1.0, 0.0]))
        np.testing.assert_allclose(np.sort(np.linalg.eigvals(A[j]).real),
                                   np.sort(ref.poles().real), rtol=1e-9)


def _g(inputs="u", outputs="y"):
    return control.tf([1.0], [1.0, 1.0], inputs=inputs, outputs=outputs)


BAD = [
    (lambda: Interconnection([_g()], [PI("K", "e", "u")]), UnknownName,
     r"input of 'K': unknown signal 'e'"),
    (lambda: Interconnection([_g()], [PI("K", "yy", "u")]), UnknownName, r"did you mean 'y'"),
    (lambda: Interconnection([_g(), _g("r", "y")], [PI("K", "y", "u")], inputs=["r"]),
     InvalidInput, r"signal 'y' is an output of both"),
    (lambda: Interconnection([_g()], [PI("K", "y", "u")], points=["q"]), UnknownName,
     r"points: unknown signal 'q'"),
    (lambda: Interconnection([_g()], []), InvalidInput, r"no tunable block"),
    (lambda: Interconnection([_g(), "plant"], [PI("K", "y", "u")]), InvalidInput,
     r"systems\[1\] = 'plant' is not a python-control LTI"),
    (lambda: Interconnection([control.tf([np.nan], [1.0, 1.0], inputs="u", outputs="y")],
                             [PI("K", "y", "u")]), InvalidInput, r"non-finite"),
    (lambda: Interconnection([ModelSet([_g(), _g()]), ModelSet([_g("y", "z")] * 3)],
                             [PI("K", "z", "u")]), InvalidInput, r"dimension mismatch"),
    (lambda: ModelSet([_g(), control.tf([1.0], [1.0, 1.0, 1.0], inputs="u", outputs="y")]),
     InvalidInput, r"plant\[1\] has 2 states, expected 1"),
    (lambda: ModelSet([_g(), _g("v", "y")]), InvalidInput, r"plant\[1\] has signals"),
    (lambda: Interconnection([_g()], [PI("K", "y", "u"), PI("K", "y", "v")]), InvalidInput,
     r"repeat a name"),
    (lambda: Interconnection([control.tf([1.0, 0.0, 0.0], [1.0, 1.0], inputs="u",
                                         outputs="y")], [PI("K", "y", "u")]), InvalidInput,
     r"improper"),
]


@pytest.mark.parametrize(("make", "error", "match"), BAD)
def test_invalid_diagrams(make, error, match):
    with pytest.raises(error, match=match) as err:
        make()
    assert isinstance(err.value, OveractError)
