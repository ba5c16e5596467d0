"""The viewer in a real headless browser: Debian's Chromium driven by playwright.

A loopback Meshcat server shows the planar arm playing a result; the page is loaded in headless
Chromium with software WebGL (SwiftShader) and screenshots are checked: the arm's blue links
(URDF colour (0.15, 0.35, 0.8)) appear where the camera projects them, the animation and
``Viewer.display`` move them, the skeleton drawn for a robot without geometry renders, and the
page fetches nothing but from 127.0.0.1. Skipped only where no browser is installed
(``.ci/install-browser`` installs ``/usr/bin/chromium``).
"""

from __future__ import annotations

import io
import math
import time
import urllib.parse
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from overact_pin import Robot
from overact_pin.robot import shipped_urdf
from overact_pin.viewer import MissingGeometryWarning, Viewer, show

CHROMIUM = "/usr/bin/chromium"
#: Headless, offline, software WebGL: ANGLE on SwiftShader (Chromium ≥ 120 needs the explicit
#: --enable-unsafe-swiftshader to fall back to it without a GPU).
FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
]
W, H = 640, 480
FOV_DEG = 75.0  # meshcat's default camera
CAMERA_HEIGHT = 1.8  # [m] above the plane of the planar arm
LINK_RGB = np.array([0.15, 0.35, 0.8]) * 255  # urdf/planar_3r.urdf "blue"
L = 0.4

pytestmark = pytest.mark.browser


def _skip_reason() -> str | None:
    if not Path(CHROMIUM).is_file():
        return f"no browser: {CHROMIUM} is not installed (run .ci/install-browser as root)"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "playwright is not installed (pip install playwright; no 'playwright install')"
    return None


@pytest.fixture(scope="module")
def browser():
    reason = _skip_reason()
    if reason:
        pytest.skip(reason)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        yield b
        b.close()


@pytest.fixture
def page(browser):
    pg = browser.new_page(viewport={"width": W, "height": H})
    pg.requests = []  # type: ignore[attr-defined]
    pg.on("request", lambda r: pg.requests.append(r.url))
    pg.on("websocket", lambda ws: pg.requests.append(ws.url))
    yield pg
    pg.close()


def open_loop(robot: Robot, n_directions: int = 4) -> Any:
    from overact_pin.maneuvers import ManeuverSuite
    from overact_pin.open_loop import evaluate_open_loop

    return evaluate_open_loop(robot, "pinv", ManeuverSuite(n_directions=n_directions))


def top_view(handle: Viewer) -> None:
    """White background, no grid or axes, camera above the origin looking down."""
    handle.set_background((1.0, 1.0, 1.0))
    handle.meshcat["/Grid"].set_property("visible", False)
    handle.meshcat["/Axes"].set_property("visible", False)
    handle.set_camera((0.0, -1e-3, CAMERA_HEIGHT))


def pixel(x: float, y: float, z: float = 0.02) -> tuple[int, int]:
    """Where the top-down camera projects the world point (x, y, z) (link top at z = 0.02)."""
    f = (H / 2) / math.tan(math.radians(FOV_DEG / 2))
    d = CAMERA_HEIGHT - z
    return round(W / 2 + f * x / d), round(H / 2 - f * y / d)


def link_midpoints(q: np.ndarray) -> list[tuple[int, int]]:
    phi = np.cumsum(q)
    joints = np.vstack([[0.0, 0.0], np.cumsum(L * np.c_[np.cos(phi), np.sin(phi)], axis=0)])
    return [pixel(*(0.5 * (a + b))) for a, b in zip(joints[:-1], joints[1:], strict=True)]


def link_mask(img: np.ndarray) -> np.ndarray:
    """Pixels near the link colour (lit by meshcat's lights: within 60 of it in 0-255 RGB)."""
    return np.linalg.norm(img.astype(float) - LINK_RGB, axis=2) < 60


def blue_at(mask: np.ndarray, uv: tuple[int, int], r: int = 3) -> bool:
    u, v = uv
    return bool(mask[max(v - r, 0): v + r + 1, max(u - r, 0): u + r + 1].any())


def screenshot(pg) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(pg.screenshot())).convert("RGB"))


def wait_for(pg, check, timeout: float = 30.0) -> np.ndarray:
    """Screenshot until ``check(mask)`` holds (software rendering is slow); return the image."""
    deadline = time.monotonic() + timeout
    while True:
        img = screenshot(pg)
        if check(link_mask(img)):
            return img
        if time.monotonic() > deadline:
            pytest.fail(f"condition not met within {timeout} s; blue pixels: "
                        f"{int(link_mask(img).sum())}")
        pg.wait_for_timeout(200)


def load(pg, url: str) -> None:
    pg.goto(url)
    pg.wait_for_function("() => window.viewer && viewer.animator && viewer.animator.duration > 0",
                         timeout=30_000)


def seek(pg, time_s: float) -> None:
    pg.evaluate(f"() => {{ viewer.animator.pause(); viewer.animator.seek({time_s}); }}")


@pytest.fixture(scope="module")
def robot():
    return Robot.planar_3r()


def test_page_renders_the_arm_and_the_animation_moves_it(page, server, robot):
    res = open_loop(robot)
    k = 0  # direction 0 = +x: from the equilateral triangle to stretched along x
    with show(robot, res, direction=k, zmq_url=server.zmq_url) as handle:
        top_view(handle)
        load(page, handle.url)
        duration = page.evaluate("() => viewer.animator.duration")
        assert duration == pytest.approx(handle.playback.duration, rel=1e-5)

        q_start, q_end = res.q[k, 0], res.q[k, int(res.n_steps[k])]
        seek(page, 0.0)
        start_px = link_midpoints(q_start)
        first = wait_for(page, lambda m: all(blue_at(m, p) for p in start_px))
        mask0 = link_mask(first)
        # the arm is drawn, on the white background elsewhere
        assert 300 < mask0.sum() < 0.05 * W * H
        far = pixel(0.0, -1.0)  # 1 m from the arm at q0: background
        assert not blue_at(mask0, far, r=10)
        assert np.all(first[far[1], far[0]] > 245)

        seek(page, duration)
        end_px = link_midpoints(q_end)
        last = wait_for(page, lambda m: all(blue_at(m, p) for p in end_px))
        mask1 = link_mask(last)
        assert (mask0 ^ mask1).sum() > 0.5 * mask0.sum()  # the screenshot changed
        # stretched along +x: the links now lie right of the base, none where they started
        assert not any(blue_at(mask1, p, r=1) for p in start_px[1:])


def test_display_moves_the_arm(page, server, robot):
    from overact_pin.kinematic import simulate_kinematic

    q0 = np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3])
    result = simulate_kinematic(robot, "pinv", q0, ydot_d_fn=np.array([0.5, 0.0]), duration=0.2)
    with show(robot, result, zmq_url=server.zmq_url) as handle:
        top_view(handle)
        load(page, handle.url)
        seek(page, 0.0)
        wait_for(page, lambda m: all(blue_at(m, p) for p in link_midpoints(q0)))
        q1 = np.array([0.3, -0.6, 0.9])
        handle.display(q1)  # reaches the open page through the websocket
        img = wait_for(page, lambda m: all(blue_at(m, p) for p in link_midpoints(q1)))
        assert not blue_at(link_mask(img), link_midpoints(q0)[0], r=1)


def test_skeleton_of_a_robot_without_geometry_renders(page, server):
    bare = Robot.from_urdf(shipped_urdf("planar_3r"), "ee", "xy", load_geometry=False)
    from overact_pin.kinematic import simulate_kinematic

    result = simulate_kinematic(bare, "pinv", [0.2, 0.5, -0.4], ydot_d_fn=np.array([0.0, 0.3]),
                                duration=0.1)
    q = result.q
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        handle = show(bare, result, zmq_url=server.zmq_url)
    assert any(issubclass(w.category, MissingGeometryWarning) for w in caught)
    with handle:
        top_view(handle)
        load(page, handle.url)
        seek(page, 0.0)
        wait_for(page, lambda m: all(blue_at(m, p) for p in link_midpoints(q[0])))


def test_page_fetches_nothing_but_from_loopback(page, server, robot):
    with show(robot, open_loop(robot, 2), zmq_url=server.zmq_url) as handle:
        load(page, handle.url)
        page.wait_for_timeout(500)
    hosts = {urllib.parse.urlsplit(u).hostname for u in page.requests}
    assert hosts == {"127.0.0.1"}, page.requests
    assert any(u.endswith("/static/main.min.js") for u in page.requests)
    assert any(u.startswith("ws://127.0.0.1:") for u in page.requests)


def test_default_camera_frames_the_workspace_from_above(page, server, robot):
    """Issue 10 item 7: without a camera set by the caller, the arm and every reference path
    are inside the picture, seen from above, and fill a good part of it (meshcat's default
    camera showed the arm running off the screen and the paths barely visible)."""
    res = open_loop(robot, n_directions=12)
    with show(robot, res, zmq_url=server.zmq_url) as handle:
        # white, no grid or axes: only the drawing is coloured (the camera is not touched)
        handle.set_background((1.0, 1.0, 1.0))
        handle.meshcat["/Grid"].set_property("visible", False)
        handle.meshcat["/Axes"].set_property("visible", False)
        load(page, handle.url)
        seek(page, 0.0)
        img = wait_for(page, lambda m: m.sum() > 300)
    drawn = np.abs(img.astype(float) - 255.0).max(axis=2) > 40  # anything but the background
    drawn[:24, W // 3:] = False  # meshcat's "Open Controls" bar (black, top right)
    green = np.linalg.norm(img.astype(float) - [0x2C, 0xA0, 0x2C], axis=2) < 80  # references
    ys, xs = np.nonzero(drawn)
    assert xs.size > 300 and green.sum() > 100
    margin = 5
    # nothing touches the border: the whole workspace (arm, paths) is inside the frame
    assert xs.min() >= margin and xs.max() <= W - 1 - margin, (xs.min(), xs.max())
    assert ys.min() >= margin and ys.max() <= H - 1 - margin, (ys.min(), ys.max())
    # and it is framed, not a speck: the 12 paths span a good part of the picture's height
    gy, gx = np.nonzero(green)
    assert gy.max() - gy.min() > 0.4 * H and gx.max() - gx.min() > 0.4 * H
    # centred on the workspace: the star of the 12 paths (about the base, the centre of the
    # workspace) sits in the middle of the picture
    centre = np.array([0.5 * (gx.min() + gx.max()), 0.5 * (gy.min() + gy.max())])
    assert np.linalg.norm(centre - [W / 2, H / 2]) < 0.1 * H, centre


def test_cmg_cluster_renders_its_rotors_turning_and_the_momentum_arrow(page, server):
    """The CMG spacecraft (issue 13 §6): the orange rotor discs show through the translucent
    bus and move as the gimbals turn; the magenta momentum arrow is absent at h = 0 and long
    once the manoeuvre has built up momentum."""
    from overact_pin.maneuvers import ManeuverSuite
    from overact_pin.open_loop import evaluate_open_loop
    from overact_pin.viewer import show_cluster
    from overact_pin.viewer.cluster import ARROW_COLOR

    res = evaluate_open_loop(Robot.cmg_pyramid(), "pinv",
                             ManeuverSuite(q0=np.zeros(4), n_directions=3))
    magenta = np.array([(ARROW_COLOR >> 16) & 255, (ARROW_COLOR >> 8) & 255, ARROW_COLOR & 255])
    orange = np.array([0.95, 0.5, 0.1]) * 255  # urdf/cmg_pyramid.urdf "orange"

    def masks(img: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        px = img.astype(float)
        return (np.linalg.norm(px - magenta, axis=2) < 60,
                np.linalg.norm(px - orange, axis=2) < 80)

    with show_cluster(res, direction=0, zmq_url=server.zmq_url) as handle:
        handle.set_background((1.0, 1.0, 1.0))
        handle.meshcat["/Grid"].set_property("visible", False)
        handle.meshcat["/Axes"].set_property("visible", False)
        load(page, handle.url)
        duration = page.evaluate("() => viewer.animator.duration")
        assert duration == pytest.approx(handle.cluster_playback.duration, rel=1e-5)
        found = []
        for when in (0.0, duration):
            seek(page, when)
            deadline = time.monotonic() + 30.0
            while True:
                arrow, rotors = masks(screenshot(page))
                if rotors.sum() > 200 and (when == 0.0 or arrow.sum() > 150):
                    break
                if time.monotonic() > deadline:
                    pytest.fail(f"at t = {when} s: {int(rotors.sum())} rotor pixels, "
                                f"{int(arrow.sum())} arrow pixels")
                page.wait_for_timeout(200)
            found.append((arrow, rotors))
    (arrow0, rotors0), (arrow1, rotors1) = found
    assert arrow0.sum() < 20  # h(0) = 0: no arrow
    assert (rotors0 ^ rotors1).sum() > 0.3 * rotors0.sum()  # the gimbals turned the rotors
