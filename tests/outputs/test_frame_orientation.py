"""Orientation error log3(R_refᵀ R) and the 6-D pose: exact J and H against finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from overact_pin.exceptions import InvalidInput
from overact_pin.outputs import FrameOrientation, FramePose
from overact_pin.outputs.frame_orientation import SERIES_BELOW, jl_inverse, log3_coefficients


def test_log3_coefficients_series_meets_the_closed_form():
    below = log3_coefficients(np.nextafter(SERIES_BELOW, 0))
    above = log3_coefficients(SERIES_BELOW)
    # the closed form of g = c'/θ cancels to ~2 ε/θ⁵ (~1e-12 absolute at θ = 0.1 for g = 2.8e-3)
    np.testing.assert_allclose(below, above, rtol=1e-9)
    c, g = log3_coefficients(1.0)
    assert c == pytest.approx(1 - (1 + np.cos(1.0)) / (2 * np.sin(1.0)), rel=1e-15)
    eps = 1e-6
    dc = (log3_coefficients(1.0 + eps)[0] - log3_coefficients(1.0 - eps)[0]) / (2 * eps)
    assert g == pytest.approx(dc, rel=1e-6)  # FD of c: ~1e-16 / eps round-off


def test_jl_inverse_is_pinocchio_jlog3_transposed():
    rng = np.random.default_rng(0)
    for theta in (0.0, 1e-3, 0.05, 0.5, 2.0, 3.0):
        axis = rng.normal(size=3)
        e = theta * axis / np.linalg.norm(axis)
        # Pinocchio's small-angle branch is a lower-order expansion (3e-11 off at θ = 1e-3)
        np.testing.assert_allclose(jl_inverse(e), np.asarray(pin.Jlog3(pin.exp3(e))).T,
                                   atol=1e-10)


@pytest.mark.parametrize("Output", [FrameOrientation, FramePose])
def test_panda_against_finite_differences(panda_model, Output, fd_check, random_configurations):
    rng = np.random.default_rng(1)
    for ref in (None, pin.exp3(rng.normal(size=3))):
        out = Output(panda_model, "panda_hand_tcp", ref)
        qs = random_configurations(panda_model, rng, 4)
        wj, wh, ws = fd_check(out, panda_model, qs)
        assert wj < 1e-7 and wh < 1e-7 and ws < 1e-12, (wj, wh, ws)


def test_small_error_uses_the_series_and_stays_exact(panda_model, fd_check, random_configurations):
    """Reference = the frame's rotation at q0 (θ = 0 there, θ < 0.1 around it)."""
    data = panda_model.createData()
    q0 = random_configurations(panda_model, np.random.default_rng(2), 1)[0]
    pin.framesForwardKinematics(panda_model, data, q0)
    ref = data.oMf[panda_model.getFrameId("panda_hand_tcp")].rotation.copy()
    out = FrameOrientation(panda_model, "panda_hand_tcp", ref)
    np.testing.assert_allclose(out.value(data, q0), 0.0, atol=1e-12)
    qs = [q0, q0 + 1e-3, q0 + 0.02]
    wj, wh, _ = fd_check(out, panda_model, qs)
    assert wj < 1e-7 and wh < 1e-7


def test_pose_values_and_rank(panda_model, random_configurations):
    data = panda_model.createData()
    q = random_configurations(panda_model, np.random.default_rng(3), 1)[0]
    ref = pin.exp3(np.array([0.1, -0.2, 0.3]))
    y, J, H = FramePose(panda_model, "panda_hand_tcp", ref).kinematics(data, q)
    M = data.oMf[panda_model.getFrameId("panda_hand_tcp")]
    np.testing.assert_allclose(y[:3], M.translation, atol=1e-15)
    np.testing.assert_allclose(y[3:], pin.log3(ref.T @ M.rotation), atol=1e-15)
    arm = J[:, :7]  # the 7 arm joints (the fingers do not move the TCP frame's pose)
    assert np.linalg.matrix_rank(arm) == 6  # allocatable: m = 6 ≤ n = 7
    assert (J.shape, H.shape) == ((6, 9), (6, 9, 9))


@pytest.mark.parametrize(
    "ref", [np.eye(2), 2 * np.eye(3), np.diag([1.0, 1.0, -1.0]), np.full((3, 3), np.nan)])
def test_bad_reference(panda_model, ref):
    with pytest.raises(InvalidInput, match="reference"):
        FrameOrientation(panda_model, "panda_hand_tcp", ref)
