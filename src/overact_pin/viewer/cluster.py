"""The CMG cluster in the viewer: bus, gimbals and rotors turning, and the momentum arrow.

What is drawn comes from Pinocchio: the free-flying spacecraft model of
:func:`~overact_pin.spacecraft.model.build_spacecraft` and the visual geometry of the same URDF
(:func:`~overact_pin.systems.cmg.pyramid_urdf`: the bus box, drawn translucent so that the
cluster inside shows, the gimbal frames and the rotor discs), placed at each frame by
``forwardKinematics`` and ``updateGeometryPlacements``. The **momentum arrow** starts at the
bus centre and shows the rotors' total momentum h = Σ_i h0 R_i(δ) s_i in the world axes
(:data:`ARROW_SCALE` metres per N·m·s): during a slew from rest the spacecraft's total momentum
H is conserved, so the arrow shows H − R J ω, the momentum the rotors hold for the turning bus.

Two kinds of results are played (:meth:`ClusterPlayback.from_result`):

- a slew (:class:`~overact_pin.spacecraft.slew.SlewResult`, saved by ``reproduce`` on the
  cluster as ``slew_30deg_<law>``, ``singular_slew_<law>``): the bus attitude and the gimbal
  angles of every sample (the bus drawn at the origin; rotor spin not drawn: a uniform disc);
- any result with joint trajectories on :meth:`Robot.cmg_pyramid
  <overact_pin.robot.Robot.cmg_pyramid>` (q = δ: the open-loop manoeuvres, a kinematic run):
  the bus held still, the gimbals turning.

Example
-------
>>> import numpy as np
>>> from types import SimpleNamespace
>>> pb = ClusterPlayback.from_result(SimpleNamespace(t=np.arange(3) * 0.1,
...                                                  q=np.zeros((3, 4))))
>>> pb.attitude.shape, pb.momentum.shape, pb.source
((3, 4), (3, 3), 'gimbal angles')
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import FloatArray
from ..exceptions import InvalidInput
from .scene import _ROOT, _PackedTrack

#: Scene folders of the cluster: Pinocchio's geometry, then the momentum arrow.
CLUSTER = f"{_ROOT}/cluster"
ARROW = f"{_ROOT}/momentum"
#: Length of the momentum arrow [m] per N·m·s of rotor momentum (h0 = 1 N·m·s per rotor: 0.3 m,
#: beyond the 0.25 m half-size of the bus; the envelope ≈ 3.2 h0: 0.96 m).
ARROW_SCALE = 0.3
#: Colour (0xRRGGBB) of the momentum arrow: magenta.
ARROW_COLOR = 0xE377C2
#: Colour (RGBA in [0, 1]) of the bus box: the URDF's grey, translucent (the cluster is inside).
BUS_RGBA = (0.7, 0.7, 0.72, 0.25)
#: Shaft radius and head length/radius of the arrow [m].
SHAFT_RADIUS, HEAD_LENGTH, HEAD_RADIUS = 0.006, 0.03, 0.015


@dataclasses.dataclass(frozen=True)
class ClusterPlayback:
    """The frames of a cluster animation.

    Attributes
    ----------
    t
        (K,) playback times [s].
    attitude
        (K, 4) bus attitude quaternions (x, y, z, w), bus → world.
    delta
        (K, 4) gimbal angles [rad].
    momentum
        (K, 3) rotor momentum h in the world axes [N·m·s].
    dt
        Sample period [s] (median step of ``t``; NaN for one sample).
    source
        ``"slew"`` or ``"gimbal angles"``.
    """

    t: FloatArray
    attitude: FloatArray
    delta: FloatArray
    momentum: FloatArray
    dt: float
    source: str

    @property
    def duration(self) -> float:
        """Length [s] of the playback."""
        return float(self.t[-1] - self.t[0])

    @classmethod
    def from_result(cls, result: Any, direction: int | None = None, *,
                    beta: float | None = None, h0: float = 1.0) -> ClusterPlayback:
        """Extract the frames of a slew or of a result with gimbal-angle trajectories.

        Parameters
        ----------
        result
            A :class:`~overact_pin.spacecraft.slew.SlewResult` (``t``, ``attitude``,
            ``delta``), or anything :meth:`~overact_pin.viewer.Playback.from_result` plays on
            :meth:`Robot.cmg_pyramid` (``t``, ``q`` (K, 4) or (N, K, 4)).
        direction
            The manoeuvre of a result with a direction axis (``None``: all, in turn).
        beta, h0
            Skew angle [rad] (default the package's) and rotor momentum [N·m·s] of h.

        Raises
        ------
        InvalidInput
            Neither kind of result, or shapes that do not fit (four gimbals).
        """
        from ..robot import Robot
        from ..systems import cmg
        from .playback import Playback

        b = cmg.DEFAULT_BETA if beta is None else float(beta)
        if all(hasattr(result, a) for a in ("t", "attitude", "delta")):
            if direction is not None:
                raise InvalidInput(f"direction = {direction} given for a slew, which has no "
                                   "direction axis: omit direction", name="direction",
                                   value=direction)
            t = np.asarray(result.t, dtype=float).reshape(-1)
            att = np.asarray(result.attitude, dtype=float)
            delta = np.asarray(result.delta, dtype=float)
            if att.shape != (t.size, 4) or delta.shape != (t.size, 4):
                raise InvalidInput(f"slew attitude {att.shape} / delta {delta.shape}, expected "
                                   f"({t.size}, 4) each", name="result", value=att.shape)
            source = "slew"
        else:
            pb = Playback.from_result(Robot.cmg_pyramid(b, h0), result, direction)
            t, delta = pb.t, pb.q
            att = np.tile([0.0, 0.0, 0.0, 1.0], (len(t), 1))
            source = "gimbal angles"
        h_body = cmg.momentum(delta, beta=b, h0=h0)
        R = np.array([pin.Quaternion(w, x, y, z).toRotationMatrix() for x, y, z, w in att])
        h_world = np.einsum("kij,kj->ki", R, h_body)
        steps = np.diff(t)
        dt = float(np.median(steps)) if steps.size else float("nan")
        return cls(t=t - t[0], attitude=att, delta=delta, momentum=h_world, dt=dt,
                   source=source)


def is_slew(result: Any) -> bool:
    """Whether ``result`` is a slew (bus attitude and gimbal angles over time)."""
    return all(hasattr(result, a) for a in ("t", "attitude", "delta"))


def arrow_poses(momentum: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray,
                                                FloatArray]:
    """Shaft and head placements of the momentum arrow for momenta (K, 3) [N·m·s], world axes.

    Returns the shaft's positions (K, 3) and scales (K, 3) (a unit-length cylinder along its
    y axis, stretched to the arrow's length minus the head), the head's positions (K, 3) and
    scales (K, 3) (shrunk with an arrow shorter than the head: nothing is drawn for h = 0),
    and the common quaternions (K, 4) (x, y, z, w) turning y onto h.
    """
    vec = ARROW_SCALE * np.asarray(momentum, dtype=float)
    length = np.linalg.norm(vec, axis=1)
    u = np.where(length[:, None] > 1e-12, vec / np.maximum(length, 1e-12)[:, None],
                 np.array([0.0, 1.0, 0.0]))
    quat = np.stack([u[:, 2], np.zeros(len(u)), -u[:, 0], 1.0 + u[:, 1]], axis=-1)
    flipped = quat[:, 3] < 1e-9  # u = −y: a half turn about x
    quat[flipped] = (1.0, 0.0, 0.0, 0.0)
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    shaft = np.maximum(length - HEAD_LENGTH, 1e-6)
    scale = np.ones((len(u), 3))
    scale[:, 1] = shaft
    head = np.clip(length / HEAD_LENGTH, 1e-6, 1.0)
    head_scale = np.repeat(head[:, None], 3, axis=1)
    shaft_pos = 0.5 * shaft[:, None] * u
    head_pos = (shaft + 0.5 * HEAD_LENGTH * head)[:, None] * u
    return shaft_pos, scale, head_pos, head_scale, quat


class ClusterScene:
    """The spacecraft's Pinocchio model and visual geometry, and how to place them.

    Parameters
    ----------
    beta
        Skew angle [rad] (default the package's).
    """

    def __init__(self, beta: float | None = None) -> None:
        from ..spacecraft import build_spacecraft
        from ..systems import cmg

        b = cmg.DEFAULT_BETA if beta is None else float(beta)
        self.spacecraft = build_spacecraft(b)
        model = self.spacecraft.model
        self.visual_model = pin.buildGeomFromUrdfString(model, cmg.pyramid_urdf(b),
                                                        pin.GeometryType.VISUAL)
        self.model = model

    def configurations(self, playback: ClusterPlayback) -> FloatArray:
        """Pinocchio configurations (K, nq) of the frames (bus at the origin, rotors at 0)."""
        sc = self.spacecraft
        return np.array([sc.configuration(attitude=a, delta=d)
                         for a, d in zip(playback.attitude, playback.delta, strict=True)])

    def draw(self, vis: Any, playback: ClusterPlayback) -> tuple[Any, Any]:
        """Load the geometry and the arrow into ``vis``; return (Pinocchio viz, animation)."""
        import meshcat.animation as ma
        import meshcat.geometry as mg
        from pinocchio.visualize import MeshcatVisualizer

        viz = MeshcatVisualizer(self.model, None, self.visual_model)
        viz.initViewer(viewer=vis)
        viz.loadViewerModel(rootNodeName=CLUSTER)
        for obj in self.visual_model.geometryObjects:
            if obj.name.startswith("bus"):
                vis[viz.getViewerNodeName(obj, pin.GeometryType.VISUAL)].set_property(
                    "color", list(BUS_RGBA))
        material = mg.MeshLambertMaterial(color=ARROW_COLOR)
        vis[f"{ARROW}/shaft"].set_object(mg.Cylinder(1.0, SHAFT_RADIUS), material)
        vis[f"{ARROW}/head"].set_object(
            mg.Cylinder(HEAD_LENGTH, radiusTop=0.0, radiusBottom=HEAD_RADIUS), material)
        QP = self.configurations(playback)
        self.pose(vis, viz, QP[0], playback.momentum[0])
        if len(playback.t) < 2:
            return viz, None
        fps = 1.0 / playback.dt
        frames = playback.t * fps
        anim = ma.Animation(default_framerate=fps)

        def clip(path: str, tracks: dict[str, tuple[str, FloatArray]]) -> None:
            anim.clips[vis[path].path] = ma.AnimationClip(
                tracks={name: _PackedTrack(name, jstype, frames, v)
                        for name, (jstype, v) in tracks.items()}, fps=fps)

        data, gdata = viz.data, viz.visual_data
        G = self.visual_model.ngeoms
        xyzquat = np.empty((len(QP), G, 7))
        for k, qp in enumerate(QP):
            pin.forwardKinematics(self.model, data, qp)
            pin.updateGeometryPlacements(self.model, data, self.visual_model, gdata)
            for g in range(G):
                xyzquat[k, g] = pin.SE3ToXYZQUAT(gdata.oMg[g])
        for g, obj in enumerate(self.visual_model.geometryObjects):
            clip(viz.getViewerNodeName(obj, pin.GeometryType.VISUAL),
                 {"position": ("vector3", xyzquat[:, g, :3]),
                  "quaternion": ("quaternion", xyzquat[:, g, 3:])})
        shaft_pos, scale, head_pos, head_scale, quat = arrow_poses(playback.momentum)
        clip(f"{ARROW}/shaft", {"position": ("vector3", shaft_pos),
                                "quaternion": ("quaternion", quat),
                                "scale": ("vector3", scale)})
        clip(f"{ARROW}/head", {"position": ("vector3", head_pos),
                               "quaternion": ("quaternion", quat),
                               "scale": ("vector3", head_scale)})
        return viz, anim

    def pose(self, vis: Any, viz: Any, qp: FloatArray, momentum: FloatArray) -> None:
        """Show one frame still: the model at ``qp`` and the arrow of ``momentum`` (3,)."""
        from .scene import homogeneous

        viz.display(qp)
        shaft_pos, scale, head_pos, head_scale, quat = arrow_poses(np.asarray(momentum)[None])
        vis[f"{ARROW}/shaft"].set_transform(homogeneous(shaft_pos[0], quat[0], scale[0]))
        vis[f"{ARROW}/head"].set_transform(homogeneous(head_pos[0], quat[0], head_scale[0]))


__all__ = ["ARROW", "ARROW_COLOR", "ARROW_SCALE", "BUS_RGBA", "CLUSTER", "ClusterPlayback",
           "ClusterScene", "arrow_poses", "is_slew"]
