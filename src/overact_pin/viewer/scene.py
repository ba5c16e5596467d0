"""What is drawn in the Meshcat scene: the robot (or its skeleton), the paths, the animation."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import FloatArray
from ..robot import Robot
from .playback import Playback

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


class MissingGeometryWarning(UserWarning):
    """The robot's visual geometry is missing or partly unloadable: a skeleton is drawn."""



def _failure(message: str, names: list[str]) -> str:
    """``"name (reason)"`` of a geometry Pinocchio warned it could not load."""
    found = [n for n in names if n in message]
    name = max(found, key=len) if found else "?"
    return f"{name} ({message.strip().splitlines()[-1]})"


def load_robot(vis: Any, robot: Robot) -> tuple[Any, bool]:
    """Load the robot's geometry through Pinocchio; draw a skeleton where it is missing.

    Returns Pinocchio's visualizer and whether the skeleton is drawn.
    """
    from pinocchio.visualize import MeshcatVisualizer

    # the collision model is never shown, so it is not loaded: every warning of the loading
    # below is then about a visual geometry that could not be loaded
    viz = MeshcatVisualizer(robot.model, None, robot.visual_model)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        viz.initViewer(viewer=vis)
    failed: list[str] = []
    if robot.visual_model is not None:  # (Pinocchio cannot show an empty visual model)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            viz.loadViewerModel(rootNodeName=_ROBOT)
        names = [obj.name for obj in robot.visual_model.geometryObjects]
        failed = [_failure(str(w.message), names) for w in caught
                  if issubclass(w.category, UserWarning)]
    skeleton = robot.visual_model is None or bool(failed)
    if skeleton:
        why = ("the robot has no visual model" if robot.visual_model is None
               else f"{len(failed)} visual geometr{'y' if len(failed) == 1 else 'ies'} could "
               f"not be loaded: {'; '.join(failed)}")
        warnings.warn(f"{why}; drawing a simplified skeleton of robot {robot.name!r}",
                      MissingGeometryWarning, stacklevel=4)
        draw_skeleton(vis, robot)
    return viz, skeleton


def rgba_int(rgba: Sequence[float]) -> int:
    """Return the 0xRRGGBB integer of an RGBA colour in [0, 1]."""
    return int(rgba[0] * 255) * 256**2 + int(rgba[1] * 255) * 256 + int(rgba[2] * 255)


def skeleton_names(robot: Robot) -> list[str]:
    """Return the scene names of the skeleton's joints and links."""
    points = robot.n + 1  # the actuated joints and the end effector
    return [f"joint_{k}" for k in range(points)] + [f"link_{k}" for k in range(points - 1)]


def draw_skeleton(vis: Any, robot: Robot) -> None:
    """Draw the skeleton: spheres at the joints and the end effector, cylinders between."""
    import meshcat.geometry as mg

    joint_mat = mg.MeshLambertMaterial(color=rgba_int(SKELETON_JOINT_RGBA))
    link_mat = mg.MeshLambertMaterial(color=rgba_int(SKELETON_LINK_RGBA))
    size = max(robot.reach, 1e-3)
    for name in skeleton_names(robot):
        if name.startswith("joint"):
            geometry: Any = mg.Sphere(0.025 * size)
            material = joint_mat
        else:
            geometry = mg.Cylinder(1.0, 0.012 * size)  # unit length along y, scaled per frame
            material = link_mat
        vis[f"{_SKELETON}/{name}"].set_object(geometry, material)


def skeleton_poses(robot: Robot, QP: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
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


def homogeneous(pos: FloatArray, quat: FloatArray, scale: FloatArray) -> FloatArray:
    """4x4 transform from a position, an (x, y, z, w) quaternion and per-axis scales."""
    x, y, z, w = quat
    R = pin.Quaternion(w, x, y, z).toRotationMatrix()
    T = np.eye(4)
    T[:3, :3] = R * scale[None, :]
    T[:3, 3] = pos
    return T


def draw_lines(vis: Any, playback: Playback) -> None:
    """Draw the reference paths and the end-effector traces of ``playback``."""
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


def build_animation(vis: Any, viz: Any, robot: Robot, *, skeleton: bool,
                    playback: Playback) -> Any:
    """Build the meshcat animation of the playback: one key frame per sample (fps = 1/dt)."""
    import meshcat.animation as ma

    if len(playback.t) < 2:
        return None
    fps = 1.0 / playback.dt
    frames = playback.t * fps
    QP = np.array([robot.pin_configuration(q) for q in playback.q])
    anim = ma.Animation(default_framerate=fps)

    def clip(path: str, tracks: dict[str, tuple[str, FloatArray]]) -> None:
        anim.clips[vis[path].path] = ma.AnimationClip(
            tracks={name: _PackedTrack(name, jstype, frames, v)
                    for name, (jstype, v) in tracks.items()}, fps=fps)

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
    if skeleton:
        spos, squat, sscale = skeleton_poses(robot, QP)
        for s, name in enumerate(skeleton_names(robot)):
            tracks = {"position": ("vector3", spos[:, s])}
            if name.startswith("link"):
                tracks["quaternion"] = ("quaternion", squat[:, s])
                tracks["scale"] = ("vector3", sscale[:, s])
            clip(f"{_SKELETON}/{name}", tracks)
    return anim
