"""Tunable blocks: realisations against closed forms, derivatives, invalid input."""

from __future__ import annotations

import control
import numpy as np
import pytest

from overact_pin.exceptions import InvalidInput, OveractError
from overact_pin.structured.blocks import (
    PI,
    PID,
    ExpressionBlock,
    Gain,
    RealParameter,
    StateSpaceBlock,
    TransferFunctionBlock,
)

S = np.array([0.3j, 2.0j, 1.0 + 5.0j])


def response(block, x=None):
    return np.array([block.system(x)(s) for s in S])


def test_pi_pid_match_closed_forms():
    k = PI("K", "e", "u", kp=2.0, ki=3.0)
    np.testing.assert_allclose(response(k)[:, ...].ravel(), 2.0 + 3.0 / S, rtol=1e-12)
    p = PID("P", "e", "u", kp=1.5, ki=0.7, kd=0.2, tf=0.05)
    np.testing.assert_allclose(response(p).ravel(), 1.5 + 0.7 / S + 0.2 * S / (0.05 * S + 1),
                               rtol=1e-12)
    pt = PID("P", "e", "u", kp=1.5, ki=0.7, kd=0.2, tf=0.05, tune_filter=True)
    assert pt.param_names == ("P.kp", "P.ki", "P.kd", "P.tf")
    x = np.array([1.0, 2.0, 0.3, 0.1])
    np.testing.assert_allclose(response(pt, x).ravel(), 1.0 + 2.0 / S + 0.3 * S / (0.1 * S + 1),
                               rtol=1e-12)


def test_transfer_function_block_matches_tf():
    b = TransferFunctionBlock("F", "e", "u", order=3, n_zeros=2)
    x = np.array([6.0, 11.0, 6.0, 1.0, -2.0, 0.5])  # a0 a1 a2, b0 b1 b2
    ref = control.tf([0.5, -2.0, 1.0], [1.0, 6.0, 11.0, 6.0])
    np.testing.assert_allclose(response(b, x).ravel(), [ref(s) for s in S], rtol=1e-12)
    bp = TransferFunctionBlock("F", "e", "u", order=2)  # biproper
    xp = np.array([2.0, 3.0, 1.0, 4.0, 5.0])
    refp = control.tf([5.0, 4.0, 1.0], [1.0, 3.0, 2.0])
    np.testing.assert_allclose(response(bp, xp).ravel(), [refp(s) for s in S], rtol=1e-12)


def test_gain_structures():
    g = Gain("D", ["a", "b"], ["c", "d"], structure="diagonal")
    assert g.param_names == ("D[0,0]", "D[1,1]")
    np.testing.assert_array_equal(g.system([2.0, 3.0]).D, np.diag([2.0, 3.0]))
    f = Gain("D", ["a", "b"], ["c", "d"], initial=[[1.0, 0.5], [0.0, 1.0]],
             fixed=np.array([[True, False], [False, True]]))
    assert f.param_names == ("D[0,1]", "D[1,0]")
    np.testing.assert_array_equal(f.system([7.0, 8.0]).D, [[1.0, 7.0], [8.0, 1.0]])


def test_state_space_block_round_trip():
    sys = control.rss(3, 2, 2, strictly_proper=False)
    b = StateSpaceBlock("K", ["y1", "y2"], ["u1", "u2"], n_states=3, initial=sys)
    assert b.n_params == 9 + 6 + 6 + 4
    k = b.system()
    for s in S:
        np.testing.assert_allclose(k(s), sys(s), rtol=1e-10)


def test_expression_block_filter():
    a = RealParameter("a", 2.0, lower=0.1)
    f = ExpressionBlock("F", "u", "uf", [a], lambda a: ([a], [1.0, a]))
    np.testing.assert_allclose(response(f, [5.0]).ravel(), 5.0 / (S + 5.0), rtol=1e-12)


@pytest.mark.parametrize("block", [
    PI("K", "e", "u", kp=2.0, ki=3.0),
    PID("P", "e", "u", kp=1.5, ki=0.7, kd=0.2, tf=0.05, tune_filter=True),
    TransferFunctionBlock("F", "e", "u", order=2, n_zeros=1),
    Gain("D", ["a", "b"], ["c", "d"]),
    StateSpaceBlock("K", ["y1"], ["u1", "u2"], n_states=2, rng=3),
    ExpressionBlock("F", "u", "uf", [RealParameter("a", 2.0, lower=0.1)],
                    lambda a: ([a, a * a], [1.0, 3.0 * a])),
], ids=lambda b: type(b).__name__)
def test_jacobian_matches_finite_differences(block):
    rng = np.random.default_rng(1)
    x = block.initial + 0.1 * rng.standard_normal(block.n_params)
    jac = block.jacobian(x)
    h = 1e-6
    for k in range(block.n_params):
        xp, xm = x.copy(), x.copy()
        xp[k] += h
        xm[k] -= h
        for d, mp, mm in zip(jac, block.matrices(xp), block.matrices(xm), strict=True):
            np.testing.assert_allclose(d[k], (np.asarray(mp) - np.asarray(mm)) / (2 * h),
                                       atol=1e-6)


BAD = [
    (lambda: PI("K", "e", "u", kp=1.0, lower=(2.0, 0.0)), r"K.kp: initial value 1 is outside"),
    (lambda: PI("K", "e", "u", lower=(1.0, 0.0), upper=(0.5, 9.0)),
     r"K.kp: bounds \[1, 0.5\] are contradictory"),
    (lambda: PI("K", "e", "u", kp=np.nan), r"non-finite"),
    (lambda: PID("P", "e", "u", tf=0.0), r"tf = 0.0, expected a finite filter"),
    (lambda: Gain("D", ["a"], ["b"], fixed=np.array([[True]])), r"block 'D' has no tunable"),
    (lambda: Gain("D", ["a", "b"], ["c"], initial=[[1.0, 2.0, 3.0]]),
     r"D.initial has shape \(1, 3\), expected \(1, 2\)"),
    (lambda: ExpressionBlock("F", "u", "y", [], lambda: ([1], [1, 1])), r"no tunable parameter"),
    (lambda: TransferFunctionBlock("F", "e", "u", order=1, n_zeros=2), r"n_zeros = 2"),
    (lambda: TransferFunctionBlock("F", "e", "u", order=0), r"order = 0"),
    (lambda: StateSpaceBlock("K", ["a"], ["b"], n_states=0), r"n_states = 0"),
    (lambda: PI("", "e", "u"), r"block name = ''"),
    (lambda: PI("K", ["e", "f"], "u"), r"K.input has 2 names, expected 1"),
    (lambda: Gain("D", ["a", "a"], ["b"]), r"repeats a signal name"),
    (lambda: RealParameter("a", 1.0, lower=2.0, upper=1.0), r"contradictory"),
]


@pytest.mark.parametrize(("make", "match"), BAD)
def test_invalid_input(make, match):
    with pytest.raises(InvalidInput, match=match) as err:
        make()
    assert isinstance(err.value, OveractError) and isinstance(err.value, ValueError)


def test_bases_are_abstract():
    from overact_pin.structured.blocks import TunableBlock
    from overact_pin.structured.requirements import Requirement

    with pytest.raises(TypeError, match="abstract"):
        TunableBlock("K", ("e",), ("u",), ("K.k",), np.ones(1), np.zeros(1), np.full(1, 2.0), 0)
    with pytest.raises(TypeError, match="abstract"):
        Requirement()
