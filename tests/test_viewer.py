"""Tests of overact_pin.viewer and ``overact-pin view`` without a browser.

The scene a Meshcat server holds is read back with ``static_html()`` (the drawing commands it
would replay to a browser) and decoded, so what is drawn and animated is checked against the
planar arm's closed forms (spec §0). The real-browser rendering test is
tests/test_viewer_browser.py.
"""

from __future__ import annotations

import dataclasses
import re
import socket
import urllib.error
import urllib.request
import warnings
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from meshcat_scene import objects, scene, tracks
from overact_pin import Robot
from overact_pin._io import save_dataclass
from overact_pin.cli import main
from overact_pin.exceptions import CheckpointError, InvalidInput, OutputError, UnknownName
from overact_pin.robot import shipped_urdf
from overact_pin.viewer import (
    REFERENCE_COLOR,
    TRACE_COLOR,
    MeshcatServer,
    MissingGeometryWarning,
    Playback,
    Viewer,
    find_results,
    load_result,
    load_run,
    show,
)

Q0 = np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3])  # spec §0
L = 0.4  # link length [m]
TS = 0.01


# ---------------------------------------------------------------------- helpers
def planar_points(q: np.ndarray) -> np.ndarray:
    """Joint origins and end effector (K, 4, 2) of the planar arm (spec §0 closed form)."""
    phi = np.cumsum(np.atleast_2d(q), axis=1)
    u = np.stack([np.cos(phi), np.sin(phi)], axis=2)  # (K, 3, 2)
    return np.concatenate([np.zeros((len(phi), 1, 2)), np.cumsum(L * u, axis=1)], axis=1)


@dataclasses.dataclass(frozen=True)
class Run:
    """A result of a kind the viewer does not know, with joint trajectories."""

    t: np.ndarray
    q: np.ndarray


def kinematic_result(robot: Robot, K: int = 40) -> Any:
    from overact_pin.kinematic import simulate_kinematic

    return simulate_kinematic(robot, "pinv", Q0, ydot_d_fn=np.array([0.8, 0.5]), duration=K * TS)


def open_loop_result(robot: Robot, n_directions: int = 4) -> Any:
    from overact_pin.maneuvers import ManeuverSuite
    from overact_pin.open_loop import evaluate_open_loop

    return evaluate_open_loop(robot, "pinv", ManeuverSuite(n_directions=n_directions))


def closed_loop_result(robot: Robot) -> Any:
    import control

    from overact_pin.allocators import make_allocator
    from overact_pin.closed_loop import simulate_closed_loop
    from overact_pin.references import Ramp

    pi = control.tf([6.56, 13.74], [1, 0])  # paper §5
    return simulate_closed_loop(robot, make_allocator("pinv", robot), pi,
                                Ramp.from_angle(0.3, slope=1.0), duration=0.2, dynamics="lag")


def line_points(obj: dict[str, Any]) -> tuple[np.ndarray, int]:
    geom = obj["geometries"][0]["data"]["attributes"]["position"]
    pts = np.frombuffer(geom["array"].data, np.float32).reshape(-1, 3)
    return pts, obj["materials"][0]["color"]


def unreachable(url: str) -> bool:
    try:
        urllib.request.urlopen(url, timeout=2).close()
    except (urllib.error.URLError, ConnectionError, OSError):
        return True
    return False


@pytest.fixture(scope="module")
def robot():
    return Robot.planar_3r()


# ---------------------------------------------------------------------- Playback
def test_playback_kinematic_run(robot):
    res = kinematic_result(robot)
    pb = Playback.from_result(robot, res)
    K = len(res.t)
    assert pb.segments == ((0, K),) and pb.manoeuvres == (0,)
    np.testing.assert_allclose(pb.q, res.q, rtol=0, atol=0)
    assert pb.dt == pytest.approx(TS, rel=1e-12)
    expected = planar_points(res.q)[:, -1]  # spec §0: h(q) = Σ l u_i
    np.testing.assert_allclose(pb.traces[0][:, :2], expected, atol=1e-12)
    np.testing.assert_array_equal(pb.traces[0][:, 2], 0.0)  # 2-D output: the plane z = 0
    assert pb.references == (None,)


def test_playback_trace_from_q_when_result_has_no_y(robot):
    t = np.arange(5) * TS
    q = Q0 + np.outer(t, [1.0, 2.0, -1.0])
    pb = Playback.from_result(robot, SimpleNamespace(t=t, q=q))
    np.testing.assert_allclose(pb.traces[0][:, :2], planar_points(q)[:, -1], atol=1e-12)


def test_playback_open_loop_all_directions_in_turn(robot):
    res = open_loop_result(robot, 4)
    pb = Playback.from_result(robot, res)
    counts = [int(k) + 1 for k in res.n_steps]  # samples 0 … n_steps[i] are valid
    assert pb.manoeuvres == (0, 1, 2, 3)
    assert [b - a for a, b in pb.segments] == counts
    assert pb.q.shape == (sum(counts), 3) and np.all(np.isfinite(pb.q))
    # one sample period between consecutive manoeuvres, uniform steps inside each
    np.testing.assert_allclose(np.diff(pb.t), TS, rtol=1e-9)
    assert pb.duration == pytest.approx((sum(counts) - 1) * TS, rel=1e-9)
    for k, (a, b) in enumerate(pb.segments):
        np.testing.assert_allclose(pb.q[a:b], res.q[k, : b - a], rtol=0, atol=0)
        ref = pb.references[k]
        d = res.directions[k]
        # the commanded straight line from y0 along d_k, as far as the manoeuvre went
        np.testing.assert_allclose(ref[0, :2], res.y[k, 0], atol=1e-12)
        step = ref[1, :2] - ref[0, :2]
        np.testing.assert_allclose(step / np.linalg.norm(step), d, atol=1e-12)
        along = (res.y[k, : b - a] - res.y[k, 0]) @ d
        assert np.linalg.norm(step) == pytest.approx(along.max(), rel=1e-9)


def test_playback_one_direction(robot):
    res = open_loop_result(robot, 4)
    pb = Playback.from_result(robot, res, direction=2)
    n = int(res.n_steps[2]) + 1
    assert pb.manoeuvres == (2,) and pb.segments == ((0, n),)
    np.testing.assert_allclose(pb.traces[0][:, :2], res.y[2, :n], atol=0)


def test_playback_closed_loop_reference_is_y_d(robot):
    res = closed_loop_result(robot)
    pb = Playback.from_result(robot, res)
    np.testing.assert_allclose(pb.references[0][:, :2], res.y_d, atol=0)
    np.testing.assert_allclose(pb.traces[0][:, :2], res.y, atol=0)
    np.testing.assert_array_equal(pb.references[0][:, 2], 0.0)


@pytest.mark.parametrize("output, rows", [("position", (0, 1, 2)), ([1], (1,)), ([2, 0], (2, 0))])
def test_playback_maps_output_rows_back_to_3d(output, rows):
    arm = Robot.from_urdf(shipped_urdf("planar_3r"), "ee", output=output)
    t = np.arange(6) * TS
    q = Q0 + np.outer(t, [1.0, -2.0, 0.5])
    y = arm.kinematics_batch(q)[0]
    pb = Playback.from_result(arm, SimpleNamespace(t=t, q=q, y=y, y_d=y + 0.1))
    expected = np.zeros((len(t), 3))
    expected[:, list(rows)] = y
    np.testing.assert_allclose(pb.traces[0], expected, atol=0)
    other = [r for r in range(3) if r not in rows]
    np.testing.assert_array_equal(pb.references[0][:, other], 0.0)


def _bad(**kw):
    t = np.arange(4) * TS
    base = {"t": t, "q": np.zeros((4, 3))}
    base.update(kw)
    return SimpleNamespace(**base)


@pytest.mark.parametrize("result, direction, match", [
    (SimpleNamespace(t=np.arange(3)), None, "has no joint trajectories"),
    (_bad(q=np.zeros((4, 2))), None, r"q has shape \(4, 2\), expected \(4, 3\)"),
    (_bad(t=np.arange(5) * TS), None, r"expected \(5, 3\)"),
    (_bad(q=np.zeros(4)), None, "q has shape"),
    (_bad(), 0, "no direction axis"),
    (_bad(q=np.zeros((2, 4, 3))), 2, r"direction = 2, expected an integer in \[0, 1\]"),
    (_bad(q=np.zeros((2, 4, 3))), -1, "direction = -1"),
    (_bad(q=np.zeros((2, 4, 3))), 0.5, "direction = 0.5"),
    (_bad(y=np.zeros((4, 3))), None, r"y has shape \(4, 3\), expected \(4, 2\)"),
    (_bad(y_d=np.zeros((3, 2))), None, r"y_d has shape"),
    (_bad(q=np.zeros((2, 4, 3)), directions=np.zeros((3, 2))), None, "directions has shape"),
    (_bad(q=np.full((4, 3), np.nan)), None, "no valid"),
    (_bad(t=np.array([0.0, 0.02, 0.01, 0.03])), None, "not strictly increasing"),
])
def test_playback_invalid_input(robot, result, direction, match):
    with pytest.raises(InvalidInput, match=match):
        Playback.from_result(robot, result, direction)


def test_playback_ignores_non_numeric_reference(robot):
    pb = Playback.from_result(robot, _bad(reference="Ramp(direction=(1, 0))"))
    assert pb.references == (None,)


# ---------------------------------------------------------------------- show
def test_show_kinematic_run_draws_and_animates_the_arm(robot, server):
    res = kinematic_result(robot)
    handle = show(robot, res, zmq_url=server.zmq_url)
    try:
        assert handle.url == server.web_url and handle.url.startswith("http://127.0.0.1:")
        cmds = scene(handle)
        objs = objects(cmds)
        visuals = {p.rsplit("/", 1)[-1] for p in objs if "/overact/robot/visuals/" in p}
        assert {"link1_0", "link2_0", "link3_0", "ee_0", "base_link_0"} <= visuals
        assert not any("/skeleton/" in p for p in objs)
        trace, colour = line_points(objs["/meshcat/overact/paths/trace/000"])
        assert colour == TRACE_COLOR
        np.testing.assert_allclose(trace[:, :2], planar_points(res.q)[:, -1], atol=1e-6)
        anim = tracks(cmds)
        K = len(res.t)
        for i in range(3):  # link i's box: centre at Σ_{j<i} l u_j + (l/2) u_i, yaw φ_i
            clip = anim[f"/meshcat/overact/robot/visuals/link{i + 1}_0"]
            assert clip["fps"] == pytest.approx(1 / TS)
            times, pos = clip["position"]
            np.testing.assert_allclose(times, np.arange(K), atol=1e-3)
            pts = planar_points(res.q)
            centre = 0.5 * (pts[:, i] + pts[:, i + 1])
            np.testing.assert_allclose(pos[:, :2], centre, atol=1e-6)
            np.testing.assert_allclose(pos[:, 2], 0.0, atol=1e-6)
            _, quat = clip["quaternion"]  # (x, y, z, w): rotation about z by φ_i
            phi = np.cumsum(res.q, axis=1)[:, i]
            np.testing.assert_allclose(np.abs(quat[:, :2]), 0.0, atol=1e-6)
            yaw = 2 * np.arctan2(quat[:, 2], quat[:, 3])
            np.testing.assert_allclose(np.angle(np.exp(1j * (yaw - phi))), 0.0, atol=1e-5)
    finally:
        handle.close()
    assert server.alive  # a handle on someone else's server leaves it running


def test_show_every_shipped_robot(robots, server):
    import pinocchio as pin

    from overact_pin.kinematic import simulate_kinematic
    from overact_pin.robot_spec import default_q0

    q0 = Q0 if robots.n == 3 else default_q0(robots)
    res = simulate_kinematic(robots, "pinv", q0, ydot_d_fn=np.full(robots.m, 0.2), duration=0.1)
    with warnings.catch_warnings():
        warnings.simplefilter("error", MissingGeometryWarning)
        handle = show(robots, res, zmq_url=server.zmq_url)
    with handle:
        cmds = scene(handle)
        objs, anim = objects(cmds), tracks(cmds)
        trace, _ = line_points(objs["/meshcat/overact/paths/trace/000"])
        expected = np.zeros((len(res.t), 3))
        expected[:, list(robots.rows)] = [robots.output(q) for q in res.q]
        np.testing.assert_allclose(trace, expected, atol=1e-6)
        vm = robots.visual_model
        data, gdata = robots.model.createData(), vm.createData()
        pin.forwardKinematics(robots.model, data, robots.pin_configuration(res.q[-1]))
        pin.updateGeometryPlacements(robots.model, data, vm, gdata)
        for g, obj in enumerate(vm.geometryObjects):
            path = f"/meshcat/overact/robot/visuals/{obj.name}"
            assert path in objs
            times, pos = anim[path]["position"]
            assert len(times) == len(res.t)
            np.testing.assert_allclose(pos[-1], gdata.oMg[g].translation, atol=1e-6)


def test_show_open_loop_all_directions(robot, server):
    res = open_loop_result(robot, 4)
    with show(robot, res, zmq_url=server.zmq_url) as handle:
        cmds = scene(handle)
        objs = objects(cmds)
        for k in range(4):
            trace, c1 = line_points(objs[f"/meshcat/overact/paths/trace/{k:03d}"])
            ref, c2 = line_points(objs[f"/meshcat/overact/paths/reference/{k:03d}"])
            assert (c1, c2) == (TRACE_COLOR, REFERENCE_COLOR) and c1 != c2
            n = int(res.n_steps[k]) + 1
            np.testing.assert_allclose(trace[:, :2], res.y[k, :n], atol=1e-6)
            np.testing.assert_allclose(ref[0, :2], res.y[k, 0], atol=1e-6)
        clip = tracks(cmds)["/meshcat/overact/robot/visuals/link1_0"]
        times, _ = clip["position"]
        assert len(times) == handle.playback.q.shape[0] == sum(int(s) + 1 for s in res.n_steps)
        assert times[-1] / clip["fps"] == pytest.approx(handle.playback.duration, rel=1e-6)


def test_show_open_loop_one_direction(robot, server):
    res = open_loop_result(robot, 4)
    with show(robot, res, direction=1, zmq_url=server.zmq_url) as handle:
        paths = [p for p in objects(scene(handle)) if "/paths/" in p]
        assert sorted(paths) == ["/meshcat/overact/paths/reference/001",
                                 "/meshcat/overact/paths/trace/001"]


def test_show_closed_loop_run(robot, server):
    res = closed_loop_result(robot)
    with show(robot, res, zmq_url=server.zmq_url) as handle:
        objs = objects(scene(handle))
        ref, colour = line_points(objs["/meshcat/overact/paths/reference/000"])
        assert colour == REFERENCE_COLOR
        np.testing.assert_allclose(ref[:, :2], res.y_d, atol=1e-6)


def test_show_reuses_a_viewer_and_replaces_the_scene(robot, server):
    handle = Viewer.connect(server.zmq_url)
    try:
        res = open_loop_result(robot, 4)
        assert show(robot, res, viewer=handle) is handle
        assert show(robot, kinematic_result(robot), viewer=handle) is handle
        paths = [p for p in objects(scene(handle)) if "/paths/" in p]
        assert paths == ["/meshcat/overact/paths/trace/000"]  # the 4 open-loop lines are gone
    finally:
        handle.close()


# meshcat.Visualizer(zmq_url=...) itself leaks its first socket and imports a deprecated module
@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning",
                            "ignore::DeprecationWarning")
def test_show_draws_into_a_given_meshcat_visualizer(robot, server):
    import meshcat

    vis = meshcat.Visualizer(zmq_url=server.zmq_url)
    try:
        handle = show(robot, kinematic_result(robot), viewer=vis)
        assert handle.meshcat is vis and handle.server is None
        handle.close()
        assert not vis.window.zmq_socket.closed  # the caller's connection stays usable
        assert "/meshcat/overact/paths/trace/000" in objects(scene(handle))
    finally:
        vis.window.zmq_socket.close(linger=0)


def test_show_starts_and_stops_its_own_loopback_server(robot):
    handle = show(robot, kinematic_result(robot))
    server = handle.server
    try:
        assert server is not None and server.alive
        assert handle.url == server.web_url and handle.url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(handle.url, timeout=5) as page:
            html = page.read().decode()
        # the page loads its script from the server itself, not from a CDN
        assert re.findall(r'src="([^"]+)"', html) == ["main.min.js"]
        assert "http" not in "".join(re.findall(r'(?:src|href)="([^"]+)"', html))
    finally:
        handle.close()
    assert not server.alive and server.process.returncode is not None
    assert unreachable(handle.url)
    handle.close()  # idempotent


def _listening_addresses(port: int) -> set[str]:
    """Local addresses of the TCP sockets listening on ``port`` (from /proc/net/tcp{,6})."""
    found = set()
    for name in ("/proc/net/tcp", "/proc/net/tcp6"):
        path = Path(name)
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            addr, hexport = fields[1].rsplit(":", 1)
            if int(hexport, 16) == port and fields[3] == "0A":  # 0A = LISTEN
                found.add(addr)
    return found


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="needs Linux /proc/net/tcp")
def test_server_binds_loopback_only(server):
    web_port = int(server.web_url.rsplit(":", 1)[1].split("/")[0])
    zmq_port = int(server.zmq_url.rsplit(":", 1)[1])
    for port in (web_port, zmq_port):
        assert _listening_addresses(port) == {"0100007F"}, port  # 127.0.0.1 only


@pytest.mark.skipif(not Path("/proc/self").exists(), reason="needs Linux /proc")
def test_server_exits_when_its_parent_dies_without_stopping_it():
    import os
    import subprocess
    import sys
    import time

    script = ("import os\nfrom overact_pin.viewer import MeshcatServer\n"
              "server = MeshcatServer()\nprint(server.pid, flush=True)\n"
              "os._exit(0)  # no finaliser, no atexit: the server is left running\n")
    pid = int(subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                             check=True, timeout=60).stdout)
    def running() -> bool:  # exists and is not a zombie (PID 1 may be slow to reap it)
        try:
            stat = Path(f"/proc/{pid}/stat").read_text()
        except OSError:
            return False
        return stat.rsplit(")", 1)[1].split()[0] != "Z"

    assert running()  # orphaned, still running
    deadline = time.monotonic() + 10
    while running() and time.monotonic() < deadline:
        time.sleep(0.1)
    alive = running()
    if alive:
        os.kill(pid, 9)
    assert not alive


def test_server_port_in_use_is_a_clear_error():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(OutputError, match=f"did not start on port {port}.*exit code"):
            MeshcatServer(port)


@pytest.mark.parametrize("port", [0, 70000, "7000", True])
def test_server_invalid_port(port):
    with pytest.raises(InvalidInput, match="port = "):
        MeshcatServer(port)


def test_connect_to_nothing_is_a_clear_error():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    from overact_pin.viewer.server import connect as _connect

    with pytest.raises(OutputError, match="no meshcat server answers"):
        _connect(f"tcp://127.0.0.1:{port}", timeout=0.5)


def test_viewer_methods(robot, server):
    with show(robot, kinematic_result(robot), zmq_url=server.zmq_url) as handle:
        handle.set_camera((0.0, -0.01, 2.0))
        handle.set_background((1.0, 1.0, 1.0), (0.9, 0.9, 0.9))
        q1 = np.array([0.1, 0.2, 0.3])
        handle.display(q1)
        cmds = scene(handle)
        assert all(not c["animations"] for c in cmds if c["type"] == "set_animation")
        transforms = {c["path"]: np.array(c["matrix"]).reshape(4, 4).T
                      for c in cmds if c["type"] == "set_transform"}
        pts = planar_points(q1)[0]
        box = transforms["/meshcat/overact/robot/visuals/link3_0"]
        np.testing.assert_allclose(box[:2, 3], 0.5 * (pts[2] + pts[3]), atol=1e-12)
        handle.play()
        assert tracks(scene(handle))  # the animation is back
        props = [(c["path"], c["property"], c["value"]) for c in cmds
                 if c["type"] == "set_property"]
        assert ("/Background", "top_color", [1.0, 1.0, 1.0]) in props
        assert ("/Cameras/default/rotated/<object>", "position",
                [0.0, 2.0, 0.01]) in props  # three.js frame: (x, z, -y)
        for bad, match in [(lambda: handle.set_camera((0, 1)), "camera position"),
                           (lambda: handle.set_camera((0, np.nan, 1)), "camera position"),
                           (lambda: handle.set_background((2, 0, 0)), "background top"),
                           (lambda: handle.set_background((1, 1, 1), (0, 0)), "bottom"),
                           (lambda: handle.display([0.0, 1.0]), r"q has shape")]:
            with pytest.raises(InvalidInput, match=match):
                bad()


def test_show_rejects_conflicting_server_options(robot, server):
    res = kinematic_result(robot)
    with Viewer.connect(server.zmq_url) as handle:
        with pytest.raises(InvalidInput, match="either viewer or zmq_url/port"):
            show(robot, res, viewer=handle, zmq_url=server.zmq_url)
    with pytest.raises(InvalidInput, match="either zmq_url or port"):
        show(robot, res, zmq_url=server.zmq_url, port=7000)


def test_open_in_browser(robot, server, monkeypatch):
    import webbrowser

    opened = []
    monkeypatch.setattr(webbrowser, "open", lambda url, new=0: opened.append(url) or True)
    monkeypatch.setattr("sys.platform", "linux")
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.delenv("DISPLAY", raising=False)
    with show(robot, kinematic_result(robot), zmq_url=server.zmq_url, open=True) as handle:
        assert not handle.opened and opened == []  # no display: no (console) browser
    monkeypatch.setenv("DISPLAY", ":0")
    with show(robot, kinematic_result(robot), zmq_url=server.zmq_url, open=True) as handle:
        assert handle.opened and opened == [handle.url]


def test_cli_view_says_when_no_browser_was_opened(robot, tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    open_loop_result(robot, 3).save(tmp_path / "open_loop")
    assert main(["view", str(tmp_path), "--no-wait"]) == 0
    assert "no web browser could be opened here" in capsys.readouterr().err


def test_viewer_before_load_is_a_clear_error(server):
    with Viewer.connect(server.zmq_url) as handle:
        with pytest.raises(InvalidInput, match="nothing is shown yet"):
            handle.display(Q0)
        assert "empty" in repr(handle)


# ---------------------------------------------------------------------- missing geometry
def _skeleton_check(cmds: list[dict[str, Any]], q: np.ndarray) -> None:
    objs = objects(cmds)
    parts = sorted(p.rsplit("/", 1)[-1] for p in objs if "/overact/robot/skeleton/" in p)
    assert parts == [f"joint_{k}" for k in range(4)] + [f"link_{k}" for k in range(3)]
    anim = tracks(cmds)
    pts = planar_points(q)  # (K, 4, 2)
    for k in range(4):
        _, pos = anim[f"/meshcat/overact/robot/skeleton/joint_{k}"]["position"]
        np.testing.assert_allclose(pos[:, :2], pts[:, k], atol=1e-6)
    phi = np.cumsum(q, axis=1)
    for k in range(3):
        clip = anim[f"/meshcat/overact/robot/skeleton/link_{k}"]
        np.testing.assert_allclose(clip["position"][1][:, :2], 0.5 * (pts[:, k] + pts[:, k + 1]),
                                   atol=1e-6)
        np.testing.assert_allclose(clip["scale"][1], np.tile([1.0, L, 1.0], (len(q), 1)),
                                   atol=1e-6)
        # the cylinder's axis (local y) rotated by the quaternion is the link direction u_k
        x, y, z, w = clip["quaternion"][1].T.astype(float)
        axis = np.stack([2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w)], 1)
        np.testing.assert_allclose(axis[:, :2], np.stack([np.cos(phi[:, k]),
                                                          np.sin(phi[:, k])], 1), atol=1e-5)


def test_missing_visual_model_warns_and_draws_a_skeleton(server):
    bare = Robot.from_urdf(shipped_urdf("planar_3r"), "ee", "xy", load_geometry=False)
    assert bare.visual_model is None
    res = kinematic_result(bare)
    with pytest.warns(MissingGeometryWarning, match="no visual model; drawing a simplified"):
        handle = show(bare, res, zmq_url=server.zmq_url)
    with handle:
        assert handle.skeleton
        _skeleton_check(scene(handle), res.q)
        handle.display(Q0)  # a still pose moves the skeleton too
        transforms = {c["path"]: np.array(c["matrix"]).reshape(4, 4).T
                      for c in scene(handle) if c["type"] == "set_transform"}
        link = transforms["/meshcat/overact/robot/skeleton/link_2"]
        np.testing.assert_allclose(np.linalg.norm(link[:3, 1]), L, rtol=1e-12)


STL = """solid tet
facet normal 0 0 -1
 outer loop
  vertex 0 0 0
  vertex 0 0.05 0
  vertex 0.05 0 0
 endloop
endfacet
endsolid tet
"""


def test_unloadable_mesh_warns_and_draws_a_skeleton(tmp_path, server):
    (tmp_path / "tip.stl").write_text(STL)
    text = shipped_urdf("planar_3r").read_text()
    text = text.replace('<geometry><sphere radius="0.03"/></geometry>',
                        '<geometry><mesh filename="tip.stl"/></geometry>')
    (tmp_path / "arm.urdf").write_text(text)
    arm = Robot.from_urdf(tmp_path / "arm.urdf", "ee", "xy")
    (tmp_path / "tip.stl").unlink()  # the mesh disappears after the robot was built
    res = kinematic_result(arm)
    with pytest.warns(MissingGeometryWarning, match=r"1 visual geometry could not be loaded: ee_0"):
        handle = show(arm, res, zmq_url=server.zmq_url)
    with handle:
        cmds = scene(handle)
        _skeleton_check(cmds, res.q)
        visuals = {p.rsplit("/", 1)[-1] for p in objects(cmds) if "/robot/visuals/" in p}
        assert "link1_0" in visuals and "ee_0" not in visuals  # the loadable parts still shown


def test_complete_geometry_does_not_warn(robot, server):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        show(robot, kinematic_result(robot), zmq_url=server.zmq_url).close()


# ---------------------------------------------------------------------- saved runs and the CLI
def test_find_and_load_saved_results(robot, tmp_path):
    ol = open_loop_result(robot, 3)
    ol.save(tmp_path / "open_loop")
    closed_loop_result(robot).save(tmp_path / "closed_loop")
    kin = kinematic_result(robot)
    kin.save(tmp_path / "kinematic")
    run = Run(t=kin.t, q=kin.q)
    save_dataclass(run, tmp_path / "extra_run")  # any saved result with t and q
    save_dataclass(Metrics(a=np.zeros(3)), tmp_path / "metrics")
    found = find_results(tmp_path)
    assert list(found) == ["open_loop", "closed_loop", "kinematic", "extra_run"]
    name, loaded = load_run(tmp_path)
    assert name == "open_loop" and type(loaded).__name__ == "OpenLoopResult"
    np.testing.assert_array_equal(loaded.q, ol.q)
    assert type(load_run(tmp_path, "closed_loop")[1]).__name__ == "ClosedLoopResult"
    assert type(load_run(tmp_path, "kinematic")[1]).__name__ == "KinematicResult"
    generic = load_result(found["extra_run"].with_suffix(".json"))
    assert isinstance(generic, SimpleNamespace)  # no class to load it with: its fields
    np.testing.assert_array_equal(generic.q, kin.q)
    Playback.from_result(robot, generic)  # viewable as is
    with pytest.raises(UnknownName, match="viewable results: open_loop, closed_loop, kinematic"):
        load_run(tmp_path, "nope")
    for one in ("closed_loop.json", "closed_loop.npz", "closed_loop"):  # one saved result
        name, loaded = load_run(tmp_path / one)
        assert name == "closed_loop" and type(loaded).__name__ == "ClosedLoopResult"
    with pytest.raises(UnknownName, match="is the saved result 'closed_loop', not 'kinematic'"):
        load_run(tmp_path / "closed_loop.json", "kinematic")


@dataclasses.dataclass(frozen=True)
class Metrics:
    """A saved result without joint trajectories."""

    a: np.ndarray


@pytest.mark.parametrize("setup, match", [
    (lambda p: None, "no viewable result in"),
    (lambda p: (p / "open_loop.json").write_text("{not json"), "no viewable result"),
])
def test_load_run_errors(tmp_path, setup, match):
    setup(tmp_path)
    with pytest.raises(CheckpointError, match=match):
        load_run(tmp_path)
    with pytest.raises(CheckpointError, match="not found"):
        load_run(tmp_path / "missing")


def test_load_result_corrupted(tmp_path):
    (tmp_path / "x.json").write_text("{not json")
    with pytest.raises(CheckpointError, match="corrupted"):
        load_result(tmp_path / "x")
    with pytest.raises(CheckpointError, match="not found"):
        load_result(tmp_path / "y")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_cli_view_saved_run(robot, tmp_path, capsys):
    open_loop_result(robot, 3).save(tmp_path / "open_loop")
    closed_loop_result(robot).save(tmp_path / "closed_loop")
    port = _free_port()
    code = main(["view", str(tmp_path), "--no-open", "--no-wait", "--port", str(port),
                 "--direction", "2"])
    out = capsys.readouterr()
    assert code == 0, out.err
    url = f"http://127.0.0.1:{port}/static/"
    assert out.out.strip() == f"viewer (open_loop, direction 2): {url}"
    assert unreachable(url)  # the server is stopped on exit
    code = main(["view", str(tmp_path), "--no-open", "--no-wait", "--result", "closed_loop"])
    out = capsys.readouterr()
    assert code == 0, out.err
    assert re.fullmatch(r"viewer \(closed_loop\): http://127\.0\.0\.1:\d+/static/\n", out.out)
    code = main(["view", str(tmp_path / "closed_loop.json"), "--no-open", "--no-wait"])
    assert code == 0 and capsys.readouterr().out.startswith("viewer (closed_loop): ")


PANDA = ["--example-robot", "panda", "--ee-frame", "panda_hand_tcp"]


@pytest.mark.parametrize("argv, match", [
    ([], "no viewable result in"),
    (["--result", "tuning"], "no result 'tuning'.*viewable results: open_loop, closed_loop"),
    (["--direction", "7"], r"open_loop: direction = 7, expected an integer in \[0, 2\]"),
    (PANDA, "open_loop was computed on robot 'planar_3r', but the command-line options give "
            "robot 'panda'"),
    (["--result", "closed_loop", *PANDA],  # a result that does not name its robot
     r"closed_loop: result q has shape \(21, 3\), expected \(21, 7\) .*n = 7"),
])
def test_cli_view_errors(robot, tmp_path, capsys, argv, match):
    if argv:
        open_loop_result(robot, 3).save(tmp_path / "open_loop")
        closed_loop_result(robot).save(tmp_path / "closed_loop")
    code = main(["view", str(tmp_path), "--no-open", "--no-wait", *argv])
    err = capsys.readouterr().err
    assert code == 2
    assert re.search(match, err), err
    assert err.startswith("overact-pin view: error: ") and err.count("\n") == 1


def test_cli_view_refuses_the_planar_arm_for_another_robot(robot, tmp_path, capsys):
    res = open_loop_result(robot, 3)
    dataclasses.replace(res, robot="panda").save(tmp_path / "open_loop")
    assert main(["view", str(tmp_path), "--no-open", "--no-wait"]) == 2
    assert "computed on robot 'panda': give it with --urdf" in capsys.readouterr().err


def test_cli_view_takes_the_robot_from_the_runs_tuning_toml(robot, tmp_path, capsys):
    from overact_pin.config import dump_toml
    from overact_pin.pipeline.schema import TuningConfig
    from overact_pin.robot_spec import RobotSpec

    open_loop_result(robot, 3).save(tmp_path / "open_loop")
    (tmp_path / "tuning.toml").write_text(dump_toml(TuningConfig()))  # the planar arm
    assert main(["view", str(tmp_path), "--no-open", "--no-wait"]) == 0
    assert capsys.readouterr().out.startswith("viewer (open_loop): http://127.0.0.1:")
    panda = RobotSpec(example_robot_data="panda", ee_frame="panda_hand_tcp")
    (tmp_path / "tuning.toml").write_text(dump_toml(TuningConfig(robot=panda)))
    assert main(["view", str(tmp_path), "--no-open", "--no-wait"]) == 2
    err = capsys.readouterr().err
    assert f"but {tmp_path / 'tuning.toml'} give robot 'panda'" in err


def test_cli_view_serves_until_interrupted(robot, tmp_path, capsys, monkeypatch):
    from overact_pin.cli import view

    open_loop_result(robot, 3).save(tmp_path / "open_loop")
    seen = {}

    def interrupt(_):  # Ctrl-C while serving
        seen["alive"] = True
        raise KeyboardInterrupt

    monkeypatch.setattr(view, "time", SimpleNamespace(sleep=interrupt))  # view's clock only
    assert main(["view", str(tmp_path), "--no-open"]) == 0
    out = capsys.readouterr()
    assert seen == {"alive": True} and "press Ctrl-C to stop" in out.err
    assert unreachable(out.out.split(": ", 1)[1].strip())
