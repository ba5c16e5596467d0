"""Play joint trajectories in a browser: Meshcat, through Pinocchio's ``MeshcatVisualizer``.

:func:`show` takes any result that has joint trajectories -- an open-loop evaluation (one
manoeuvre or all of them one after the other), a closed-loop run, a kinematic run -- and plays
it in a Meshcat scene with play/pause/scrub controls (``meshcat.animation``, one key frame per
sample of the result), the reference path and the end-effector trace drawn as lines. It returns
a :class:`Viewer` handle whose :attr:`Viewer.url` is the page to open; nothing is printed.

What a result needs (duck typing, read by :meth:`Playback.from_result`):

- ``t`` (K,) [s] and ``q`` (K, n) [rad or m] -- or ``q`` (N, K, n) with a leading direction axis
  (open-loop evaluations), NaN-padded after each manoeuvre's end (``n_steps`` (N,) bounds it);
- optionally ``y`` (K, m) / (N, K, m) [m], the end-effector trace (else computed from ``q``);
- optionally ``y_d`` (or ``y_ref``, ``reference``) (K, m) / (N, K, m) [m], the reference path
  (a non-numeric ``reference``, e.g. a description of the path, is ignored), else, with
  ``directions`` (N, m), the commanded straight line from the manoeuvre's start.

Output coordinates are the world-aligned position of the robot's end-effector frame restricted
to ``robot.rows``; the lines are drawn in 3-D by putting them back on those rows and zeros on the
others (a planar ``"xy"`` output lies in the plane z = 0).

Server. Unless it is given a Meshcat server to use (``zmq_url``) or a visualizer (``viewer``),
:func:`show` starts one (:class:`MeshcatServer`), a subprocess bound to 127.0.0.1 only (web
page and ZeroMQ socket), owned by the handle and stopped by :meth:`Viewer.close`. The page and
its JavaScript are served from the installed ``meshcat`` package: nothing is fetched from the
internet.

Missing geometry. If the robot has no visual model, or a mesh of it cannot be loaded, a
:class:`MissingGeometryWarning` is issued and a skeleton is drawn instead: spheres at the joints
and the end effector, cylinders between them, from Pinocchio's joint and frame placements.

Example
-------
>>> import numpy as np
>>> from types import SimpleNamespace
>>> from overact_pin import Robot
>>> from overact_pin.viewer import show
>>> robot = Robot.planar_3r()
>>> t = np.arange(101) * 0.01
>>> q = np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3]) + np.outer(t, [0.5, -0.4, 0.3])
>>> with show(robot, SimpleNamespace(t=t, q=q)) as viewer:
...     viewer.url.startswith("http://127.0.0.1:")
True
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import importlib
import json
import os
import select
import subprocess
import sys
import tempfile
import time
import warnings
import weakref
import webbrowser
from collections.abc import Iterator, Sequence
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pinocchio as pin

from ._io import load_dataclass
from ._validation import FloatArray
from .exceptions import CheckpointError, InvalidInput, OutputError, UnknownName
from .robot import Robot

#: Colour (0xRRGGBB) of the reference path: green.
REFERENCE_COLOR = 0x2CA02C
#: Colour (0xRRGGBB) of the end-effector trace: red.
TRACE_COLOR = 0xD62728
#: Colour (RGBA in [0, 1]) of the skeleton's links: the planar arm's link blue.
SKELETON_LINK_RGBA = (0.15, 0.35, 0.8, 1.0)
#: Colour (RGBA in [0, 1]) of the skeleton's joints: grey.
SKELETON_JOINT_RGBA = (0.6, 0.6, 0.65, 1.0)

#: Scene folders: everything this module draws lives under ``/meshcat/overact``.
_ROOT = "overact"
_ROBOT = f"{_ROOT}/robot"
_SKELETON = f"{_ROBOT}/skeleton"
_PATHS = f"{_ROOT}/paths"

#: Seconds to wait for the meshcat server to start or to answer a command.
SERVER_TIMEOUT = 30.0

#: Saved result kinds the viewer knows: (file stem, module, class name), in the order
#: :func:`find_results` lists them.
KNOWN_RESULTS: tuple[tuple[str, str, str], ...] = (
    ("open_loop", "overact_pin.open_loop", "OpenLoopResult"),
    ("closed_loop", "overact_pin.closed_loop", "ClosedLoopResult"),
    ("kinematic", "overact_pin.kinematic", "KinematicResult"),
)


class MissingGeometryWarning(UserWarning):
    """The robot's visual geometry is missing or partly unloadable: a skeleton is drawn."""


# ---------------------------------------------------------------------- what is played
@dataclasses.dataclass(frozen=True)
class Playback:
    """The frames :func:`show` plays, extracted from a result with joint trajectories.

    Attributes
    ----------
    t
        Playback time of each frame (K,) [s]: the manoeuvres one after the other, each starting
        one sample period after the previous one ends.
    q
        Joint coordinates of each frame (K, n) [rad or m].
    dt
        Sample period [s] of the result (median step of its ``t``); NaN for a single sample.
    segments
        ``(start, stop)`` frame indices of each manoeuvre played.
    manoeuvres
        Index of each played manoeuvre along the result's direction axis (``(0,)`` when the
        result has none).
    traces
        End-effector trace of each manoeuvre, (L_i, 3) [m] in the world frame.
    references
        Reference path of each manoeuvre, (R_i, 3) [m], or ``None`` where the result has none.

    Example
    -------
    >>> import numpy as np
    >>> from types import SimpleNamespace
    >>> from overact_pin import Robot
    >>> robot = Robot.planar_3r()
    >>> q = np.zeros((2, 4, 3)); q[1, 2:] = np.nan          # 2 manoeuvres, the 2nd one shorter
    >>> pb = Playback.from_result(robot, SimpleNamespace(t=np.arange(4) * 0.01, q=q))
    >>> pb.segments, pb.manoeuvres, pb.q.shape
    (((0, 4), (4, 6)), (0, 1), (6, 3))
    """

    t: FloatArray
    q: FloatArray
    dt: float
    segments: tuple[tuple[int, int], ...]
    manoeuvres: tuple[int, ...]
    traces: tuple[FloatArray, ...]
    references: tuple[FloatArray | None, ...]

    @property
    def duration(self) -> float:
        """Length [s] of the whole playback."""
        return float(self.t[-1] - self.t[0])

    @classmethod
    def from_result(cls, robot: Robot, result: Any, direction: int | None = None) -> Playback:
        """Extract the frames of ``result`` (see the module docstring for what it needs).

        Parameters
        ----------
        robot
            The robot the result was computed on (``q`` must have ``robot.n`` columns).
        result
            Any object with ``t`` and ``q`` (and optionally ``y``, ``y_d``/``reference``,
            ``directions``, ``n_steps``).
        direction
            Index of the manoeuvre to play along the result's direction axis; ``None`` plays
            all of them one after the other. Only for results with a direction axis.

        Raises
        ------
        InvalidInput
            ``result`` has no ``t``/``q``, shapes that do not fit the robot, no valid sample,
            or ``direction`` is out of range / given for a result without a direction axis.
        """
        if not (hasattr(result, "t") and hasattr(result, "q")):
            raise InvalidInput(
                f"{type(result).__name__} has no joint trajectories: expected attributes 't' "
                "(K,) and 'q' (K, n) or (N, K, n)", name="result", value=type(result).__name__)
        t = np.asarray(result.t, dtype=float).reshape(-1)
        q = np.asarray(result.q, dtype=float)
        n, m = robot.n, robot.m
        if q.ndim not in (2, 3) or q.shape[-1] != n or q.shape[-2] != t.size:
            raise InvalidInput(
                f"result q has shape {q.shape}, expected ({t.size}, {n}) or (N, {t.size}, {n}) "
                f"for t of {t.size} samples and robot {robot.name!r} (n = {n})",
                name="q", value=q.shape)
        directional = q.ndim == 3
        Q = q if directional else q[None]
        N = Q.shape[0]
        Y = _optional_output(result, ("y",), N, t.size, m, directional)
        YD = _optional_output(result, ("y_d", "y_ref", "reference"), N, t.size, m,
                              directional)
        D = getattr(result, "directions", None) if directional else None
        if D is not None:
            D = np.asarray(D, dtype=float)
            if D.shape != (N, m):
                raise InvalidInput(f"result directions has shape {D.shape}, expected ({N}, {m})",
                                   name="directions", value=D.shape)
        n_steps = getattr(result, "n_steps", None) if directional else None
        if direction is None:
            chosen = list(range(N))
        else:
            if not directional:
                raise InvalidInput(
                    f"direction = {direction} given but this {type(result).__name__} has no "
                    "direction axis (q is (K, n)): omit direction", name="direction",
                    value=direction)
            if isinstance(direction, bool) or not isinstance(direction, (int, np.integer)) or not (
                    0 <= direction < N):
                raise InvalidInput(f"direction = {direction!r}, expected an integer in "
                                   f"[0, {N - 1}]", name="direction", value=direction)
            chosen = [int(direction)]
        finite_t = np.isfinite(t)
        if t.size > 1 and np.any(np.diff(t[finite_t]) <= 0):
            raise InvalidInput("result t is not strictly increasing", name="t")
        steps = np.diff(t[finite_t])
        dt = float(np.median(steps)) if steps.size else float("nan")

        times, frames, segments, played, traces, refs = [], [], [], [], [], []
        start, offset = 0, 0.0
        for i in chosen:
            ok = finite_t & np.all(np.isfinite(Q[i]), axis=1)
            if Y is not None:
                ok &= np.all(np.isfinite(Y[i]), axis=1)
            count = int(np.argmin(ok)) if not ok.all() else ok.size
            if n_steps is not None:
                count = min(count, int(np.asarray(n_steps).reshape(-1)[i]) + 1)
            if count == 0:
                continue
            qi = Q[i, :count]
            yi = Y[i, :count] if Y is not None else robot.kinematics_batch(qi)[0]
            trace = _to_world(robot, yi)
            ref: FloatArray | None = None
            if YD is not None:
                yd = YD[i, :count]
                yd = yd[np.all(np.isfinite(yd), axis=1)]
                ref = _to_world(robot, yd) if len(yd) else None
            elif D is not None:
                ref = _straight_reference(robot, trace, D[i])
            ti = t[:count] - t[0]
            times.append(ti + offset)
            frames.append(qi)
            segments.append((start, start + count))
            played.append(i)
            traces.append(trace)
            refs.append(ref)
            start += count
            offset += float(ti[-1]) + (dt if np.isfinite(dt) else 1.0)
        if not frames:
            raise InvalidInput("the result has no valid (finite) sample to play",
                               name="result", value=type(result).__name__)
        return cls(t=np.concatenate(times), q=np.concatenate(frames), dt=dt,
                   segments=tuple(segments), manoeuvres=tuple(played), traces=tuple(traces),
                   references=tuple(refs))


def _optional_output(result: Any, names: Sequence[str], N: int, K: int, m: int,
                     directional: bool) -> FloatArray | None:
    """Return the first of the attributes ``names`` present, as (N, K, m), or ``None``."""
    for name in names:
        value = getattr(result, name, None)
        if value is None or isinstance(value, str):
            continue
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            continue  # e.g. a reference *description* object, not a path
        want = (N, K, m) if directional else (K, m)
        if arr.shape != want:
            raise InvalidInput(f"result {name} has shape {arr.shape}, expected {want}",
                               name=name, value=arr.shape)
        return arr if directional else arr[None]
    return None


def _to_world(robot: Robot, y: FloatArray) -> FloatArray:
    """Map outputs (L, m) [m] to world points (L, 3): the output rows, zeros elsewhere."""
    points = np.zeros((len(y), 3))
    points[:, list(robot.rows)] = y
    return points


def _straight_reference(robot: Robot, trace: FloatArray, d: FloatArray) -> FloatArray:
    """Return the commanded line from the trace's start along ``d`` (m,).

    It extends as far as the trace progressed along ``d`` (at least 5 % of the reach).
    """
    d3 = _to_world(robot, np.asarray(d, dtype=float)[None])[0]
    norm = float(np.linalg.norm(d3))
    if norm == 0.0:
        return trace[:1].copy()
    d3 = d3 / norm
    progress = float(np.max((trace - trace[0]) @ d3))
    length = max(progress, 0.05 * robot.reach)
    return np.vstack([trace[0], trace[0] + length * d3])


# ---------------------------------------------------------------------- the server
_SERVER_SCRIPT = r"""
import os, sys
import tornado.ioloop, tornado.web
from meshcat.servers import zmqserver as zs

class LoopbackApp(tornado.web.Application):
    def listen(self, port, address=None, **kwargs):
        return super().listen(port, address="127.0.0.1", **kwargs)

class LoopbackBridge(zs.ZMQWebSocketBridge):
    def make_app(self):
        return LoopbackApp([
            (r"/static/(.*)", zs.StaticFileHandlerNoCache,
             {"path": zs.VIEWER_ROOT, "default_filename": zs.VIEWER_HTML}),
            (r"/", zs.WebSocketHandler, {"bridge": self}),
        ])

def orphaned():  # the process that started this server died without stopping it: exit
    if os.getppid() != parent:
        os._exit(0)

port = int(sys.argv[1]) if sys.argv[1] else None
parent = int(sys.argv[2])
bridge = LoopbackBridge(host="127.0.0.1", port=port)
print("zmq_url=" + bridge.zmq_url)
print("web_url=" + bridge.web_url, flush=True)
sys.stdout = open(os.devnull, "w")
tornado.ioloop.PeriodicCallback(orphaned, 1000).start()
bridge.run()
"""


class MeshcatServer:
    """A Meshcat server subprocess bound to 127.0.0.1 (web page and ZeroMQ socket).

    meshcat's own ``start_zmq_server_as_subprocess`` serves the page on every network
    interface; this one binds both sockets to the loopback interface, and exits by itself if
    the process that started it dies without stopping it. The page and its
    JavaScript come from the installed ``meshcat`` package (no internet access).

    Parameters
    ----------
    port
        Port of the web page; ``None`` = the first free port from 7000.
    timeout
        Seconds to wait for the server to start.

    Raises
    ------
    OutputError
        The server did not start (port in use, meshcat missing, timeout); the message quotes
        the server's error output.

    Example
    -------
    >>> with MeshcatServer() as server:
    ...     server.web_url.startswith("http://127.0.0.1:"), server.alive
    (True, True)
    """

    def __init__(self, port: int | None = None, *, timeout: float = SERVER_TIMEOUT) -> None:
        if port is not None and (isinstance(port, bool) or not isinstance(port, int)
                                 or not 0 < port < 65536):
            raise InvalidInput(f"port = {port!r}, expected an integer in [1, 65535]",
                               name="port", value=port)
        self._timeout = float(timeout)
        self._stderr = tempfile.TemporaryFile()
        try:
            self.process = subprocess.Popen(
                [sys.executable, "-u", "-c", _SERVER_SCRIPT, "" if port is None else str(port),
                 str(os.getpid())],
                stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=self._stderr,
                start_new_session=True)
        except OSError as e:
            self._stderr.close()
            raise OutputError(f"cannot start the meshcat server: {e}") from e
        self._finalizer = weakref.finalize(self, _stop_process, self.process, self._stderr)
        try:
            lines = _read_lines(self.process, ("zmq_url=", "web_url="), timeout)
        except OutputError as e:
            detail = self._error_output(timed_out=str(e) == "timeout")
            self.close()
            where = f" on port {port}" if port is not None else ""
            raise OutputError(f"the meshcat server did not start{where}: {detail}",
                              port=port) from None
        self.zmq_url: str = lines["zmq_url="]
        self.web_url: str = lines["web_url="]

    @property
    def pid(self) -> int:
        """Process id of the server."""
        return int(self.process.pid)

    @property
    def alive(self) -> bool:
        """Whether the server process is still running."""
        return self.process.poll() is None

    def close(self) -> None:
        """Stop the server (terminate, then kill after 5 s); idempotent."""
        self._finalizer()

    def _error_output(self, *, timed_out: bool) -> str:
        if timed_out:
            return f"no answer within {self._timeout:g} s"
        try:
            self.process.wait(timeout=5.0)  # its output ended: it is exiting
        except subprocess.TimeoutExpired:
            return "it closed its output but kept running"
        self._stderr.seek(0)
        text = self._stderr.read().decode("utf-8", "replace").strip().splitlines()
        last = text[-1] if text else "no error output"
        return f"exit code {self.process.returncode}: {last}"

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "running" if self.alive else "stopped"
        return f"MeshcatServer({self.web_url!r}, pid={self.pid}, {state})"


def _read_lines(proc: subprocess.Popen[bytes], keys: Sequence[str],
                timeout: float) -> dict[str, str]:
    """Read ``key=value`` lines from ``proc``'s stdout until every key is seen."""
    if proc.stdout is None:
        raise OutputError("no pipe to the server's output")
    fd = proc.stdout.fileno()
    deadline = time.monotonic() + timeout
    buf = b""
    found: dict[str, str] = {}
    try:
        while len(found) < len(keys):
            remaining = deadline - time.monotonic()
            if remaining <= 0 or not select.select([fd], [], [], remaining)[0]:
                raise OutputError("timeout")
            chunk = os.read(fd, 4096)
            if not chunk:
                raise OutputError("exited")
            buf += chunk
            *lines, buf = buf.split(b"\n")
            for line in lines:
                text = line.decode("utf-8", "replace").strip()
                for key in keys:
                    if text.startswith(key):
                        found[key] = text[len(key):]
    finally:
        proc.stdout.close()
    return found


def _stop_process(proc: subprocess.Popen[bytes], stderr: Any) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    stderr.close()


# ---------------------------------------------------------------------- the handle
class Viewer:
    """A live Meshcat scene showing a robot and a result (what :func:`show` returns).

    Parameters
    ----------
    visualizer
        The ``meshcat.Visualizer`` to draw into.
    server
        The server this handle owns (stopped by :meth:`close`), if any.
    owns_connection
        Close ``visualizer``'s ZeroMQ socket in :meth:`close` (always when ``server`` is set).

    Attributes
    ----------
    url
        Web address of the viewer page.
    meshcat
        The ``meshcat.Visualizer``.
    pinocchio_visualizer
        Pinocchio's ``MeshcatVisualizer`` of the robot shown (``None`` before :meth:`load`).
    playback
        The :class:`Playback` shown (``None`` before :meth:`load`).
    server
        The :class:`MeshcatServer` this handle owns, or ``None``.
    robot
        The robot shown (``None`` before :meth:`load`).
    skeleton
        Whether the simplified drawing is shown (missing geometry).
    opened
        Whether :func:`show` started a web browser on :attr:`url` (see
        :func:`open_in_browser`).

    Example
    -------
    >>> import numpy as np
    >>> from types import SimpleNamespace
    >>> from overact_pin import Robot
    >>> robot = Robot.planar_3r()
    >>> t = np.arange(11) * 0.01
    >>> with Viewer.start() as viewer:
    ...     _ = viewer.load(robot, SimpleNamespace(t=t, q=np.zeros((11, 3))))
    ...     viewer.display(np.array([0.3, 0.2, 0.1]))
    ...     viewer.playback.duration
    0.1
    """

    def __init__(self, visualizer: Any, *, server: MeshcatServer | None = None,
                 owns_connection: bool = False) -> None:
        self.meshcat = visualizer
        self.server = server
        self._owns_connection = owns_connection or server is not None
        self.url: str = visualizer.url()
        self.pinocchio_visualizer: Any = None
        self.playback: Playback | None = None
        self.skeleton = False
        self.opened = False
        self.robot: Robot | None = None
        self._animation: Any = None

    # -------------------------------------------------------------- construction
    @classmethod
    def start(cls, *, port: int | None = None) -> Viewer:
        """Start a new loopback :class:`MeshcatServer` and return a viewer that owns it."""
        server = MeshcatServer(port)
        try:
            return cls(_connect(server.zmq_url), server=server, owns_connection=True)
        except BaseException:
            server.close()
            raise

    @classmethod
    def connect(cls, zmq_url: str) -> Viewer:
        """Return a viewer on a running Meshcat server (e.g. ``meshcat-server``'s), not owned."""
        return cls(_connect(zmq_url), owns_connection=True)

    # -------------------------------------------------------------- drawing
    def load(self, robot: Robot, result: Any, *, direction: int | None = None,
             play: bool = True) -> Viewer:
        """Draw ``robot`` and ``result`` (replacing what was shown) and start the animation.

        Parameters
        ----------
        robot
            The robot: its ``visual_model`` is drawn (``collision_model`` is loaded hidden).
        result
            A result with joint trajectories (see :meth:`Playback.from_result`).
        direction
            The manoeuvre to play, or ``None`` for all of them one after the other.
        play
            Start playing at once (else the animation waits at its first frame).

        Returns
        -------
        Viewer
            ``self``.
        """
        playback = Playback.from_result(robot, result, direction)
        with _server_errors():
            self.meshcat[_ROOT].delete()
            self.robot, self.playback = robot, playback
            self.pinocchio_visualizer, self.skeleton = _load_robot(self.meshcat, robot)
            _draw_lines(self.meshcat, playback)
            self._pose(playback.q[0])
            self._animation = _animation(self, playback)
            self._aim_camera(playback)
            if self._animation is not None:
                self.meshcat.set_animation(self._animation, play=play, repetitions=1)
            else:
                self._clear_animation()
        return self

    def display(self, q: Any) -> None:
        """Show the robot still at ``q`` (n,).

        The animation is removed (it would override the pose); :meth:`play` restores it.
        """
        robot = self._require_robot()
        qv = robot.pin_configuration(q)
        with _server_errors():
            self._clear_animation()
            self._pose(np.asarray(q, dtype=float), qv)

    def play(self) -> None:
        """Restart the animation from its first frame."""
        self._require_robot()
        if self._animation is not None:
            with _server_errors():
                self.meshcat.set_animation(self._animation, play=True, repetitions=1)

    def set_camera(self, position: Sequence[float], target: Sequence[float] = (0.0, 0.0, 0.0),
                   ) -> None:
        """Place the camera at ``position`` (3,) [m] looking at ``target`` (3,) [m] (world)."""
        pos = np.asarray(position, dtype=float).reshape(-1)
        tgt = np.asarray(target, dtype=float).reshape(-1)
        if pos.shape != (3,) or tgt.shape != (3,) or not np.all(np.isfinite(pos)) or not np.all(
                np.isfinite(tgt)):
            raise InvalidInput(f"camera position {pos.tolist()} / target {tgt.tolist()}: "
                               "expected finite 3-vectors", name="position", value=pos)
        offset = pos - tgt
        with _server_errors():
            pose = np.eye(4)
            pose[:3, 3] = tgt
            self.meshcat["/Cameras/default"].set_transform(pose)
            # the camera sits in three.js' y-up frame: world (x, y, z) -> (x, z, -y)
            self.meshcat["/Cameras/default/rotated/<object>"].set_property(
                "position", [float(offset[0]), float(offset[2]), float(-offset[1])])

    def set_background(self, top: Sequence[float], bottom: Sequence[float] | None = None) -> None:
        """Background gradient colours, RGB in [0, 1] (``bottom`` = ``top`` if omitted)."""
        colours = []
        for name, c in (("top", top), ("bottom", top if bottom is None else bottom)):
            arr = np.asarray(c, dtype=float).reshape(-1)
            if arr.shape != (3,) or np.any(~(arr >= 0) | ~(arr <= 1)):
                raise InvalidInput(f"background {name} colour {arr.tolist()}, expected 3 values "
                                   "in [0, 1]", name=name, value=arr)
            colours.append([float(x) for x in arr])
        with _server_errors():
            self.meshcat["/Background"].set_property("top_color", colours[0])
            self.meshcat["/Background"].set_property("bottom_color", colours[1])

    def close(self) -> None:
        """Disconnect, and stop the server if this handle owns it; idempotent."""
        window = getattr(self.meshcat, "window", None)
        sock = getattr(window, "zmq_socket", None)
        if sock is not None and self._owns_connection and not sock.closed:
            sock.close(linger=0)
        if self.server is not None:
            self.server.close()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        what = "empty" if self.playback is None else (
            f"{len(self.playback.segments)} manoeuvre(s), {len(self.playback.t)} frames")
        return f"Viewer({self.url!r}, {what})"

    # -------------------------------------------------------------- internals
    def _require_robot(self) -> Robot:
        if self.robot is None:
            raise InvalidInput("nothing is shown yet: call load(robot, result) first",
                               name="robot")
        return self.robot

    def _pose(self, q: FloatArray, qv: FloatArray | None = None) -> None:
        robot = self._require_robot()
        qv = robot.pin_configuration(q) if qv is None else qv
        if self.pinocchio_visualizer.visual_model is not None:
            self.pinocchio_visualizer.display(qv)
        if self.skeleton:
            pos, quat, scale = _skeleton_poses(robot, qv[None])
            for k, name in enumerate(_skeleton_names(robot)):
                self.meshcat[f"{_SKELETON}/{name}"].set_transform(
                    _homogeneous(pos[0, k], quat[0, k], scale[0, k]))

    def _clear_animation(self) -> None:
        import meshcat.animation as ma

        self.meshcat.set_animation(ma.Animation(), play=False)

    def _aim_camera(self, playback: Playback) -> None:
        robot = self._require_robot()
        points = np.vstack([*playback.traces, _to_world(robot, robot.base_output[None])])
        lo, hi = points.min(axis=0), points.max(axis=0)
        centre = 0.5 * (lo + hi)
        radius = max(0.5 * float(np.max(hi - lo)), 0.5 * robot.reach)
        if hi[2] - lo[2] < 1e-9:  # a planar motion (z = 0): look from above
            self.set_camera(centre + np.array([0.0, -0.01, 2.2]) * radius, centre)
        else:
            self.set_camera(centre + np.array([1.6, -1.6, 1.2]) * radius, centre)


@contextlib.contextmanager
def _server_errors() -> Iterator[None]:
    """Turn ZeroMQ failures (server gone, no answer) into :class:`OutputError`."""
    import zmq

    try:
        yield
    except zmq.ZMQError as e:
        raise OutputError(f"the meshcat server does not answer: {e}") from e


def _connect(zmq_url: str, timeout: float = SERVER_TIMEOUT) -> Any:
    """Connect a ``meshcat.Visualizer`` to ``zmq_url`` without printing its greeting."""
    import zmq

    with warnings.catch_warnings():  # meshcat 0.3 imports pyzmq's deprecated ioloop module
        warnings.simplefilter("ignore", DeprecationWarning)
        import meshcat

    probe: Any = zmq.Context.instance().socket(zmq.REQ)
    probe.setsockopt(zmq.LINGER, 0)
    probe.setsockopt(zmq.RCVTIMEO, int(timeout * 1000))
    try:
        probe.connect(zmq_url)
        probe.send(b"url")
        web_url = probe.recv().decode("utf-8")
    except zmq.ZMQError as e:
        raise OutputError(f"no meshcat server answers at {zmq_url!r}: {e}",
                          zmq_url=zmq_url) from e
    finally:
        probe.close()

    class Window(meshcat.visualizer.ViewerWindow):
        """meshcat's window, minus its printed greeting and the socket it leaks."""

        def __init__(self) -> None:
            self.server_proc = None
            self.zmq_url, self.web_url = zmq_url, web_url
            self.connect_zmq()
            self.zmq_socket.setsockopt(zmq.RCVTIMEO, int(timeout * 1000))
            self.zmq_socket.setsockopt(zmq.LINGER, 0)

    return meshcat.Visualizer(window=Window())


def _load_robot(vis: Any, robot: Robot) -> tuple[Any, bool]:
    """Load the robot's geometry through Pinocchio; draw a skeleton where it is missing.

    Returns Pinocchio's visualizer and whether the skeleton is drawn.
    """
    from pinocchio.visualize import MeshcatVisualizer

    viz = MeshcatVisualizer(robot.model, robot.collision_model, robot.visual_model)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        viz.initViewer(viewer=vis)
    # Pinocchio's loadViewerModel, one object at a time, to know which ones fail to load
    viz.viewerRootNodeName = _ROBOT
    viz.viewerCollisionGroupName = f"{_ROBOT}/collisions"
    viz.viewerVisualGroupName = f"{_ROBOT}/visuals"
    viz.viewerFramesGroupName = f"{_ROBOT}/frames"
    failed: list[str] = []
    for kind, model in ((pin.GeometryType.COLLISION, robot.collision_model),
                        (pin.GeometryType.VISUAL, robot.visual_model)):
        for obj in (model.geometryObjects if model is not None else ()):
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                viz.loadViewerGeometryObject(obj, kind)
            if caught and kind == pin.GeometryType.VISUAL:
                failed.append(f"{obj.name} ({str(caught[-1].message).splitlines()[-1]})")
    viz.displayCollisions(False)
    viz.displayVisuals(robot.visual_model is not None)  # (True with no model fails in pin 3.x)
    viz.displayFrames(False)
    skeleton = robot.visual_model is None or bool(failed)
    if skeleton:
        why = ("the robot has no visual model" if robot.visual_model is None
               else f"{len(failed)} visual geometr{'y' if len(failed) == 1 else 'ies'} could "
               f"not be loaded: {'; '.join(failed)}")
        warnings.warn(f"{why}; drawing a simplified skeleton of robot {robot.name!r}",
                      MissingGeometryWarning, stacklevel=4)
        _draw_skeleton(vis, robot)
    return viz, skeleton


def _rgba_int(rgba: Sequence[float]) -> int:
    return int(rgba[0] * 255) * 256**2 + int(rgba[1] * 255) * 256 + int(rgba[2] * 255)


def _skeleton_names(robot: Robot) -> list[str]:
    points = robot.n + 1  # the actuated joints and the end effector
    return [f"joint_{k}" for k in range(points)] + [f"link_{k}" for k in range(points - 1)]


def _draw_skeleton(vis: Any, robot: Robot) -> None:
    import meshcat.geometry as mg

    joint_mat = mg.MeshLambertMaterial(color=_rgba_int(SKELETON_JOINT_RGBA))
    link_mat = mg.MeshLambertMaterial(color=_rgba_int(SKELETON_LINK_RGBA))
    size = max(robot.reach, 1e-3)
    for name in _skeleton_names(robot):
        if name.startswith("joint"):
            geometry: Any = mg.Sphere(0.025 * size)
            material = joint_mat
        else:
            geometry = mg.Cylinder(1.0, 0.012 * size)  # unit length along y, scaled per frame
            material = link_mat
        vis[f"{_SKELETON}/{name}"].set_object(geometry, material)


def _skeleton_poses(robot: Robot, QP: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Skeleton placements for Pinocchio configurations (K, nq).

    Returns positions (K, S, 3), quaternions (K, S, 4) (x, y, z, w) and scales (K, S, 3) of the
    S = 2n + 1 skeleton parts (joint spheres, then link cylinders along their local y axis).
    """
    model, data = robot.model, robot.model.createData()
    jids = [int(model.getJointId(name)) for name in robot.joint_names]
    K, P = len(QP), robot.n + 1
    points = np.empty((K, P, 3))
    for k in range(K):
        pin.forwardKinematics(model, data, QP[k])
        for i, jid in enumerate(jids):
            points[k, i] = data.oMi[jid].translation
        points[k, -1] = pin.updateFramePlacement(model, data, robot.frame_id).translation
    a, b = points[:, :-1], points[:, 1:]
    seg = b - a
    length = np.linalg.norm(seg, axis=2)  # (K, P-1)
    u = np.where(length[..., None] > 1e-12, seg / np.maximum(length, 1e-12)[..., None],
                 np.array([0.0, 1.0, 0.0]))
    # rotation taking the cylinder's y axis onto u: quaternion (e_y x u, 1 + e_y . u)
    quat = np.stack([u[..., 2], np.zeros_like(u[..., 0]), -u[..., 0], 1.0 + u[..., 1]], axis=-1)
    flipped = quat[..., 3] < 1e-9  # u = -e_y: half turn about x
    quat[flipped] = (1.0, 0.0, 0.0, 0.0)
    quat /= np.linalg.norm(quat, axis=-1, keepdims=True)
    pos = np.concatenate([points, 0.5 * (a + b)], axis=1)
    rot = np.concatenate([np.broadcast_to([0.0, 0.0, 0.0, 1.0], (K, P, 4)), quat], axis=1)
    scale = np.ones((K, 2 * P - 1, 3))
    scale[:, P:, 1] = np.maximum(length, 1e-6)
    return pos, rot, scale


def _homogeneous(pos: FloatArray, quat: FloatArray, scale: FloatArray) -> FloatArray:
    """4x4 transform from a position, an (x, y, z, w) quaternion and per-axis scales."""
    x, y, z, w = quat
    R = pin.Quaternion(w, x, y, z).toRotationMatrix()
    T = np.eye(4)
    T[:3, :3] = R * scale[None, :]
    T[:3, 3] = pos
    return T


def _draw_lines(vis: Any, playback: Playback) -> None:
    import meshcat.geometry as mg

    for k, (trace, ref) in enumerate(zip(playback.traces, playback.references, strict=True)):
        label = f"{playback.manoeuvres[k]:03d}"
        vis[f"{_PATHS}/trace/{label}"].set_object(mg.Line(
            mg.PointsGeometry(trace.T.astype(np.float32)),
            mg.LineBasicMaterial(color=TRACE_COLOR, linewidth=2)))
        if ref is not None and len(ref) > 1:
            vis[f"{_PATHS}/reference/{label}"].set_object(mg.Line(
                mg.PointsGeometry(ref.T.astype(np.float32)),
                mg.LineBasicMaterial(color=REFERENCE_COLOR, linewidth=2)))


class _PackedTrack:
    """An animation track sent as two Float32Array blobs (``times``, flat ``values``).

    Three.js' ``KeyframeTrack.parse`` accepts ``times``/``values`` arrays as well as meshcat's
    list of ``{time, value}`` keys; as typed arrays (msgpack extension 0x17, the encoding
    meshcat uses for geometry buffers) a track costs one ``tobytes`` instead of packing every
    float in Python, which is what makes long runs (thousands of frames) quick to send.
    """

    def __init__(self, name: str, jstype: str, frames: FloatArray, values: FloatArray) -> None:
        self.name, self.jstype = name, jstype
        self.frames = np.ascontiguousarray(frames, dtype=np.float32)  # (K,)
        self.values = np.ascontiguousarray(values, dtype=np.float32)  # (K, d)

    def lower(self) -> dict[str, Any]:
        import umsgpack

        return {"name": "." + self.name, "type": self.jstype,
                "times": umsgpack.Ext(0x17, self.frames.tobytes()),
                "values": umsgpack.Ext(0x17, self.values.tobytes())}


def _animation(viewer: Viewer, playback: Playback) -> Any:
    """Build the meshcat animation of the playback: one key frame per sample (fps = 1/dt)."""
    import meshcat.animation as ma

    robot = viewer._require_robot()
    if len(playback.t) < 2:
        return None
    fps = 1.0 / playback.dt
    frames = playback.t * fps
    QP = np.array([robot.pin_configuration(q) for q in playback.q])
    anim = ma.Animation(default_framerate=fps)

    def clip(path: str, tracks: dict[str, tuple[str, FloatArray]]) -> None:
        anim.clips[viewer.meshcat[path].path] = ma.AnimationClip(
            tracks={name: _PackedTrack(name, jstype, frames, v)
                    for name, (jstype, v) in tracks.items()}, fps=fps)

    viz = viewer.pinocchio_visualizer
    if viz.visual_model is not None and viz.visual_model.ngeoms:
        model, data = robot.model, viz.data
        gmodel, gdata = viz.visual_model, viz.visual_data
        G = gmodel.ngeoms
        xyzquat = np.empty((len(QP), G, 7))  # position, then quaternion (x, y, z, w)
        for k, qp in enumerate(QP):
            pin.forwardKinematics(model, data, qp)
            pin.updateGeometryPlacements(model, data, gmodel, gdata)
            for g in range(G):
                xyzquat[k, g] = pin.SE3ToXYZQUAT(gdata.oMg[g])
        for g, obj in enumerate(gmodel.geometryObjects):
            clip(viz.getViewerNodeName(obj, pin.GeometryType.VISUAL),
                 {"position": ("vector3", xyzquat[:, g, :3]),
                  "quaternion": ("quaternion", xyzquat[:, g, 3:])})
    if viewer.skeleton:
        spos, squat, sscale = _skeleton_poses(robot, QP)
        for s, name in enumerate(_skeleton_names(robot)):
            tracks = {"position": ("vector3", spos[:, s])}
            if name.startswith("link"):
                tracks["quaternion"] = ("quaternion", squat[:, s])
                tracks["scale"] = ("vector3", sscale[:, s])
            clip(f"{_SKELETON}/{name}", tracks)
    return anim


# ---------------------------------------------------------------------- entry point
def show(
    robot: Robot,
    result: Any,
    *,
    direction: int | None = None,
    viewer: Viewer | Any | None = None,
    open: bool = False,  # noqa: A002 - the name pinocchio's initViewer uses
    zmq_url: str | None = None,
    port: int | None = None,
    play: bool = True,
) -> Viewer:
    """Play ``result``'s joint trajectories on ``robot`` in a Meshcat browser viewer.

    Parameters
    ----------
    robot
        The robot the result was computed on.
    result
        Any result with joint trajectories: ``t`` (K,) [s] and ``q`` (K, n) or (N, K, n)
        (open-loop manoeuvres), optionally ``y``, ``y_d``/``reference``, ``directions``,
        ``n_steps`` (see :meth:`Playback.from_result`).
    direction
        Manoeuvre to play for results with a direction axis; ``None`` plays them all, one
        after the other.
    viewer
        Draw into this :class:`Viewer` (its scene is replaced; it is returned) or this
        ``meshcat.Visualizer`` instead of starting a server.
    open
        Open the page in the default web browser, where there is a display
        (:func:`open_in_browser`; ``handle.opened`` says whether it was).
    zmq_url
        Use the running Meshcat server at this ZeroMQ address (e.g. ``meshcat-server``'s).
    port
        Web port of the server started here (``None`` = the first free one from 7000).
    play
        Start the animation at once (else it waits at its first frame; press play).

    Returns
    -------
    Viewer
        The handle: ``.url`` is the page; ``.close()`` stops a server started here.

    Raises
    ------
    InvalidInput
        The result has no joint trajectories for this robot, ``direction`` is invalid, or
        ``viewer``, ``zmq_url`` and ``port`` are combined.
    OutputError
        The Meshcat server cannot be started or does not answer.

    Warns
    -----
    MissingGeometryWarning
        The robot's visual geometry is missing or cannot be loaded: a skeleton is drawn.

    Example
    -------
    >>> import numpy as np
    >>> from types import SimpleNamespace
    >>> from overact_pin import Robot
    >>> robot = Robot.planar_3r()
    >>> t = np.arange(101) * 0.01
    >>> q = np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3]) + np.outer(t, [1, -1, 1])
    >>> handle = show(robot, SimpleNamespace(t=t, q=q))
    >>> handle.url.startswith("http://127.0.0.1:")
    True
    >>> handle.close()
    """
    if viewer is not None and (zmq_url is not None or port is not None):
        raise InvalidInput("give either viewer or zmq_url/port, not both", name="viewer")
    if zmq_url is not None and port is not None:
        raise InvalidInput("port is for a server started here: give either zmq_url or port",
                           name="port", value=port)
    Playback.from_result(robot, result, direction)  # validate before starting anything
    if isinstance(viewer, Viewer):
        handle = viewer
    elif viewer is not None:
        handle = Viewer(viewer)
    elif zmq_url is not None:
        handle = Viewer.connect(zmq_url)
    else:
        handle = Viewer.start(port=port)
    try:
        handle.load(robot, result, direction=direction, play=play)
    except BaseException:
        if handle is not viewer:
            handle.close()
        raise
    if open:
        handle.opened = open_in_browser(handle.url)
    return handle


def open_in_browser(url: str) -> bool:
    """Open ``url`` in the desktop's web browser; return whether one was started.

    Without a display (Linux with neither ``DISPLAY`` nor ``WAYLAND_DISPLAY``, e.g. over SSH)
    nothing is started: Python's :mod:`webbrowser` would fall back to a console browser that
    takes over the terminal.
    """
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                 or os.environ.get("WAYLAND_DISPLAY")):
        return False
    try:
        return bool(webbrowser.open(url, new=2))
    except webbrowser.Error:
        return False


# ---------------------------------------------------------------------- saved runs
def find_results(folder: str | os.PathLike[str]) -> dict[str, Path]:
    """List the saved results with joint trajectories in a run folder.

    Returns ``{name: path without suffix}``: the known kinds first (``open_loop``,
    ``closed_loop``, ``kinematic``: :data:`KNOWN_RESULTS`), then any other saved result
    (``NAME.json`` + ``NAME.npz`` written by ``save``) whose fields include ``t`` and ``q``.

    Raises
    ------
    CheckpointError
        ``folder`` does not exist or is not a folder.
    """
    root = Path(folder)
    if not root.is_dir():
        raise CheckpointError(f"run folder {str(root)!r} not found", path=root)
    found: dict[str, Path] = {}
    for stem, _, _ in KNOWN_RESULTS:
        if (root / f"{stem}.json").is_file() and (root / f"{stem}.npz").is_file():
            found[stem] = root / stem
    for jpath in sorted(root.glob("*.json")):
        if jpath.stem in found or not jpath.with_suffix(".npz").is_file():
            continue
        try:
            meta = json.loads(jpath.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        fields = meta.get("fields") if isinstance(meta, dict) else None
        if isinstance(fields, dict) and "t" in fields and "q" in fields:
            found[jpath.stem] = jpath.with_suffix("")
    return found


def load_result(path: str | os.PathLike[str]) -> Any:
    """Load a saved result (``path`` with or without ``.json``) for :func:`show`.

    A result of a known kind is loaded by its class's ``load`` (:data:`KNOWN_RESULTS`); any
    other saved result (or a known one whose module is not installed) is loaded as a
    ``SimpleNamespace`` of its fields, which :func:`show` accepts all the same.

    Raises
    ------
    CheckpointError
        The files are missing or corrupted.
    """
    base = Path(path)
    if base.suffix in (".json", ".npz"):
        base = base.with_suffix("")
    try:
        kind = json.loads(base.with_suffix(".json").read_text(encoding="utf-8")).get("kind")
    except FileNotFoundError as e:
        raise CheckpointError(f"saved result {str(base)!r} not found", path=base) from e
    except (OSError, ValueError, AttributeError) as e:
        raise CheckpointError(f"saved result {str(base)!r} is corrupted: {e}", path=base) from e
    for _, module_name, class_name in KNOWN_RESULTS:
        if kind != class_name:
            continue
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as e:
            if e.name != module_name:
                raise
            break
        cls = getattr(module, class_name, None)
        if cls is not None and hasattr(cls, "load"):
            return cls.load(base)
        break
    factories: dict[str, Any] = collections.defaultdict(lambda: SimpleNamespace)
    return load_dataclass(base, factories)


def load_run(folder: str | os.PathLike[str], name: str | None = None) -> tuple[str, Any]:
    """Load the result to view from a run folder: ``(name, result)``.

    Parameters
    ----------
    folder
        A folder written by ``overact-pin tune``/``reproduce`` (or any folder of saved results),
        or one saved result (``NAME.json``, ``NAME.npz`` or the base path ``NAME``).
    name
        Which result (e.g. ``"closed_loop"``); ``None`` = the first of :func:`find_results`.

    Raises
    ------
    CheckpointError
        The folder has no viewable result.
    UnknownName
        ``name`` is not one of the folder's viewable results (the message lists them).
    """
    path = Path(folder)
    base = path.with_suffix("") if path.suffix in (".json", ".npz") else path
    if not path.is_dir() and base.with_suffix(".json").is_file():  # one saved result
        if name is not None and name != base.name:
            raise UnknownName(f"{str(path)!r} is the saved result {base.name!r}, not {name!r}",
                              name=name, valid=[base.name])
        return base.name, load_result(base)
    found = find_results(folder)
    if not found:
        known = ", ".join(f"{stem}.json" for stem, _, _ in KNOWN_RESULTS)
        raise CheckpointError(
            f"no viewable result in {str(folder)!r}: expected a saved result with joint "
            f"trajectories ({known}, or any saved result with fields t and q)",
            path=Path(folder))
    if name is None:
        name = next(iter(found))
    if name not in found:
        raise UnknownName(f"no result {name!r} in {str(folder)!r}; viewable results: "
                          f"{', '.join(found)}", name=name, valid=list(found))
    return name, load_result(found[name])


__all__ = [
    "KNOWN_RESULTS",
    "MeshcatServer",
    "MissingGeometryWarning",
    "Playback",
    "REFERENCE_COLOR",
    "TRACE_COLOR",
    "Viewer",
    "find_results",
    "load_result",
    "load_run",
    "open_in_browser",
    "show",
]
