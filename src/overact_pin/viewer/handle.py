"""The live viewer handle (:class:`Viewer`) and the :func:`show` entry point."""

from __future__ import annotations

import os
import sys
import webbrowser
from collections.abc import Sequence
from typing import Any

import numpy as np

from .._validation import FloatArray
from ..exceptions import InvalidInput
from ..robot import Robot
from .cluster import ClusterPlayback, ClusterScene, is_slew
from .playback import Playback, to_world
from .scene import (
    _ROOT,
    _SKELETON,
    build_animation,
    draw_lines,
    homogeneous,
    load_robot,
    skeleton_names,
    skeleton_poses,
)
from .server import MeshcatServer, connect, server_errors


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
    cluster_playback
        The :class:`~overact_pin.viewer.cluster.ClusterPlayback` shown by
        :meth:`load_cluster` (``None`` otherwise).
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
        self.cluster_playback: ClusterPlayback | None = None
        self._animation: Any = None

    # -------------------------------------------------------------- construction
    @classmethod
    def start(cls, *, port: int | None = None) -> Viewer:
        """Start a new loopback :class:`MeshcatServer` and return a viewer that owns it."""
        server = MeshcatServer(port)
        try:
            return cls(connect(server.zmq_url), server=server, owns_connection=True)
        except BaseException:
            server.close()
            raise

    @classmethod
    def connect(cls, zmq_url: str) -> Viewer:
        """Return a viewer on a running Meshcat server (e.g. ``meshcat-server``'s), not owned."""
        return cls(connect(zmq_url), owns_connection=True)

    # -------------------------------------------------------------- drawing
    def load(self, robot: Robot, result: Any, *, direction: int | None = None,
             play: bool = True) -> Viewer:
        """Draw ``robot`` and ``result`` (replacing what was shown) and start the animation.

        Parameters
        ----------
        robot
            The robot: its ``visual_model`` is drawn (the collision model is not loaded).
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
        with server_errors():
            self.meshcat[_ROOT].delete()
            self.robot, self.playback, self.cluster_playback = robot, playback, None
            self.pinocchio_visualizer, self.skeleton = load_robot(self.meshcat, robot)
            draw_lines(self.meshcat, playback)
            self._pose(playback.q[0])
            self._animation = build_animation(self.meshcat, self.pinocchio_visualizer, robot,
                                              skeleton=self.skeleton, playback=playback)
            self._aim_camera(playback)
            if self._animation is not None:
                self.meshcat.set_animation(self._animation, play=play, repetitions=1)
            else:
                self._clear_animation()
        return self

    def load_cluster(self, result: Any, *, direction: int | None = None, play: bool = True,
                     beta: float | None = None, h0: float = 1.0) -> Viewer:
        """Draw the CMG spacecraft playing ``result`` (a slew, or gimbal-angle trajectories).

        The bus, gimbals and rotors of the spacecraft's Pinocchio model and the momentum
        arrow (:mod:`~overact_pin.viewer.cluster`), replacing what was shown.

        Parameters
        ----------
        result
            A :class:`~overact_pin.spacecraft.slew.SlewResult` (bus attitude and gimbals), or
            a result with ``t``, ``q`` on :meth:`Robot.cmg_pyramid` (gimbals, bus still).
        direction
            The manoeuvre of a result with a direction axis (``None``: all, in turn).
        play
            Start playing at once.
        beta, h0
            Skew angle [rad] and rotor momentum [N·m·s] (of the arrow).

        Returns
        -------
        Viewer
            ``self``.
        """
        playback = ClusterPlayback.from_result(result, direction, beta=beta, h0=h0)
        scene = ClusterScene(beta)
        with server_errors():
            self.meshcat[_ROOT].delete()
            self.robot, self.playback, self.cluster_playback = None, None, playback
            self.skeleton = False
            self.pinocchio_visualizer, self._animation = scene.draw(self.meshcat, playback)
            self.set_camera((0.9, -0.9, 0.7))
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
        with server_errors():
            self._clear_animation()
            self._pose(np.asarray(q, dtype=float), qv)

    def play(self) -> None:
        """Restart the animation from its first frame."""
        if self.cluster_playback is None:
            self._require_robot()
        if self._animation is not None:
            with server_errors():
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
        with server_errors():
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
        with server_errors():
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
        if self.cluster_playback is not None:
            what = f"CMG cluster ({self.cluster_playback.source}), " \
                   f"{len(self.cluster_playback.t)} frames"
        return f"Viewer({self.url!r}, {what})"

    # -------------------------------------------------------------- internals
    def _require_robot(self) -> Robot:
        if self.robot is None:
            if self.cluster_playback is not None:
                raise InvalidInput("this viewer shows the CMG cluster (load_cluster): a robot "
                                   "configuration cannot be displayed; call load(robot, "
                                   "result) first", name="robot")
            raise InvalidInput("nothing is shown yet: call load(robot, result) first",
                               name="robot")
        return self.robot

    def _pose(self, q: FloatArray, qv: FloatArray | None = None) -> None:
        robot = self._require_robot()
        qv = robot.pin_configuration(q) if qv is None else qv
        if self.pinocchio_visualizer.visual_model is not None:
            self.pinocchio_visualizer.display(qv)
        if self.skeleton:
            pos, quat, scale = skeleton_poses(robot, qv[None])
            for k, name in enumerate(skeleton_names(robot)):
                self.meshcat[f"{_SKELETON}/{name}"].set_transform(
                    homogeneous(pos[0, k], quat[0, k], scale[0, k]))

    def _clear_animation(self) -> None:
        import meshcat.animation as ma

        self.meshcat.set_animation(ma.Animation(), play=False)

    def _aim_camera(self, playback: Playback) -> None:
        robot = self._require_robot()
        points = np.vstack([*playback.traces, to_world(robot, robot.base_output[None])])
        lo, hi = points.min(axis=0), points.max(axis=0)
        centre = 0.5 * (lo + hi)
        radius = max(0.5 * float(np.max(hi - lo)), 0.5 * robot.reach)
        if hi[2] - lo[2] < 1e-9:  # a planar motion (z = 0): look from above
            self.set_camera(centre + np.array([0.0, -0.01, 2.2]) * radius, centre)
        else:
            self.set_camera(centre + np.array([1.6, -1.6, 1.2]) * radius, centre)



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
    _check_server_options(viewer, zmq_url, port)
    if is_slew(result) or getattr(robot, "name", None) == "cmg_pyramid":
        return show_cluster(result, direction=direction, viewer=viewer, open=open,
                            zmq_url=zmq_url, port=port, play=play)
    Playback.from_result(robot, result, direction)  # validate before starting anything
    return _show(lambda h: h.load(robot, result, direction=direction, play=play), viewer=viewer,
                 open=open, zmq_url=zmq_url, port=port)


def show_cluster(
    result: Any,
    *,
    direction: int | None = None,
    viewer: Viewer | Any | None = None,
    open: bool = False,  # noqa: A002 - as show()
    zmq_url: str | None = None,
    port: int | None = None,
    play: bool = True,
) -> Viewer:
    """Play a slew (bus attitude and gimbals) or gimbal-angle trajectories of the CMG cluster.

    The spacecraft's bus, gimbals and rotors (Pinocchio's model and geometry) and the
    momentum arrow (:mod:`~overact_pin.viewer.cluster`); :func:`show` calls this for a slew
    or for a result on :meth:`Robot.cmg_pyramid`. Options as :func:`show`.

    Example
    -------
    >>> from overact_pin.spacecraft import PseudoInverse, Slew, build_spacecraft, simulate_slew
    >>> res = simulate_slew(build_spacecraft(), PseudoInverse(), Slew([0, 0, 1], 0.1),
    ...                     duration=0.2)
    >>> with show_cluster(res) as viewer:
    ...     viewer.cluster_playback.source
    'slew'
    """
    _check_server_options(viewer, zmq_url, port)
    ClusterPlayback.from_result(result, direction)  # validate before starting anything
    return _show(lambda h: h.load_cluster(result, direction=direction, play=play),
                 viewer=viewer, open=open, zmq_url=zmq_url, port=port)


def _check_server_options(viewer: Any, zmq_url: str | None, port: int | None) -> None:
    if viewer is not None and (zmq_url is not None or port is not None):
        raise InvalidInput("give either viewer or zmq_url/port, not both", name="viewer")
    if zmq_url is not None and port is not None:
        raise InvalidInput("port is for a server started here: give either zmq_url or port",
                           name="port", value=port)


def _show(load: Any, *, viewer: Viewer | Any | None, open: bool,  # noqa: A002
          zmq_url: str | None, port: int | None) -> Viewer:
    """Get the handle (given, connected or started), ``load(handle)``, open the page."""
    if isinstance(viewer, Viewer):
        handle = viewer
    elif viewer is not None:
        handle = Viewer(viewer)
    elif zmq_url is not None:
        handle = Viewer.connect(zmq_url)
    else:
        handle = Viewer.start(port=port)
    try:
        load(handle)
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
