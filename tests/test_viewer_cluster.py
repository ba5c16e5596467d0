"""The CMG cluster in the viewer (no browser): the scene's geometry, the animated gimbals and
bus, and the momentum arrow, read back from the Meshcat server and checked against the
cluster's closed forms (tests/test_viewer_browser.py renders it in Chromium)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

from meshcat_scene import scene, tracks
from overact_pin import Robot
from overact_pin.cli import main
from overact_pin.exceptions import InvalidInput
from overact_pin.spacecraft import PseudoInverse, Slew, build_spacecraft, simulate_slew
from overact_pin.systems import cmg
from overact_pin.viewer import ClusterPlayback, find_results, show, show_cluster
from overact_pin.viewer.cluster import ARROW, ARROW_SCALE, CLUSTER, HEAD_LENGTH, arrow_poses


def rotate(quat_xyzw: np.ndarray, v: np.ndarray) -> np.ndarray:
    x, y, z, w = (float(c) for c in quat_xyzw)
    return pin.Quaternion(w, x, y, z).toRotationMatrix() @ v


@pytest.fixture(scope="module")
def slew():
    """A short slew about z from a generic gimbal configuration (the bus turns, h ≠ 0)."""
    return simulate_slew(build_spacecraft(), PseudoInverse(), Slew((0.3, 0.2, 1.0), 0.3,
                         delta0=(0.4, -0.2, 0.3, 0.1)), duration=0.5)


def test_playback_of_a_slew_puts_the_rotor_momentum_in_the_world_axes(slew):
    pb = ClusterPlayback.from_result(slew)
    assert pb.source == "slew" and pb.t.shape == (51,) and pb.dt == pytest.approx(0.01)
    h_body = cmg.momentum(slew.delta)
    for k in (0, 25, 50):
        np.testing.assert_allclose(pb.momentum[k], rotate(slew.attitude[k], h_body[k]),
                                   atol=1e-12)
    assert not np.allclose(slew.attitude[-1], slew.attitude[0])  # the bus turned


def test_playback_of_gimbal_trajectories_holds_the_bus():
    from overact_pin.maneuvers import ManeuverSuite
    from overact_pin.open_loop import evaluate_open_loop

    robot = Robot.cmg_pyramid()
    res = evaluate_open_loop(robot, "pinv", ManeuverSuite(q0=np.zeros(4), n_directions=3))
    pb = ClusterPlayback.from_result(res, 1)
    count = int(res.n_steps[1]) + 1
    np.testing.assert_allclose(pb.delta, res.q[1, :count])
    np.testing.assert_array_equal(pb.attitude, np.tile([0.0, 0.0, 0.0, 1.0], (count, 1)))
    np.testing.assert_allclose(pb.momentum, cmg.momentum(res.q[1, :count]), atol=1e-12)


@pytest.mark.parametrize("h", [(0.3, -0.5, 0.8), (0.0, -2.0, 0.0), (0.0, 0.0, 0.0),
                               (0.0, 0.05, 0.0)])
def test_arrow_points_along_h_with_its_length(h):
    h = np.array(h)
    shaft_pos, scale, head_pos, head_scale, quat = arrow_poses(h[None])
    length = ARROW_SCALE * np.linalg.norm(h)
    if length == 0.0:
        assert head_scale[0, 0] <= 1e-6 and scale[0, 1] <= 1e-6  # nothing drawn
        return
    u = h / np.linalg.norm(h)
    np.testing.assert_allclose(rotate(quat[0], np.array([0.0, 1.0, 0.0])), u, atol=1e-12)
    head = min(1.0, length / HEAD_LENGTH)
    tip = head_pos[0] + 0.5 * HEAD_LENGTH * head * u   # the head's far end
    if length > HEAD_LENGTH:
        np.testing.assert_allclose(tip, length * u, atol=1e-12)
        np.testing.assert_allclose(shaft_pos[0] * 2, (length - HEAD_LENGTH) * u, atol=1e-12)


def test_show_a_slew_animates_gimbals_bus_and_arrow(slew, server):
    with show_cluster(slew, zmq_url=server.zmq_url) as handle:
        cmds = scene(handle)
        objs = {c["path"] for c in cmds if c["type"] == "set_object"}
        anim = tracks(cmds)
    root = f"/meshcat/{CLUSTER}/visuals"
    for i in range(1, 5):
        assert any(p.startswith(f"{root}/rotor{i}_link") for p in objs)
        assert any(p.startswith(f"{root}/gimbal{i}_link") for p in objs)
    assert f"/meshcat/{ARROW}/shaft" in objs and f"/meshcat/{ARROW}/head" in objs
    # each rotor disc's axis (its cylinder's z) is the spin axis R_bus s_i(δ_i) (closed form)
    g, s0 = cmg.gimbal_axes(), cmg.spin_axes_at_zero()
    for i in range(4):
        path = next(p for p in anim if p.startswith(f"{root}/rotor{i + 1}_link"))
        times, quats = anim[path]["quaternion"]
        assert len(times) == len(slew.t)
        for k in (0, 30, 50):
            d = slew.delta[k, i]
            spin = s0[i] * np.cos(d) + np.cross(g[i], s0[i]) * np.sin(d)
            axis = rotate(quats[k], np.array([0.0, 0.0, 1.0]))
            world = rotate(slew.attitude[k], spin)
            assert abs(axis @ world) == pytest.approx(1.0, abs=1e-5)
    # the arrow's head: at the tip of ARROW_SCALE h in the world axes
    _, head = anim[f"/meshcat/{ARROW}/head"]["position"]
    h_world = ClusterPlayback.from_result(slew).momentum
    tip_len = ARROW_SCALE * np.linalg.norm(h_world, axis=1) - 0.5 * HEAD_LENGTH
    np.testing.assert_allclose(head, tip_len[:, None] * h_world
                               / np.linalg.norm(h_world, axis=1, keepdims=True), atol=1e-5)


def test_show_dispatches_slews_and_cluster_results(slew, server):
    with show(None, slew, zmq_url=server.zmq_url) as handle:  # type: ignore[arg-type]
        assert handle.cluster_playback is not None and handle.robot is None
        assert "CMG cluster (slew)" in repr(handle)
        handle.play()
        with pytest.raises(InvalidInput, match="shows the CMG cluster"):
            handle.display(np.zeros(4))
        run = SimpleNamespace(t=np.arange(5) * 0.01, q=np.outer(np.arange(5), [0.1, 0, 0, 0]))
        show(Robot.cmg_pyramid(), run, viewer=handle)
        assert handle.cluster_playback.source == "gimbal angles"
        handle.load(Robot.planar_3r(), SimpleNamespace(t=np.arange(3) * 0.01,
                                                       q=np.zeros((3, 3))))
        assert handle.cluster_playback is None and handle.robot is not None


@pytest.mark.parametrize("result, direction, match", [
    ("slew", 0, "no direction axis"),
    (SimpleNamespace(t=np.arange(3.0), q=np.zeros((3, 3))), None, r"expected \(3, 4\)"),
    (SimpleNamespace(t=np.arange(3.0), attitude=np.zeros((2, 4)), delta=np.zeros((3, 4))),
     None, r"expected \(3, 4\) each"),
])
def test_cluster_playback_bad_input(slew, result, direction, match):
    with pytest.raises(InvalidInput, match=match):
        ClusterPlayback.from_result(slew if result == "slew" else result, direction)


def test_cli_view_plays_a_saved_slew(slew, tmp_path, capsys):
    slew.save(tmp_path / "singular_slew_ekf")
    assert list(find_results(tmp_path)) == ["singular_slew_ekf"]
    code = main(["view", str(tmp_path), "--result", "singular_slew_ekf", "--no-open",
                 "--no-wait"])
    assert code == 0
    assert "viewer (singular_slew_ekf): http://127.0.0.1:" in capsys.readouterr().out
