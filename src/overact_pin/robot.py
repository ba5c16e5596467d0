"""The one robot interface of overact_pin: a Pinocchio model seen through ``y, J, T, M, C``.

Every stage (allocators, simulations, tuning, identification, validation) asks a :class:`Robot`
for the controlled output ``y = h(q)``, its Jacobian ``J``, its kinematic Hessian ``T`` and the
rigid-body dynamics ``M, C``; none of them touches Pinocchio. A robot is swapped by constructing
another :class:`Robot`.

Conventions
-----------
- ``q`` (n,) [rad or m] holds one coordinate per actuated joint, in chain order: plain angles for
  revolute *and* continuous joints (a continuous joint's Pinocchio ``(cos, sin)`` pair is built
  internally), displacements for prismatic joints. ``v`` (n,) are the joint rates.
- The output is the linear part of the end-effector frame's position, expressed in the world
  axes with the frame's origin as reference point (Pinocchio's ``LOCAL_WORLD_ALIGNED``), reduced
  to the selected rows: ``"xy"`` = rows (0, 1), m = 2; ``"position"`` = rows (0, 1, 2), m = 3; or
  an explicit list of rows.
- Actuated joints are the joints that move the end-effector frame (its support chain). Every other
  joint (a gripper's fingers, another branch) is locked at its neutral position with Pinocchio's
  ``buildReducedModel``; its bodies stay in the dynamics, rigidly attached.
- ``H[i, j, k] = ∂²y_i / ∂q_j ∂q_k`` (m, n, n), symmetric in (j, k).

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot
>>> robot = Robot.planar_3r()
>>> robot.n, robot.m, robot.reach
(3, 2, 1.2)
>>> q0 = np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3])
>>> y, J, H = robot.kinematics(q0)
>>> np.round(J, 4).tolist()
[[0.0, 0.2, -0.2], [0.0, 0.3464, 0.3464]]
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pinocchio as pin

from ._validation import FloatArray, as_array, as_vector
from .exceptions import InvalidInput, RobotFileNotFound, RobotModelError, UnknownName

OutputSpec = Literal["xy", "position"] | Sequence[int]

#: Output selections by name: rows of the frame's linear (position) part.
OUTPUT_ROWS: dict[str, tuple[int, ...]] = {"xy": (0, 1), "position": (0, 1, 2)}

_REVOLUTE = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}
_PRISMATIC = {"JointModelPX": 0, "JointModelPY": 1, "JointModelPZ": 2}
_CONTINUOUS = {"JointModelRUBX": 0, "JointModelRUBY": 1, "JointModelRUBZ": 2}
_UNALIGNED = {
    "JointModelRevoluteUnaligned": "revolute",
    "JointModelPrismaticUnaligned": "prismatic",
    "JointModelRevoluteUnboundedUnaligned": "continuous",
}


def _urdf_dir() -> Path:
    """Folder of the URDF files shipped with the package (inside the wheel)."""
    shipped = resources.files("overact_pin").joinpath("urdf")
    if shipped.is_dir():
        return Path(str(shipped))
    # Editable (development) install: the wheel's force-included copy does not exist; the
    # repository's top-level urdf/ folder is the source of truth.
    return Path(__file__).resolve().parents[2] / "urdf"


def shipped_urdf(name: str) -> Path:
    """Path of a URDF shipped with overact_pin, e.g. ``shipped_urdf("planar_3r")``."""
    folder = _urdf_dir()
    path = folder / f"{name}.urdf"
    if not path.is_file():
        names = sorted(p.stem for p in folder.glob("*.urdf"))
        raise UnknownName(
            f"no shipped URDF named {name!r}; shipped robots: {', '.join(names)}",
            name=name,
            valid=names,
        )
    return path


@dataclass(frozen=True)
class _Joint:
    """One actuated joint: kind, axis in its own frame, indices in Pinocchio's q and v."""

    name: str
    kind: str  # "revolute" | "continuous" | "prismatic"
    axis: FloatArray  # (3,) unit axis in the joint frame
    idx_q: int
    idx_v: int
    placement_rotation: FloatArray  # (3, 3) parent joint frame -> this joint frame (at q = 0)
    placement_translation: FloatArray  # (3,)


class Robot:
    """A fixed-base robot with an end-effector output, backed by a Pinocchio model.

    Use the constructors :meth:`planar_3r`, :meth:`from_urdf` and
    :meth:`from_example_robot_data` rather than ``__init__``.

    Parameters
    ----------
    model
        Pinocchio model (fixed base, one actuated joint per coordinate after reduction).
    ee_frame
        Name of the end-effector frame.
    output
        ``"xy"``, ``"position"`` or a sequence of row indices in {0, 1, 2} of the frame's
        world-aligned position.
    visual_model, collision_model
        Optional Pinocchio geometry models (used by the viewer only).
    name
        A label for reports.
    source
        How to rebuild this robot (used for pickling to worker processes).
    """

    def __init__(
        self,
        model: pin.Model,
        ee_frame: str,
        output: OutputSpec = "position",
        *,
        visual_model: pin.GeometryModel | None = None,
        collision_model: pin.GeometryModel | None = None,
        name: str | None = None,
        source: tuple[str, dict[str, Any]] | None = None,
    ) -> None:
        self.model = model
        self.data = model.createData()
        self.visual_model = visual_model
        self.collision_model = collision_model
        self.name = name or model.name
        self._source = source
        if not model.existFrame(ee_frame):
            frames = [f.name for f in model.frames if f.name != "universe"]
            raise UnknownName(
                f"end-effector frame {ee_frame!r} does not exist; frames: {', '.join(frames)}",
                name=ee_frame,
                valid=frames,
            )
        self.ee_frame = ee_frame
        self.frame_id = int(model.getFrameId(ee_frame))
        self.rows = _output_rows(output)
        self.output_name = output if isinstance(output, str) else "rows" + str(list(self.rows))
        self._joints = _actuated_joints(model)
        self._check_chain()
        self._identity_q = all(j.kind != "continuous" for j in self._joints) and model.nq == len(
            self._joints
        )
        self._rows_idx = np.asarray(self.rows, dtype=np.intp)
        self._nv = model.nv
        # world placement of the first actuated joint's parent (fixed bodies before the chain)
        root = model.createData()
        pin.forwardKinematics(model, root, pin.neutral(model))
        parent = model.parents[self._joint_ids[0]]
        self._chain_root = (np.array(root.oMi[parent].rotation),
                            np.array(root.oMi[parent].translation))

    # ------------------------------------------------------------------ constructors
    @classmethod
    def planar_3r(cls) -> Robot:
        """The paper's planar arm: 3 revolute joints about z, links 0.4 m, output ``"xy"``.

        Loaded from the URDF shipped inside the package (``importlib.resources``).
        """
        path = shipped_urdf("planar_3r")
        robot = cls.from_urdf(path, "ee", output="xy")
        robot.name = "planar_3r"
        return robot

    @classmethod
    def from_urdf(
        cls,
        urdf: str | os.PathLike[str],
        ee_frame: str,
        output: OutputSpec = "position",
        *,
        package_dirs: Sequence[str | os.PathLike[str]] | None = None,
        load_geometry: bool = True,
    ) -> Robot:
        """Build a robot from a URDF file path or a URDF XML string.

        Parameters
        ----------
        urdf
            Path of a ``.urdf`` file, or the XML text itself (anything starting with ``<``).
        ee_frame
            Name of the end-effector frame (a link or a joint of the URDF).
        output
            ``"xy"`` (m = 2), ``"position"`` (m = 3) or explicit rows of the frame position.
        package_dirs
            Folders searched for ``package://`` meshes (visual geometry only).
        load_geometry
            Load visual/collision geometry for the viewer; a missing mesh is a warning and the
            robot is still built without it.

        Raises
        ------
        RobotFileNotFound
            The file does not exist.
        RobotModelError
            Malformed XML, floating base, or an unsupported joint type.
        UnknownName
            ``ee_frame`` is not a frame of the model (the message lists the frames).
        """
        text, path = _read_urdf(urdf)
        try:
            model = pin.buildModelFromXML(text)
        except (RuntimeError, ValueError) as e:
            where = f"{str(path)!r}" if path else "the URDF string"
            raise RobotModelError(f"cannot parse {where} as URDF: {e}", path=path) from e
        _check_joint_types(model)
        visual = collision = None
        dirs = [str(d) for d in (package_dirs or [])]
        if path is not None:
            dirs.append(str(Path(path).parent))
        if load_geometry:
            visual, collision = _load_geometry(model, text, dirs)
        model, visual, collision = _reduce_to_chain(model, ee_frame, visual, collision)
        source = (
            "urdf",
            {
                "urdf": text,
                "ee_frame": ee_frame,
                "output": output,
                "package_dirs": dirs,
                "load_geometry": load_geometry,
            },
        )
        name = Path(path).stem if path else model.name
        return cls(model, ee_frame, output, visual_model=visual, collision_model=collision,
                   name=name, source=source)

    @classmethod
    def from_example_robot_data(
        cls, name: str, ee_frame: str, output: OutputSpec = "position"
    ) -> Robot:
        """Load a robot shipped by ``example-robot-data-loaders`` (offline), e.g. ``"panda"``.

        Joints outside the end-effector's chain (e.g. Panda's fingers) are locked at neutral.
        """
        try:
            import example_robot_data as erd
        except ImportError as e:  # pragma: no cover - a declared dependency
            raise RobotModelError(
                "example-robot-data-loaders is not installed: pip install "
                "example-robot-data-loaders",
                name=name,
            ) from e
        valid = sorted(erd.robots_loader.ROBOTS)
        if name not in valid:
            raise UnknownName(
                f"example-robot-data has no robot {name!r}; available: {', '.join(valid)}",
                name=name,
                valid=valid,
            )
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                wrapper = erd.load(name)
        except Exception as e:  # noqa: BLE001 - loader raises various types
            raise RobotModelError(f"example-robot-data could not load {name!r}: {e}",
                                  name=name) from e
        model = wrapper.model
        _check_joint_types(model)
        model, visual, collision = _reduce_to_chain(
            model, ee_frame, wrapper.visual_model, wrapper.collision_model
        )
        source = ("erd", {"name": name, "ee_frame": ee_frame, "output": output})
        return cls(model, ee_frame, output, visual_model=visual, collision_model=collision,
                   name=name, source=source)

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickle by rebuilding from the source description (for worker processes)."""
        if self._source is None:
            raise TypeError("this Robot was built from a bare Pinocchio model and cannot be pickled")
        return (_rebuild, (self._source, self.name, self._inertia_scale))

    _inertia_scale: tuple[float, ...] | None = None

    def with_inertia_scale(self, scale: Sequence[float] | FloatArray) -> Robot:
        """A copy whose body masses and inertias are multiplied by ``scale`` (n,) (one per link).

        ``scale[i]`` multiplies the mass and rotational inertia of the body moved by actuated
        joint ``i`` (centre of mass unchanged): ``1 + relative_error``. Used for the low-level
        controller's model Ĉ with a parametric error.
        """
        s = as_vector(scale, "scale", self.n)
        if np.any(s <= 0):
            raise InvalidInput(f"scale = {s!r}, expected every entry > 0", name="scale", value=s)
        model = self.model.copy()
        for i, j in enumerate(self._joint_ids):
            inertia = model.inertias[j]
            model.inertias[j] = pin.Inertia(
                inertia.mass * s[i], inertia.lever.copy(), inertia.inertia * s[i]
            )
        robot = Robot(model, self.ee_frame, self.rows, visual_model=self.visual_model,
                      collision_model=self.collision_model, name=self.name, source=self._source)
        robot._inertia_scale = tuple(float(x) for x in s)
        return robot

    # ------------------------------------------------------------------ properties
    @property
    def n(self) -> int:
        """Number of actuated joints."""
        return len(self._joints)

    @property
    def m(self) -> int:
        """Number of controlled outputs."""
        return len(self.rows)

    @property
    def joint_names(self) -> list[str]:
        """Names of the actuated joints, in the order of ``q``."""
        return [j.name for j in self._joints]

    @property
    def joint_kinds(self) -> list[str]:
        """``"revolute"``, ``"continuous"`` or ``"prismatic"`` per actuated joint."""
        return [j.kind for j in self._joints]

    @property
    def q_limits(self) -> FloatArray:
        """Joint limits (n, 2) [rad or m], ``[lower, upper]``; ±inf for continuous joints."""
        lim = np.empty((self.n, 2))
        for i, j in enumerate(self._joints):
            if j.kind == "continuous":
                lim[i] = (-np.inf, np.inf)
            else:
                lim[i] = (self.model.lowerPositionLimit[j.idx_q],
                          self.model.upperPositionLimit[j.idx_q])
        return lim

    @property
    def velocity_limits(self) -> FloatArray:
        """Joint rate limits (n,) [rad/s or m/s] from the URDF (inf where not given)."""
        vl = np.array([self.model.velocityLimit[j.idx_v] for j in self._joints], dtype=float)
        vl[~(vl > 0)] = np.inf
        return vl

    @property
    def reach(self) -> float:
        """Upper bound [m] of the output's distance from :attr:`base_output`.

        The sum of the lengths of the chain's links (joint-to-joint offsets, then the joint-to-
        end-effector offset) plus the largest stroke of each prismatic joint.
        """
        total = sum(float(np.linalg.norm(j.placement_translation)) for j in self._joints[1:])
        total += float(np.linalg.norm(self.model.frames[self.frame_id].placement.translation))
        for j in self._joints:
            if j.kind == "prismatic":
                lo, hi = self.model.lowerPositionLimit[j.idx_q], self.model.upperPositionLimit[
                    j.idx_q]
                stroke = max(abs(lo), abs(hi))
                total += float(stroke) if np.isfinite(stroke) else 0.0
        return round(total, 12)

    @property
    def base_output(self) -> FloatArray:
        """Output-space position (m,) [m] of the first actuated joint (the arm's base)."""
        data = self.model.createData()
        pin.forwardKinematics(self.model, data, pin.neutral(self.model))
        return np.array(data.oMi[self._joint_ids[0]].translation)[self._rows_idx]

    @property
    def neutral(self) -> FloatArray:
        """The zero configuration (n,)."""
        return np.zeros(self.n)

    def __repr__(self) -> str:
        return (f"Robot({self.name!r}, n={self.n}, m={self.m}, ee_frame={self.ee_frame!r}, "
                f"output={self.output_name!r}, reach={self.reach:.4g} m)")

    def summary(self) -> str:
        """A multi-line human-readable description of the robot."""
        lines = [repr(self), f"  joints: {', '.join(self.joint_names)}",
                 f"  kinds: {', '.join(self.joint_kinds)}",
                 f"  total mass: {sum(i.mass for i in self.model.inertias):.4g} kg"]
        return "\n".join(lines)

    # ------------------------------------------------------------------ conversions
    @property
    def _joint_ids(self) -> list[int]:
        return [int(self.model.getJointId(j.name)) for j in self._joints]

    def _pin_q(self, q: FloatArray) -> FloatArray:
        """Plain coordinates (n,) -> Pinocchio configuration (nq,)."""
        if self._identity_q:
            return q
        qp = np.empty(self.model.nq)
        for i, j in enumerate(self._joints):
            if j.kind == "continuous":
                qp[j.idx_q] = np.cos(q[i])
                qp[j.idx_q + 1] = np.sin(q[i])
            else:
                qp[j.idx_q] = q[i]
        return qp

    def pin_configuration(self, q: FloatArray) -> FloatArray:
        """Pinocchio configuration vector (nq,) for the plain coordinates ``q`` (n,)."""
        return self._pin_q(self._q(q))

    def _q(self, q: Any) -> FloatArray:
        return as_vector(q, "q", self.n)

    def _v(self, v: Any, name: str = "v") -> FloatArray:
        return as_vector(v, name, self.n)

    # ------------------------------------------------------------------ kinematics
    def output(self, q: Any) -> FloatArray:
        """Controlled output y = h(q) (m,) [m]."""
        qp = self._pin_q(self._q(q))
        pin.framesForwardKinematics(self.model, self.data, qp)
        return self.data.oMf[self.frame_id].translation[self._rows_idx]

    def jacobian(self, q: Any) -> FloatArray:
        """Output Jacobian J = ∂h/∂q (m, n)."""
        qp = self._pin_q(self._q(q))
        pin.computeJointJacobians(self.model, self.data, qp)
        J6 = pin.getFrameJacobian(self.model, self.data, self.frame_id, pin.LOCAL_WORLD_ALIGNED)
        return J6[self._rows_idx]

    def hessian(self, q: Any) -> FloatArray:
        """Kinematic Hessian H[i, j, k] = ∂²y_i/∂q_j∂q_k (m, n, n)."""
        return self.kinematics(q)[2]

    def kinematics(self, q: Any) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(y (m,), J (m, n), H (m, n, n))`` at ``q``, from one Pinocchio pass.

        This is the allocators' hot path: one forward pass computes the joint Jacobians, then
        the frame Jacobian and the frame kinematic Hessian are read from it.
        """
        qp = self._pin_q(self._q(q))
        model, data, fid, rows = self.model, self.data, self.frame_id, self._rows_idx
        pin.computeJointJacobians(model, data, qp)
        pin.computeJointKinematicHessians(model, data)
        J6 = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        H6 = pin.getFrameKinematicHessian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        # Pinocchio's (6, nv, nv) tensor is column-major in memory: re-read it in Fortran order
        # so that H[:, j, k] = ∂J[:, j]/∂q_k (checked against finite differences in the tests).
        nv = self._nv
        H = H6.reshape(-1).reshape((6, nv, nv), order="F")[rows]
        # y: the frame's position from the joint placement computed by the same pass
        joint = model.frames[fid].parentJoint
        y = data.oMi[joint].act(model.frames[fid].placement.translation)[rows]
        return y, J6[rows], H

    def kinematics_batch(
        self, Q: Any
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Batched ``(Y (B, m), J (B, m, n), H (B, m, n, n))`` for configurations ``Q`` (B, n).

        Pure numpy over the batch (one loop over the n joints, none over configurations), for
        the lock-step manoeuvre simulations. Uses the serial-chain closed forms, for revolute
        joint k: ∂J_j/∂q_k = a_min(j,k) × J_max(j,k) (position output), 0 for a prismatic
        ``min(j, k)``; equal to :meth:`kinematics` to round-off (tested).
        """
        Q = as_array(Q, "Q", (None, self.n))
        B = Q.shape[0]
        # placement of the first actuated joint's parent (fixed bodies before it)
        R = np.broadcast_to(self._chain_root[0], (B, 3, 3))
        p = np.broadcast_to(self._chain_root[1], (B, 3))
        axes = np.empty((B, self.n, 3))
        origins = np.empty((B, self.n, 3))
        for i, j in enumerate(self._joints):
            p = p + R @ j.placement_translation
            R = R @ j.placement_rotation
            a = R @ j.axis  # (B, 3) world axis
            axes[:, i] = a
            origins[:, i] = p
            if j.kind == "prismatic":
                p = p + a * Q[:, i : i + 1]
            else:
                R = R @ _rodrigues(j.axis, Q[:, i])
        frame = self.model.frames[self.frame_id].placement
        pe = p + R @ np.asarray(frame.translation)
        revolute = np.array([j.kind != "prismatic" for j in self._joints])
        Jfull = np.where(
            revolute[None, :, None], np.cross(axes, pe[:, None, :] - origins), axes
        )  # (B, n, 3): column j
        # H[:, :, j, k] = a_min × J_max for revolute min(j, k)
        n = self.n
        jj, kk = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
        lo, hi = np.minimum(jj, kk), np.maximum(jj, kk)
        Hfull = np.cross(axes[:, lo], Jfull[:, hi])  # (B, n, n, 3)
        Hfull = Hfull * revolute[lo][None, :, :, None]
        rows = self._rows_idx
        Y = pe[:, rows]
        J = np.swapaxes(Jfull, 1, 2)[:, rows]
        H = np.moveaxis(Hfull, 3, 1)[:, rows]
        return Y, J, H

    # ------------------------------------------------------------------ dynamics
    def mass_matrix(self, q: Any) -> FloatArray:
        """Joint-space mass matrix M(q) (n, n) [kg m²], symmetric positive definite."""
        qp = self._pin_q(self._q(q))
        M = pin.crba(self.model, self.data, qp)
        return np.triu(M) + np.triu(M, 1).T

    def nonlinear_effects(self, q: Any, v: Any) -> FloatArray:
        """Coriolis, centrifugal and gravity torques C(q, v) v + g(q) (n,) [N m]."""
        qp = self._pin_q(self._q(q))
        return pin.nonLinearEffects(self.model, self.data, qp, self._v(v)).copy()

    def coriolis_matrix(self, q: Any, v: Any) -> FloatArray:
        """Coriolis matrix C(q, v) (n, n) with Ṁ − 2C skew-symmetric."""
        qp = self._pin_q(self._q(q))
        return pin.computeCoriolisMatrix(self.model, self.data, qp, self._v(v)).copy()

    def gravity(self, q: Any) -> FloatArray:
        """Generalised gravity torques g(q) (n,) [N m] (zero for the horizontal planar arm)."""
        qp = self._pin_q(self._q(q))
        return pin.computeGeneralizedGravity(self.model, self.data, qp).copy()

    def forward_dynamics(self, q: Any, v: Any, tau: Any) -> FloatArray:
        """Joint accelerations q̈ = M⁻¹(τ − C v − g) (n,) (Pinocchio's ABA)."""
        qp = self._pin_q(self._q(q))
        return pin.aba(self.model, self.data, qp, self._v(v), self._v(tau, "tau")).copy()

    def inverse_dynamics(self, q: Any, v: Any, a: Any) -> FloatArray:
        """Joint torques τ = M a + C v + g (n,) (Pinocchio's RNEA)."""
        qp = self._pin_q(self._q(q))
        return pin.rnea(self.model, self.data, qp, self._v(v), self._v(a, "a")).copy()

    # ------------------------------------------------------------------ helpers
    def manipulability(self, q: Any) -> float:
        """Yoshikawa manipulability √det(J Jᵀ) at ``q``."""
        J = self.jacobian(q)
        return float(np.sqrt(max(np.linalg.det(J @ J.T), 0.0)))

    def _check_chain(self) -> None:
        support = set(self.model.supports[self.model.frames[self.frame_id].parentJoint])
        outside = [j.name for j, jid in zip(self._joints, self._joint_ids, strict=True)
                   if jid not in support]
        if outside:
            raise RobotModelError(
                f"joints {outside} do not move the end-effector frame {self.ee_frame!r}; "
                "lock them (Robot.from_urdf does this automatically)",
                joints=outside,
            )
        if not self._joints:
            raise RobotModelError(f"frame {self.ee_frame!r} is moved by no joint")


# ---------------------------------------------------------------------- module helpers
def _rebuild(source: tuple[str, dict[str, Any]], name: str,
             scale: tuple[float, ...] | None) -> Robot:
    kind, kw = source
    robot = Robot.from_urdf(**kw) if kind == "urdf" else Robot.from_example_robot_data(**kw)
    robot.name = name
    return robot.with_inertia_scale(scale) if scale is not None else robot


def _rodrigues(axis: FloatArray, angle: FloatArray) -> FloatArray:
    """Rotation matrices (B, 3, 3) about the unit ``axis`` (3,) by ``angle`` (B,)."""
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


def _output_rows(output: Any) -> tuple[int, ...]:
    if isinstance(output, str):
        if output not in OUTPUT_ROWS:
            raise UnknownName(
                f"unknown output {output!r}; expected one of {sorted(OUTPUT_ROWS)} or a list of "
                "rows in {0, 1, 2}",
                name=output,
                valid=sorted(OUTPUT_ROWS),
            )
        return OUTPUT_ROWS[output]
    try:
        rows = tuple(int(r) for r in output)
    except (TypeError, ValueError) as e:
        raise InvalidInput(f"output = {output!r}, expected 'xy', 'position' or a list of rows",
                           name="output", value=output) from e
    if not rows or len(set(rows)) != len(rows) or any(r not in (0, 1, 2) for r in rows):
        raise InvalidInput(
            f"output rows {list(rows)} invalid: expected distinct rows in {{0, 1, 2}}",
            name="output", value=output,
        )
    return rows


def _read_urdf(urdf: Any) -> tuple[str, Path | None]:
    if isinstance(urdf, str) and urdf.lstrip().startswith("<"):
        return urdf, None
    path = Path(urdf)
    if not path.is_file():
        raise RobotFileNotFound(f"URDF file {str(path)!r} not found", path=path)
    try:
        return path.read_text(encoding="utf-8"), path
    except (OSError, UnicodeDecodeError) as e:
        raise RobotModelError(f"cannot read URDF file {str(path)!r}: {e}", path=path) from e


def _joint_kind(jm: Any) -> tuple[str, FloatArray] | None:
    sn = jm.shortname()
    if sn in _REVOLUTE:
        return "revolute", np.eye(3)[_REVOLUTE[sn]]
    if sn in _PRISMATIC:
        return "prismatic", np.eye(3)[_PRISMATIC[sn]]
    if sn in _CONTINUOUS:
        return "continuous", np.eye(3)[_CONTINUOUS[sn]]
    if sn in _UNALIGNED:
        axis = np.array(jm.extract().axis, dtype=float).reshape(3)
        return _UNALIGNED[sn], axis / np.linalg.norm(axis)
    return None


def _check_joint_types(model: pin.Model) -> None:
    for jid in range(1, model.njoints):
        jm = model.joints[jid]
        if _joint_kind(jm) is None:
            sn = jm.shortname()
            what = "a floating base" if sn == "JointModelFreeFlyer" else f"joint type {sn}"
            raise RobotModelError(
                f"joint {model.names[jid]!r} is {what}: overact_pin supports fixed-base chains "
                "of revolute, continuous and prismatic joints",
                joint=model.names[jid], joint_type=sn,
            )


def _actuated_joints(model: pin.Model) -> list[_Joint]:
    joints = []
    for jid in range(1, model.njoints):
        jm = model.joints[jid]
        kind = _joint_kind(jm)
        if kind is None:  # pragma: no cover - rejected earlier by _check_joint_types
            raise RobotModelError(f"unsupported joint {model.names[jid]!r}")
        place = model.jointPlacements[jid]
        joints.append(_Joint(model.names[jid], kind[0], kind[1], jm.idx_q, jm.idx_v,
                             np.array(place.rotation), np.array(place.translation)))
    return joints


def _reduce_to_chain(
    model: pin.Model, ee_frame: str, visual: Any, collision: Any
) -> tuple[pin.Model, Any, Any]:
    """Lock every joint that does not move ``ee_frame`` (at the neutral configuration)."""
    if not model.existFrame(ee_frame):
        frames = [f.name for f in model.frames if f.name != "universe"]
        raise UnknownName(
            f"end-effector frame {ee_frame!r} does not exist; frames: {', '.join(frames)}",
            name=ee_frame, valid=frames,
        )
    support = set(model.supports[model.frames[model.getFrameId(ee_frame)].parentJoint])
    lock = [jid for jid in range(1, model.njoints) if jid not in support]
    if not lock:
        return model, visual, collision
    q_ref = pin.neutral(model)
    if visual is not None and collision is not None:
        reduced, (vis, col) = pin.buildReducedModel(model, [visual, collision], lock, q_ref)
        return reduced, vis, col
    return pin.buildReducedModel(model, lock, q_ref), None, None


def _load_geometry(model: pin.Model, text: str, dirs: list[str]) -> tuple[Any, Any]:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            visual = pin.buildGeomFromUrdfString(model, text, pin.GeometryType.VISUAL, dirs)
            collision = pin.buildGeomFromUrdfString(model, text, pin.GeometryType.COLLISION, dirs)
        return visual, collision
    except (RuntimeError, ValueError, OSError) as e:
        warnings.warn(f"robot geometry not loaded ({e}); the viewer will draw a simplified "
                      "skeleton", stacklevel=3)
        return None, None
