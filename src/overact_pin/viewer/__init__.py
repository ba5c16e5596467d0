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

Modules, one concept each: :mod:`~overact_pin.viewer.playback` (what is played, from a
result), :mod:`~overact_pin.viewer.server` (the loopback server and the connection),
:mod:`~overact_pin.viewer.scene` (robot, skeleton, paths, animation),
:mod:`~overact_pin.viewer.handle` (:class:`Viewer`, :func:`show`),
:mod:`~overact_pin.viewer.cluster` (the CMG spacecraft: bus, gimbals, rotors and the momentum
arrow; :func:`show_cluster`, used by :func:`show` for slews and results on the cluster) and
:mod:`~overact_pin.viewer.results` (saved results of a run folder). Only public APIs of meshcat
and Pinocchio are used (meshcat's own server app, its ``Visualizer`` constructor, Pinocchio's
``loadViewerModel``).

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

from .cluster import ClusterPlayback
from .handle import Viewer, open_in_browser, show, show_cluster
from .playback import Playback
from .results import KNOWN_RESULTS, find_results, load_result, load_run
from .scene import (
    REFERENCE_COLOR,
    SKELETON_JOINT_RGBA,
    SKELETON_LINK_RGBA,
    TRACE_COLOR,
    MissingGeometryWarning,
)
from .server import SERVER_TIMEOUT, MeshcatServer

__all__ = [
    "ClusterPlayback",
    "KNOWN_RESULTS",
    "REFERENCE_COLOR",
    "SERVER_TIMEOUT",
    "SKELETON_JOINT_RGBA",
    "SKELETON_LINK_RGBA",
    "TRACE_COLOR",
    "MeshcatServer",
    "MissingGeometryWarning",
    "Playback",
    "Viewer",
    "find_results",
    "load_result",
    "load_run",
    "open_in_browser",
    "show",
    "show_cluster",
]
