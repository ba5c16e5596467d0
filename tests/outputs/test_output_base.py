"""The output interface: checks, single vs batched evaluation, Pinocchio's Hessian layout."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from overact_pin.exceptions import InvalidInput, UnknownName
from overact_pin.outputs import FramePosition, checked_kinematics
from overact_pin.outputs.base import frame_hessian, frame_jacobian


def test_frame_hessian_layout_against_finite_differences(panda_model, random_configurations):
    """H6[:, j, k] = ∂J6[:, j]/∂q_k (both halves) in Pinocchio 4's column-major tensor."""
    model = panda_model
    fid = model.getFrameId("panda_hand_tcp")
    data = model.createData()
    q = random_configurations(model, np.random.default_rng(0), 1)[0]
    pin.computeJointJacobians(model, data, q)
    pin.computeJointKinematicHessians(model, data)
    H6 = frame_hessian(model, data, fid)
    eps = 1e-6
    for k in range(model.nv):
        dq = np.zeros(model.nv)
        dq[k] = eps
        pin.computeJointJacobians(model, data, q + dq)
        Jp = frame_jacobian(model, data, fid).copy()
        pin.computeJointJacobians(model, data, q - dq)
        Jm = frame_jacobian(model, data, fid)
        np.testing.assert_allclose(H6[:, :, k], (Jp - Jm) / (2 * eps), atol=1e-8)


def test_batch_equals_single_row_for_row(panda_model, random_configurations):
    out = FramePosition(panda_model, "panda_hand_tcp")
    data = panda_model.createData()
    Q = random_configurations(panda_model, np.random.default_rng(1), 5)
    Y, J, H = out.kinematics_batch(data, Q)
    for b in range(5):
        y, j, h = out.kinematics(data, Q[b])
        assert np.array_equal(Y[b], y) and np.array_equal(J[b], j) and np.array_equal(H[b], h)
        assert np.array_equal(out.value(data, Q[b]), y)
        assert np.array_equal(out.jacobian(data, Q[b]), j)


def test_unknown_frame_lists_the_valid_ones(planar_model):
    with pytest.raises(UnknownName, match="frame 'nope' does not exist.*ee") as err:
        FramePosition(planar_model, "nope")
    assert "ee" in err.value.valid


def test_bad_model_data_and_q(planar_model, panda_model):
    with pytest.raises(InvalidInput, match="pinocchio.Model"):
        FramePosition("planar", "ee")  # type: ignore[arg-type]
    out = FramePosition(planar_model, "ee")
    with pytest.raises(InvalidInput, match="a Data of another model"):
        out.value(panda_model.createData(), np.zeros(3))
    with pytest.raises(InvalidInput, match="pinocchio.Data"):
        out.value(None, np.zeros(3))
    with pytest.raises(InvalidInput, match=r"q has shape \(4,\), expected \(3,\)"):
        out.kinematics(planar_model.createData(), np.zeros(4))
    with pytest.raises(InvalidInput, match="non-finite"):
        out.jacobian(planar_model.createData(), np.array([0.0, np.nan, 0.0]))
    with pytest.raises(InvalidInput, match=r"Q has shape \(2, 4\)"):
        out.kinematics_batch(planar_model.createData(), np.zeros((2, 4)))


class _WrongJacobian(FramePosition):
    def kinematics(self, data, q):
        y, J, H = super().kinematics(data, q)
        return y, J[:, :2], H


def test_checked_kinematics_names_the_wrong_shape(planar_model):
    data = planar_model.createData()
    y, J, H = checked_kinematics(FramePosition(planar_model, "ee"), data, np.zeros(3))
    assert (y.shape, J.shape, H.shape) == ((3,), (3, 3), (3, 3, 3))
    with pytest.raises(InvalidInput, match=r"Jacobian has shape \(3, 2\), expected \(3, 3\)"):
        checked_kinematics(_WrongJacobian(planar_model, "ee"), data, np.zeros(3))


def test_docstring_examples():
    import doctest

    from overact_pin import outputs
    from overact_pin.outputs import (
        base,
        batch_rotations,
        frame_orientation,
        frame_pose,
        frame_position,
        weighted_axes,
    )

    modules = (outputs, base, batch_rotations, frame_orientation, frame_pose, frame_position,
               weighted_axes)
    for module in modules:
        result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
        assert result.failed == 0 and result.attempted > 0, module.__name__
