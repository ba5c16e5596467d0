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


def test_vectorised_batch_equals_the_pinocchio_hessian_path(panda_model, random_configurations):
    """The batch (ancestor formula, vectorised) against the single pass (Pinocchio's Hessian)."""
    from overact_pin.outputs import Output

    model = cmg.build_model()
    cases = [(cmg.momentum_output(model), model,
              np.stack([cmg.configuration(model, d, r) for d, r in
                        np.random.default_rng(2).uniform(-3, 3, (50, 2, 4))]))]
    out = WeightedFrameAxes(panda_model, ["panda_link3", "panda_link5", "panda_hand_tcp"],
                            [(1, 0, 0), (0.3, -0.4, 0.5), (0, 0, 2)], [0.7, -1.3, 2.0])
    cases.append((out, panda_model, random_configurations(panda_model,
                                                          np.random.default_rng(3), 20)))
    for out, model, Q in cases:
        assert out._one_dof
        fast = out.kinematics_batch(model.createData(), Q)
        generic = Output.kinematics_batch(out, model.createData(), Q)
        for a, b in zip(fast, generic, strict=True):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-14)
        y, J, H = out.kinematics(model.createData(), Q[3])
        np.testing.assert_allclose(fast[2][3], H, atol=1e-14)


def _ball_model():
    """A revolute joint then a spherical joint, frame "tip" on the ball (not URDF-expressible)."""
    import pinocchio as pin

    model = pin.Model()
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "yaw")
    model.appendBodyToJoint(j1, pin.Inertia.FromBox(1.0, 0.1, 0.1, 0.1), pin.SE3.Identity())
    j2 = model.addJoint(j1, pin.JointModelSpherical(), pin.SE3(np.eye(3), np.array([0.3, 0, 0])),
                        "ball")
    model.appendBodyToJoint(j2, pin.Inertia.FromBox(1.0, 0.1, 0.1, 0.1), pin.SE3.Identity())
    placement = pin.SE3(pin.exp3(np.array([0.2, 0.1, 0.0])), np.array([0.2, 0.1, 0.05]))
    model.addFrame(pin.Frame("tip", j2, 0, placement, pin.FrameType.OP_FRAME))
    return model


def test_multi_dof_joint_uses_the_generic_path(fd_check):
    """Spherical joint: exact tangent-space derivatives of J, H not symmetric (documented)."""
    model = _ball_model()
    out = WeightedFrameAxes(model, ["tip"], [(0, 1, 0)], [2.0])
    assert not out._one_dof
    rng = np.random.default_rng(4)
    quats = rng.normal(size=(3, 4))
    qs = [np.concatenate([[rng.uniform(-3, 3)], qu / np.linalg.norm(qu)]) for qu in quats]
    wj, wh, ws = fd_check(out, model, qs)
    assert wj < 1e-7 and wh < 1e-7
    assert ws > 0.1  # the tangent directions of SO(3) do not commute
    Y, J, H = out.kinematics_batch(model.createData(), np.stack(qs))
    np.testing.assert_array_equal(H[1], out.kinematics(model.createData(), qs[1])[2])


def _gimbals_model(unit: bool = True):
    """Three frames on two world-parented joints: an unaligned revolute joint carrying two of
    them, and a continuous (cos, sin) joint; rotated placements everywhere."""
    import pinocchio as pin

    model = pin.Model()
    rot = pin.exp3
    axis = np.array([0.3, -0.5, 0.8])  # norm 0.99
    j1 = model.addJoint(0, pin.JointModelRevoluteUnaligned(axis / np.linalg.norm(axis) if unit
                                                           else axis),
                        pin.SE3(rot(np.array([0.4, -0.2, 0.9])), np.array([0.1, 0.2, 0.3])), "a")
    j2 = model.addJoint(0, pin.JointModelRUBY(),
                        pin.SE3(rot(np.array([-0.7, 0.3, 0.1])), np.zeros(3)), "b")
    for j in (j1, j2):
        model.appendBodyToJoint(j, pin.Inertia.FromBox(1.0, 0.1, 0.1, 0.1), pin.SE3.Identity())
    for name, j, w in (("f1", j1, (0.2, 0.5, -0.3)), ("f2", j1, (1.1, 0.0, 0.4)),
                       ("f3", j2, (-0.6, 0.2, 0.7))):
        model.addFrame(pin.Frame(name, j, 0, pin.SE3(rot(np.array(w)), np.zeros(3)),
                                 pin.FrameType.OP_FRAME))
    return model


def test_single_joint_frames_use_the_rodrigues_plan():
    """Frames each on one world-parented joint (a gimbal cluster): the constant-matrix batch
    against Pinocchio's per-row kinematic Hessian, frames sharing a joint and a continuous
    joint included."""
    from overact_pin.outputs import Output

    model = _gimbals_model()
    out = WeightedFrameAxes(model, ["f1", "f2", "f3"], [(1, 0, 0), (0.3, -0.4, 0.5), (0, 0, 2)],
                            [0.7, -1.3, 2.0])
    assert out._single is not None
    skewed = _gimbals_model(unit=False)  # a non-unit axis turns by θ‖a‖: the generic path
    assert WeightedFrameAxes(skewed, ["f1"], [(1, 0, 0)], [1.0])._single is None
    rng = np.random.default_rng(5)
    a, b = rng.uniform(-3.5, 3.5, 30), rng.uniform(-3.5, 3.5, 30)
    Q = np.column_stack([a, np.cos(b), np.sin(b)])
    fast = out.kinematics_batch(model.createData(), Q)
    generic = Output.kinematics_batch(out, model.createData(), Q)
    for x, y in zip(fast, generic, strict=True):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-14)
        assert x.flags.c_contiguous


def test_locked_cluster_batch_against_the_closed_form():
    """Robot.cmg_pyramid's batch (the Rodrigues plan) at 10⁴ gimbal angles: h, J, H to 1e-12;
    the full model (rotors free: two joints per rotor frame) keeps the rotation pass."""
    from overact_pin import Robot

    robot = Robot.cmg_pyramid()
    Q = np.random.default_rng(6).uniform(-2 * np.pi, 2 * np.pi, (10_000, 4))
    Y, J, H = robot.kinematics_batch(Q)
    np.testing.assert_allclose(Y, cmg.momentum(Q), rtol=0, atol=1e-12)
    np.testing.assert_allclose(J, cmg.momentum_jacobian(Q), rtol=0, atol=1e-12)
    np.testing.assert_allclose(H, cmg.momentum_hessian(Q), rtol=0, atol=1e-12)
    locked = cmg.lock_rotors(cmg.build_model())
    assert cmg.momentum_output(locked, h0=1.0)._single is not None
    assert cmg.momentum_output(cmg.build_model())._single is None
