"""The kinematic-model simulation q_{k+1} = q_k + Ts q̇_d (spec §1)."""

from __future__ import annotations

import numpy as np
import pytest

from overact_pin.allocators import make_allocator
from overact_pin.exceptions import CheckpointError, InvalidInput, UnknownName
from overact_pin.kinematic import KinematicResult, simulate_kinematic


def test_shapes_and_the_update_law(planar, q0):
    alloc = make_allocator("dls", planar)
    res = simulate_kinematic(planar, alloc, q0, ydot_d_fn=np.array([0.3, -0.1]), duration=0.5)
    K = 50
    assert res.t.shape == (K + 1,) and res.q.shape == (K + 1, 3) and res.y.shape == (K + 1, 2)
    assert res.qdot_d.shape == (K, 3) and res.ydot.shape == (K, 2)
    np.testing.assert_allclose(res.t[-1], 0.5)
    np.testing.assert_array_equal(res.q[0], q0)
    np.testing.assert_allclose(np.diff(res.q, axis=0), alloc.ts * res.qdot_d, atol=1e-15)
    np.testing.assert_allclose(res.y, [planar.output(q) for q in res.q], atol=1e-15)
    np.testing.assert_allclose(res.ydot, np.diff(res.y, axis=0) / alloc.ts)
    np.testing.assert_array_equal(res.ydot_d, np.tile([0.3, -0.1], (K, 1)))
    # the damped least squares tracks to its damping plus the second-order term
    assert np.abs(res.tracking_error).max() < 0.01
    assert res.allocator == "dls" and res.robot == "planar_3r" and res.monitor == {}


def test_callable_command_sees_time_and_output(planar, q0):
    seen = []

    def command(t, y):
        seen.append((t, y.copy()))
        return np.array([np.cos(t), 0.0]) - y  # a proportional pull to (cos t, 0)

    res = simulate_kinematic(planar, "pinv", q0, ydot_d_fn=command, duration=0.1)
    assert [t for t, _ in seen] == pytest.approx(list(res.t[:-1]))
    np.testing.assert_allclose(np.array([y for _, y in seen]), res.y[:-1])
    np.testing.assert_allclose(res.ydot_d[3], [np.cos(res.t[3]), 0.0] - res.y[3])


def test_ekf_escape_and_monitor(planar):
    """The spec §2 number from the simulation entry point, with the EKF's monitor."""
    res = simulate_kinematic(planar, "ekf", np.zeros(3), ydot_d_fn=np.array([-1.0, 0.0]),
                             duration=1.0)
    np.testing.assert_allclose(res.y[-1], [0.32, 0.01], atol=0.01)
    assert set(res.monitor) == {"p_eig_min", "p_eig_max", "finite", "kappa"}
    assert res.monitor["p_eig_min"].shape == (100,) and (res.monitor["p_eig_min"] > 0).all()


def test_save_load_roundtrip(tmp_path, planar, panda):
    for robot, q, u, name in ((planar, np.zeros(3), [-1.0, 0.0], "ekf"),
                              (panda, np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8]),
                               [0.1, 0.0, 0.05], "pinv")):
        res = simulate_kinematic(robot, name, q, ydot_d_fn=np.array(u), duration=0.3)
        path = res.save(tmp_path / f"run_{name}")
        assert path.name == f"run_{name}.json"
        back = KinematicResult.load(tmp_path / f"run_{name}")
        for field in ("t", "q", "y", "qdot_d", "ydot_d", "ydot"):
            np.testing.assert_array_equal(getattr(back, field), getattr(res, field))
        assert back.monitor.keys() == res.monitor.keys()
        for key in res.monitor:
            np.testing.assert_array_equal(back.monitor[key], res.monitor[key])
        assert (back.allocator, back.robot, back.ts, back.params) == (
            res.allocator, res.robot, res.ts, res.params)
    (tmp_path / "bad.json").write_text("{not json")
    (tmp_path / "bad.npz").write_bytes(b"")
    with pytest.raises(CheckpointError, match="corrupted"):
        KinematicResult.load(tmp_path / "bad")


def test_plot_planar_and_3d(planar, panda, q0):
    res = simulate_kinematic(planar, "pinv", q0, ydot_d_fn=np.array([0.2, 0.1]), duration=0.2)
    fig = res.plot()
    assert len(fig.axes) == 2
    assert fig.axes[0].get_xlabel() == "y₁ [m]"
    assert len(fig.axes[1].get_lines()) == 3  # one rate per joint
    res3 = simulate_kinematic(panda, "dls", np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8]),
                              ydot_d_fn=np.array([0.1, 0.0, 0.05]), duration=0.2)
    fig3 = res3.plot()
    assert fig3.axes[0].name == "3d" and len(fig3.axes[1].get_lines()) == 7


@pytest.mark.parametrize("kwargs, error, match", [
    ({"q0": np.zeros(2)}, InvalidInput, r"q0 has shape \(2,\), expected \(3,\)"),
    ({"duration": -1.0}, InvalidInput, r"duration = -1\.0, expected a finite value > 0"),
    ({"duration": 0.001}, InvalidInput, r"shorter than one sample"),
    ({"ydot_d_fn": np.zeros(3)}, InvalidInput, r"ydot_d_fn has shape \(3,\), expected \(2,\)"),
    ({"ydot_d_fn": lambda t, y: np.zeros(3)}, InvalidInput,
     r"ydot_d_fn\(t, y\) has shape \(3,\), expected \(2,\)"),
    ({"ydot_d_fn": lambda t, y: np.array([np.nan, 0.0])}, InvalidInput,
     r"ydot_d_fn\(t, y\) contains non-finite"),
    ({"allocator": "ekff"}, UnknownName, r"unknown allocator 'ekff'"),
    ({"allocator": 3}, InvalidInput, r"allocator = 3, expected an Allocator, an "
     r"allocator name .* got a int"),
])
def test_invalid_input(planar, q0, kwargs, error, match):
    args = {"robot": planar, "allocator": "pinv", "q0": q0, "ydot_d_fn": np.array([0.1, 0.0]),
            "duration": 0.1}
    args.update(kwargs)
    with pytest.raises(error, match=match):
        simulate_kinematic(**args)


def test_allocator_of_another_robot(planar, panda, q0):
    with pytest.raises(InvalidInput, match=r"allocator is built for a robot with n = 7, "
                       r"m = 3; robot 'planar_3r' has n = 3"):
        simulate_kinematic(planar, make_allocator("pinv", panda), q0, ydot_d_fn=np.zeros(2),
                           duration=0.1)
