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
- Arrays returned by the single-configuration methods are fresh (never views of the robot's
  Pinocchio data, nor of the input); a Robot is not thread-safe (it owns one ``pin.Data``), use
  one per thread or process (it pickles).

Speed
-----
The single-configuration methods are the allocators' hot path: an input that already is a finite
float64 ndarray of the right shape is passed to Pinocchio as is (a check of well under a
microsecond); anything else goes through the full validation and conversion. See
``benchmarks/bench_robot.py`` for the cost against the bare Pinocchio calls.

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot
>>> robot = Robot.planar_3r()
>>> robot.n, robot.m, robot.reach
(3, 2, 1.2)
>>> q0 = np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3])
>>> y, J, H = robot.kinematics(q0)
>>> (np.round(J, 4) + 0.0).tolist()  # + 0.0 turns -0.0 into 0.0
[[0.0, 0.2, -0.2], [0.0, 0.3464, 0.3464]]
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pinocchio as pin

from ._validation import FloatArray, as_array, as_vector, is_finite_float64, is_finite_float64_rows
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

# Hot-path aliases (a module-global lookup is cheaper than two attribute lookups).
_plain = is_finite_float64  # the package's one fast input check (_validation)
_LWA = pin.LOCAL_WORLD_ALIGNED
_compute_joint_jacobians = pin.computeJointJacobians
_compute_joint_hessians = pin.computeJointKinematicHessians
_frame_jacobian = pin.getFrameJacobian
_frame_hessian = pin.getFrameKinematicHessian
_update_frame = pin.updateFramePlacement
_forward_kinematics = pin.forwardKinematics
_crba = pin.crba
_nle = pin.nonLinearEffects
_aba = pin.aba
_rnea = pin.rnea


def _urdf_dir() -> Path:
    """Folder of the URDF files shipped with the package (inside the wheel)."""
    shipped = resources.files("overact_pin").joinpath("urdf")
    if shipped.is_dir():
        return Path(str(shipped))
    # Editable (development) install: the wheel's force-included copy does not exist; the
    # repository's top-level urdf/ folder is the source of truth.
    return Path(__file__).resolve().parents[2] / "urdf"


def shipped_urdf(name: str) -> Path:
    """Path of a URDF shipped with overact_pin, e.g. ``shipped_urdf("planar_3r")``.

    Example
    -------
    >>> shipped_urdf("planar_3r").name
    'planar_3r.urdf'
    """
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


_NEW, _CONT, _PRIS = 0, 1, 2  # batched pass: joint starts a run / continues it / prismatic


@dataclass(frozen=True)
class _BatchStep:
    """One joint of the batched forward pass (see :meth:`Robot._prepare_batch`).

    ``translation`` (3,) places the joint's axis-aligned frame in the previous joint's moved
    frame, then ``rotation`` (its columns, None for the identity) unless the joint continues
    a run of parallel axes, in which case ``theta`` [rad] is the rotation about z instead.
    """

    translation: tuple[float, ...]
    rotation: tuple[tuple[float, ...], ...] | None
    kind: int  # _NEW, _CONT or _PRIS
    theta: float
    need: tuple[bool, bool]  # columns 0 / 1 of the moved frame are used after this joint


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
    inertia_scale
        The per-link scale already applied to ``model``'s inertias (:meth:`with_inertia_scale`
        records it so that a pickled copy rebuilds the same model); ``None`` = unscaled.

    A robot is immutable: every attribute is set by the constructor, and assigning one raises
    ``AttributeError`` (variants are new robots: :meth:`with_inertia_scale`).

    Example
    -------
    >>> robot = Robot.from_example_robot_data("panda", "panda_hand_tcp", output="position")
    >>> robot.n, robot.m
    (7, 3)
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
        inertia_scale: Sequence[float] | None = None,
    ) -> None:
        self._inertia_scale = (None if inertia_scale is None
                               else tuple(float(x) for x in inertia_scale))
        self._output = output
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
        _check_joint_types(model)
        self._joints = _actuated_joints(model)
        self._joint_ids = [int(model.getJointId(j.name)) for j in self._joints]
        self._check_chain()
        self._identity_q = all(j.kind != "continuous" for j in self._joints) and model.nq == len(
            self._joints
        )
        n = len(self._joints)
        self._n = n
        self._nv = model.nv
        self._shape = (n,)
        self._rows_idx = np.asarray(self.rows, dtype=np.intp)
        # a slice when the rows are a prefix (0,), (0, 1), (0, 1, 2): basic indexing is cheaper
        m = len(self.rows)
        self._rsel: slice | np.ndarray = (
            slice(0, m) if self.rows == tuple(range(m)) else self._rows_idx
        )
        self._hshape = (self._nv, self._nv, 6)
        # plain q -> Pinocchio q for continuous joints (cos, sin pairs)
        cont = [i for i, j in enumerate(self._joints) if j.kind == "continuous"]
        other = [i for i, j in enumerate(self._joints) if j.kind != "continuous"]
        self._cont = np.array(cont, dtype=np.intp)
        self._cont_iq = np.array([self._joints[i].idx_q for i in cont], dtype=np.intp)
        self._other = np.array(other, dtype=np.intp)
        self._other_iq = np.array([self._joints[i].idx_q for i in other], dtype=np.intp)
        # crba of Pinocchio's Python bindings returns the full symmetric matrix; older bindings
        # returned only its upper triangle: probe once (at a generic configuration) instead of
        # symmetrising on every call; when in doubt (no lower entry at all), symmetrise
        probe = pin.crba(model, model.createData(), self._pin_q(np.full(n, 0.3)))
        self._crba_full = bool(np.array_equal(probe, probe.T) and np.any(np.tril(probe, -1)))
        self._tril = np.tril_indices(self._nv, -1)
        self._prepare_batch()
        self._frozen = True

    _frozen = False

    def __setattr__(self, key: str, value: Any) -> None:
        """Set attributes during construction only: a built robot is immutable."""
        if self._frozen:
            raise AttributeError(f"Robot is immutable: cannot set {key!r} (build a new robot, "
                                 "e.g. with_inertia_scale)")
        object.__setattr__(self, key, value)

    def __delattr__(self, key: str) -> None:
        """Refuse: a built robot is immutable."""
        raise AttributeError(f"Robot is immutable: cannot delete {key!r}")

    # ------------------------------------------------------------------ constructors
    @classmethod
    def planar_3r(cls) -> Robot:
        """Build the paper's planar arm: 3 revolute joints about z, links 0.4 m, output ``"xy"``.

        Loaded from the URDF shipped inside the package (``importlib.resources``); spec §0.

        Example
        -------
        >>> Robot.planar_3r().joint_names
        ['joint1', 'joint2', 'joint3']
        """
        return cls.from_urdf(shipped_urdf("planar_3r"), "ee", output="xy", name="planar_3r")

    @classmethod
    def from_urdf(
        cls,
        urdf: str | os.PathLike[str],
        ee_frame: str,
        output: OutputSpec = "position",
        *,
        package_dirs: Sequence[str | os.PathLike[str]] | None = None,
        load_geometry: bool = True,
        name: str | None = None,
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
        name
            The robot's label; ``None`` = the file's stem (or the model's name for XML text).

        Raises
        ------
        RobotFileNotFound
            The file does not exist.
        RobotModelError
            Malformed XML, floating base, or an unsupported joint type.
        UnknownName
            ``ee_frame`` is not a frame of the model (the message lists the frames), or
            ``output`` is not a known output name.

        Example
        -------
        >>> robot = Robot.from_urdf(shipped_urdf("planar_3r"), "ee", output="xy")
        >>> robot.n, robot.m
        (3, 2)
        """
        text, path = _read_urdf(urdf)
        try:
            model = pin.buildModelFromXML(text)
        except (RuntimeError, ValueError) as e:
            where = f"{str(path)!r}" if path else "the URDF string"
            raise RobotModelError(f"cannot parse {where} as URDF: {e}", path=path) from e
        _check_joint_types(model)
        _output_rows(output)  # fail on a bad output before the (slower) geometry loading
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
        if name is None:
            name = Path(path).stem if path else model.name
        return cls(model, ee_frame, output, visual_model=visual, collision_model=collision,
                   name=name, source=source)

    @classmethod
    def from_example_robot_data(
        cls, name: str, ee_frame: str, output: OutputSpec = "position", *,
        label: str | None = None,
    ) -> Robot:
        """Load a robot shipped by ``example-robot-data-loaders`` (offline), e.g. ``"panda"``.

        Joints outside the end-effector's chain (e.g. Panda's fingers) are locked at neutral.
        The robot's :attr:`name` is ``label``, by default ``name``.

        Raises
        ------
        UnknownName
            ``name`` is not an example-robot-data robot, or ``ee_frame`` is not one of its
            frames (each message lists the valid names).
        RobotModelError
            The robot cannot be loaded or has a floating base / unsupported joint.

        Example
        -------
        >>> panda = Robot.from_example_robot_data("panda", "panda_hand_tcp", output="position")
        >>> panda.joint_names[0]
        'panda_joint1'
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
        _output_rows(output)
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
                   name=name if label is None else label, source=source)

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickle by rebuilding from the source description (for worker processes)."""
        if self._source is None:
            raise TypeError(
                "this Robot was built from a bare Pinocchio model and cannot be pickled"
            )
        return (_rebuild, (self._source, self.name, self._inertia_scale))

    def with_inertia_scale(self, scale: Sequence[float] | FloatArray) -> Robot:
        """Return a copy whose link masses and inertias are multiplied by ``scale`` (n,).

        ``scale[i]`` multiplies the mass and rotational inertia of the body moved by actuated
        joint ``i`` (centre of mass unchanged): ``1 + relative_error``. Used for the low-level
        controller's model Ĉ with a parametric error. Scales compose: ``robot.with_inertia_scale
        (a).with_inertia_scale(b)`` scales by ``a * b``; the copy pickles.

        Example
        -------
        >>> import numpy as np
        >>> robot = Robot.planar_3r()
        >>> heavy = robot.with_inertia_scale([2.0, 2.0, 2.0])
        >>> q = np.zeros(3)
        >>> bool(np.allclose(heavy.mass_matrix(q), 2 * robot.mass_matrix(q)))
        True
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
        total = s if self._inertia_scale is None else s * np.asarray(self._inertia_scale)
        return Robot(model, self.ee_frame, self._output, visual_model=self.visual_model,
                     collision_model=self.collision_model, name=self.name, source=self._source,
                     inertia_scale=tuple(float(x) for x in total))

    @property
    def inertia_scale(self) -> FloatArray:
        """Per-link inertia scale (n,) applied by :meth:`with_inertia_scale` (ones if none)."""
        if self._inertia_scale is None:
            return np.ones(self.n)
        return np.array(self._inertia_scale)

    # ------------------------------------------------------------------ properties
    @property
    def n(self) -> int:
        """Number of actuated joints."""
        return self._n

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
        """Describe the robot in a few human-readable lines."""
        lines = [repr(self), f"  joints: {', '.join(self.joint_names)}",
                 f"  kinds: {', '.join(self.joint_kinds)}",
                 f"  total mass: {sum(i.mass for i in self.model.inertias):.4g} kg"]
        return "\n".join(lines)

    # ------------------------------------------------------------------ conversions
    def _pin_q(self, q: FloatArray) -> FloatArray:
        """Plain coordinates (n,) -> Pinocchio configuration (nq,)."""
        if self._identity_q:
            return q
        qp = np.empty(self.model.nq)
        qp[self._other_iq] = q[self._other]
        angle = q[self._cont]
        qp[self._cont_iq] = np.cos(angle)
        qp[self._cont_iq + 1] = np.sin(angle)
        return qp

    def pin_configuration(self, q: Any) -> FloatArray:
        """Pinocchio configuration vector (nq,) for the plain coordinates ``q`` (n,)."""
        return np.array(self._pin_q(self._q(q)))

    def _vec(self, x: Any, name: str) -> FloatArray:
        """``x`` as a finite float64 vector (n,): a sub-microsecond check for a clean ndarray.

        The sum of a float vector is finite iff every entry is (NaN and ±inf propagate; an
        overflow of finite entries only sends the vector to the full check, which passes it).
        """
        if _plain(x, self._shape):
            return x
        return as_vector(x, name, self._n)

    def _q(self, q: Any) -> FloatArray:
        return self._vec(q, "q")

    def _v(self, v: Any, name: str = "v") -> FloatArray:
        return self._vec(v, name)

    # ------------------------------------------------------------------ kinematics
    def output(self, q: Any) -> FloatArray:
        """Return the controlled output y = h(q) (m,) [m].

        Example
        -------
        >>> import numpy as np
        >>> (Robot.planar_3r().output(np.zeros(3)).round(12) + 0.0).tolist()
        [1.2, 0.0]
        """
        qp = self._pin_q(self._vec(q, "q"))
        _forward_kinematics(self.model, self.data, qp)
        return _update_frame(self.model, self.data, self.frame_id).translation[self._rsel]

    def jacobian(self, q: Any) -> FloatArray:
        """Output Jacobian J = ∂h/∂q (m, n), equal bit for bit to ``kinematics(q)[1]``.

        The lean path for allocators that need only J (pseudo-inverse, damped least squares).

        Example
        -------
        >>> import numpy as np
        >>> (Robot.planar_3r().jacobian(np.zeros(3)).round(12) + 0.0).tolist()
        [[0.0, 0.0, 0.0], [1.2, 0.8, 0.4]]
        """
        if not _plain(q, self._shape):
            q = as_vector(q, "q", self._n)
        if not self._identity_q:
            q = self._pin_q(q)
        model, data = self.model, self.data
        _compute_joint_jacobians(model, data, q)
        return _frame_jacobian(model, data, self.frame_id, _LWA)[self._rsel]

    def hessian(self, q: Any) -> FloatArray:
        """Kinematic Hessian H[i, j, k] = ∂²y_i/∂q_j∂q_k (m, n, n)."""
        return self.kinematics(q)[2]

    def kinematics(self, q: Any) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(y (m,) [m], J (m, n), H (m, n, n))`` at ``q``, from one Pinocchio pass.

        This is the allocators' hot path: one forward pass computes the joint Jacobians and
        their derivatives, then the frame Jacobian, the frame kinematic Hessian and the frame
        position are read from it. ``H`` is a (non-contiguous) view of a fresh array.

        Example
        -------
        >>> import numpy as np
        >>> y, J, H = Robot.planar_3r().kinematics(np.zeros(3))
        >>> (H[:, 2, 2].round(12) + 0.0).tolist()  # -l3 u3 (spec §0)
        [-0.4, 0.0]
        """
        if not _plain(q, self._shape):
            q = as_vector(q, "q", self._n)
        if not self._identity_q:
            q = self._pin_q(q)
        model, data, fid, rows = self.model, self.data, self.frame_id, self._rsel
        _compute_joint_jacobians(model, data, q)
        _compute_joint_hessians(model, data)
        J6 = _frame_jacobian(model, data, fid, _LWA)
        H6 = _frame_hessian(model, data, fid, _LWA)
        # Pinocchio's (6, nv, nv) tensor is column-major in memory: reading its buffer in C
        # order as (nv, nv, 6) and reversing the axes gives H[i, j, k] = ∂J[i, j]/∂q_k (spec §0,
        # checked against finite differences of J in the tests).
        y = _update_frame(model, data, fid).translation
        return y[rows], J6[rows], H6.reshape(self._hshape).T[rows]

    # ------------------------------------------------------------------ batched kinematics
    def _prepare_batch(self) -> None:
        """Precompute the batched forward pass of :meth:`kinematics_batch`.

        Each joint frame is re-expressed in a rotated frame whose z axis is the joint axis
        (``align`` with ``align e_z = axis``); the constant placements absorb these rotations,
        so that every joint turns about (or slides along) its local z. Consecutive rotating
        joints whose axes stay parallel (a placement that is a rotation about z, e.g. the
        planar arm) form a *run*: their rotations add up, ``φ = Σ (q_i + θ_i)``, and the frame
        of every joint of the run is the run's base frame turned by ``φ``. Entries of the
        placements within 1e-15 of 0 or ±1 are snapped so that axis-aligned placements cost
        no arithmetic (the pass folds zeros and ones; see :func:`_fmul`).
        """
        model = self.model
        parent = model.parents[self._joint_ids[0]]
        root = pin.SE3.Identity()
        if parent != 0:  # pragma: no cover - after reduction the chain starts at the universe
            data = model.createData()
            pin.forwardKinematics(model, data, pin.neutral(model))
            root = data.oMi[parent]
        ez = np.array([0.0, 0.0, 1.0])
        prev = np.eye(3)  # alignment rotation of the previous joint
        kinds: list[int] = []
        trans: list[tuple[float, ...]] = []
        rots: list[tuple[tuple[float, ...], ...] | None] = []
        thetas: list[float] = []
        for i, j in enumerate(self._joints):
            align = _align_z(j.axis)
            if i == 0:
                base = _snap(np.asarray(root.rotation) @ j.placement_rotation @ align)
                origin = _snap(np.asarray(root.translation)
                               + np.asarray(root.rotation) @ j.placement_translation)
                R = np.eye(3)
                t = np.zeros(3)
            else:
                R = _snap(prev.T @ j.placement_rotation @ align)
                t = _snap(prev.T @ j.placement_translation)
            rotating = j.kind != "prismatic"
            cont = (i > 0 and rotating and kinds[-1] != _PRIS
                    and np.array_equal(R[:, 2], ez) and np.array_equal(R[2], ez))
            kinds.append(_PRIS if not rotating else (_CONT if cont else _NEW))
            trans.append(tuple(float(x) for x in t))
            rots.append(None if np.array_equal(R, np.eye(3)) else
                        tuple(tuple(float(x) for x in R[:, c]) for c in range(3)))
            thetas.append(float(np.arctan2(R[1, 0], R[0, 0])) if cont else 0.0)
            prev = align
        ee = _snap(prev.T @ np.asarray(model.frames[self.frame_id].placement.translation))
        trans.append(tuple(float(x) for x in ee))
        # columns 0 / 1 of the moved frame needed after joint i: by the next translation, or by
        # the next joint when it starts a new run / is prismatic (its placement rotation)
        need: list[tuple[bool, bool]] = []
        n = self._n
        for i in range(n):
            t_next = trans[i + 1]
            use = [t_next[0] != 0.0, t_next[1] != 0.0]
            if i + 1 < n and kinds[i + 1] != _CONT:
                rot = rots[i + 1]
                for c in (0, 1):
                    use[c] = use[c] or rot is None or any(w[c] != 0.0 for w in rot)
            need.append((use[0], use[1]))
        self._batch_steps = [
            _BatchStep(trans[i], rots[i], kinds[i], thetas[i], need[i]) for i in range(n)
        ]
        self._batch_base = [[float(x) for x in base[:, c]] for c in range(3)]
        self._batch_origin = [float(x) for x in origin]
        self._batch_ee = trans[n]
        self._batch_nrot = sum(k != _PRIS for k in kinds)

    def _batch_pass(
        self, Q: FloatArray, need_j: bool, need_h: bool
    ) -> tuple[FloatArray, FloatArray | None, FloatArray | None]:
        """Batched forward pass over ``Q`` (B, n) (validated): ``(Y, J or None, H or None)``.

        Vectors are kept as three entries, each a Python float (a constant: the same for every
        configuration) or a (B,) array; :func:`_fmul`, :func:`_fadd`, :func:`_fsub` fold the
        constants, so structural zeros (the planar arm's z components) cost nothing. Every
        array operation is element-wise over the batch, hence row results do not depend on B.
        """
        B, n = Q.shape
        steps = self._batch_steps
        QT = Q.T  # (n, B)
        # accumulated angle of each rotating joint (its run's rotation so far), then cos, sin
        # from the half-angle tangent (numpy's tan is vectorised, its sin and cos are not)
        phi = np.empty((self._batch_nrot, B))
        r = -1
        for i, st in enumerate(steps):
            if st.kind == _PRIS:
                continue
            r += 1
            if st.kind == _NEW:
                phi[r] = QT[i]
            elif st.theta != 0.0:
                np.add(phi[r - 1], st.theta, out=phi[r])
                phi[r] += QT[i]
            else:
                np.add(phi[r - 1], QT[i], out=phi[r])
        tq = np.tan(phi * 0.5)
        t2 = tq * tq
        inv = 1.0 / (1.0 + t2)
        cos = (1.0 - t2) * inv
        sin = (tq + tq) * inv
        # pass along the chain: cols = moved frame of the previous joint, p = its position
        cols: list[list[Any]] = self._batch_base
        base = cols
        p: list[Any] = self._batch_origin
        axes: list[list[Any]] = []
        origins: list[list[Any]] = []
        r = -1
        for i, st in enumerate(steps):
            for k in (0, 1, 2):
                tk = st.translation[k]
                if tk != 0.0:
                    ck = cols[k]
                    p = [_fadd(p[0], _fmul(ck[0], tk)), _fadd(p[1], _fmul(ck[1], tk)),
                         _fadd(p[2], _fmul(ck[2], tk))]
            if st.kind != _CONT:
                if st.rotation is not None:
                    base = [_rotate_columns(cols, w) for w in st.rotation]
                else:
                    base = cols
            axes.append(base[2])
            origins.append(p)
            if st.kind == _PRIS:
                a, qi = base[2], QT[i]
                p = [_fadd(p[0], _fmul(a[0], qi)), _fadd(p[1], _fmul(a[1], qi)),
                     _fadd(p[2], _fmul(a[2], qi))]
                cols = base
                continue
            r += 1
            c, s = cos[r], sin[r]
            b0, b1 = base[0], base[1]
            need0, need1 = st.need
            c0 = ([_fadd(_fmul(b0[0], c), _fmul(b1[0], s)), _fadd(_fmul(b0[1], c), _fmul(b1[1], s)),
                   _fadd(_fmul(b0[2], c), _fmul(b1[2], s))] if need0 else None)
            c1 = ([_fsub(_fmul(b1[0], c), _fmul(b0[0], s)), _fsub(_fmul(b1[1], c), _fmul(b0[1], s)),
                   _fsub(_fmul(b1[2], c), _fmul(b0[2], s))] if need1 else None)
            cols = [c0, c1, base[2]]  # type: ignore[list-item]
        pe = p
        for k in (0, 1, 2):
            tk = self._batch_ee[k]
            if tk != 0.0:
                ck = cols[k]
                pe = [_fadd(pe[0], _fmul(ck[0], tk)), _fadd(pe[1], _fmul(ck[1], tk)),
                      _fadd(pe[2], _fmul(ck[2], tk))]
        rows = self.rows
        m = len(rows)
        Y = np.empty((B, m))
        for o, row in enumerate(rows):
            Y[:, o] = pe[row]
        if not need_j:
            return Y, None, None
        # J_i = a_i × (p_e − p_i) (revolute), a_i (prismatic): every component, for H
        Jc: list[list[Any]] = []
        for i, st in enumerate(steps):
            a = axes[i]
            if st.kind == _PRIS:
                Jc.append(a)
                continue
            o_ = origins[i]
            d = [_fsub(pe[0], o_[0]), _fsub(pe[1], o_[1]), _fsub(pe[2], o_[2])]
            Jc.append([_fsub(_fmul(a[1], d[2]), _fmul(a[2], d[1])),
                       _fsub(_fmul(a[2], d[0]), _fmul(a[0], d[2])),
                       _fsub(_fmul(a[0], d[1]), _fmul(a[1], d[0]))])
        # stack each component over the joints, (n, B); a component that is 0 for every joint
        # and configuration (the planar arm's z) stays the float 0.0
        JS: list[Any] = []
        for c in (0, 1, 2):
            entries = [Jc[k][c] for k in range(n)]
            if all(e.__class__ is float and e == 0.0 for e in entries):
                JS.append(0.0)
                continue
            stack = np.empty((n, B))
            for k, e in enumerate(entries):
                stack[k] = e
            JS.append(stack)
        J = np.empty((B, m, n))
        for o, row in enumerate(rows):
            Jr = JS[row]
            if Jr.__class__ is float:
                J[:, o] = Jr
            else:
                for k in range(n):
                    J[:, o, k] = Jr[k]
        if not need_h:
            return Y, J, None
        # H[:, j, k] = a_j × J_k for k >= j (0 for a prismatic j), vectorised over k, in a
        # batch-last buffer (contiguous rows), mirrored, then one transposing copy
        HT = np.empty((m, n, n, B))
        for o, row in enumerate(rows):
            r1, r2 = (row + 1) % 3, (row + 2) % 3
            J1, J2 = JS[r1], JS[r2]
            Ho = HT[o]
            for j in range(n):
                if steps[j].kind == _PRIS:
                    Ho[j, j:] = 0.0
                    Ho[j + 1:, j] = 0.0
                    continue
                a = axes[j]
                x1 = J1 if J1.__class__ is float else J1[j:]
                x2 = J2 if J2.__class__ is float else J2[j:]
                v = _fsub(_fmul(a[r1], x2), _fmul(a[r2], x1))  # (n - j, B) or 0.0
                Ho[j, j:] = v
                Ho[j + 1:, j] = v if v.__class__ is float else v[1:]
        H = np.ascontiguousarray(HT.transpose(3, 0, 1, 2))
        return Y, J, H

    def _batch_input(self, Q: Any) -> FloatArray:
        if is_finite_float64_rows(Q, self._n):
            return Q
        return as_array(Q, "Q", (None, self._n))

    def kinematics_batch(self, Q: Any) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Batched ``(Y (B, m) [m], J (B, m, n), H (B, m, n, n))`` for configurations ``Q`` (B, n).

        Pure numpy over the batch (loops over the joints, none over configurations), for the
        lock-step manoeuvre simulations and the genetic tuning. Uses the serial-chain closed
        forms: for a revolute joint j, J_j = a_j × (p_e − p_j), for a prismatic one J_j = a_j;
        ∂J_j/∂q_k = a_min(j,k) × J_max(j,k), 0 for a prismatic ``min(j, k)`` (a_j, p_j: world
        axis and origin of joint j, p_e: end effector). Equal to :meth:`kinematics` to
        round-off (tested to 1e-12; cos and sin come from the half-angle tangent, within a few
        1e-16 of numpy's). Every operation is element-wise over the batch, so a row's result
        does not depend on the batch size or on the other rows, bit for bit (tested): results
        are independent of how a batch is chunked. The arrays are fresh and C-contiguous.

        Example
        -------
        >>> import numpy as np
        >>> Y, J, H = Robot.planar_3r().kinematics_batch(np.zeros((4, 3)))
        >>> Y.shape, J.shape, H.shape
        ((4, 2), (4, 2, 3), (4, 2, 3, 3))
        """
        Y, J, H = self._batch_pass(self._batch_input(Q), True, True)
        return Y, J, H  # type: ignore[return-value]

    def jacobian_batch(self, Q: Any) -> tuple[FloatArray, FloatArray]:
        """Batched ``(Y (B, m) [m], J (B, m, n))``: :meth:`kinematics_batch` without H.

        The same numbers as :meth:`kinematics_batch` (bit for bit), for Jacobian-only
        allocators.

        Example
        -------
        >>> import numpy as np
        >>> Y, J = Robot.planar_3r().jacobian_batch(np.zeros((4, 3)))
        >>> J.shape
        (4, 2, 3)
        """
        Y, J, _ = self._batch_pass(self._batch_input(Q), True, False)
        return Y, J  # type: ignore[return-value]

    def output_batch(self, Q: Any) -> FloatArray:
        """Batched outputs ``Y (B, m)`` [m] (the ``Y`` of :meth:`kinematics_batch`, bit for bit).

        Example
        -------
        >>> import numpy as np
        >>> (Robot.planar_3r().output_batch(np.zeros((2, 3))).round(12) + 0.0).tolist()
        [[1.2, 0.0], [1.2, 0.0]]
        """
        return self._batch_pass(self._batch_input(Q), False, False)[0]

    # ------------------------------------------------------------------ dynamics
    # Each method checks its clean float64 inputs inline (one finiteness test on the sum of
    # all of them); anything else goes through _vec, which names the offending argument.
    def _state(self, q: Any, v: Any) -> tuple[FloatArray, FloatArray]:
        q, v = self._vec(q, "q"), self._vec(v, "v")
        return (q if self._identity_q else self._pin_q(q)), v

    def mass_matrix(self, q: Any) -> FloatArray:
        """Joint-space mass matrix M(q) (n, n) [kg m²], symmetric positive definite.

        Example
        -------
        >>> import numpy as np
        >>> float(Robot.planar_3r().mass_matrix(np.zeros(3))[0, 0].round(12))  # 3 kg, 1.2 m
        1.44
        """
        if not _plain(q, self._shape):
            q = as_vector(q, "q", self._n)
        if not self._identity_q:
            q = self._pin_q(q)
        M = _crba(self.model, self.data, q)
        if not self._crba_full:  # an older binding: only the upper triangle is filled
            M[self._tril] = M.T[self._tril]
        return M

    def nonlinear_effects(self, q: Any, v: Any) -> FloatArray:
        """Coriolis, centrifugal and gravity torques C(q, v) v + g(q) (n,) [N m]."""
        shape = self._shape
        if self._identity_q and _plain(q, shape) and _plain(v, shape):
            return _nle(self.model, self.data, q, v)
        return _nle(self.model, self.data, *self._state(q, v))

    def coriolis_matrix(self, q: Any, v: Any) -> FloatArray:
        """Coriolis matrix C(q, v) (n, n) [N m s] with Ṁ − 2C skew-symmetric."""
        return pin.computeCoriolisMatrix(self.model, self.data, *self._state(q, v))

    def gravity(self, q: Any) -> FloatArray:
        """Generalised gravity torques g(q) (n,) [N m] (zero for the horizontal planar arm)."""
        return pin.computeGeneralizedGravity(self.model, self.data,
                                             self._pin_q(self._vec(q, "q")))

    def _plain_triple(self, q: Any, v: Any, w: Any) -> bool:
        """Tell whether ``q, v, w`` can go straight to Pinocchio: finite float64 (n,) arrays."""
        shape = self._shape
        return (self._identity_q and _plain(q, shape) and _plain(v, shape)
                and _plain(w, shape))

    def forward_dynamics(self, q: Any, v: Any, tau: Any) -> FloatArray:
        """Joint accelerations q̈ = M⁻¹(τ − C v − g) (n,) [rad/s²] (Pinocchio's ABA)."""
        if self._plain_triple(q, v, tau):
            return _aba(self.model, self.data, q, v, tau)
        qp, v = self._state(q, v)
        return _aba(self.model, self.data, qp, v, self._vec(tau, "tau"))

    def inverse_dynamics(self, q: Any, v: Any, a: Any) -> FloatArray:
        """Joint torques τ = M a + C v + g (n,) [N m] (Pinocchio's RNEA)."""
        if self._plain_triple(q, v, a):
            return _rnea(self.model, self.data, q, v, a)
        qp, v = self._state(q, v)
        return _rnea(self.model, self.data, qp, v, self._vec(a, "a"))

    def unchecked_dynamics(
        self,
    ) -> tuple[Callable[[FloatArray, FloatArray, FloatArray], FloatArray],
               Callable[[FloatArray, FloatArray, FloatArray], FloatArray]]:
        """Return ``(inverse_dynamics, forward_dynamics)`` without input checks.

        For ODE right-hand sides, called thousands of times per simulation with arrays the
        integrator made (float64, shape (n,), finite unless the integration diverged): the
        calls go straight to Pinocchio's RNEA and ABA. The caller guarantees the inputs; a
        non-finite state gives non-finite outputs instead of an error. Robots with continuous
        joints get the checked methods (their configuration needs converting).

        Example
        -------
        >>> import numpy as np
        >>> rnea, aba = Robot.planar_3r().unchecked_dynamics()
        >>> q, v, a = np.zeros(3), np.ones(3), np.ones(3)
        >>> bool(np.allclose(aba(q, v, rnea(q, v, a)), a))
        True
        """
        if not self._identity_q:
            return self.inverse_dynamics, self.forward_dynamics
        model, data = self.model, self.data

        def inverse(q: FloatArray, v: FloatArray, a: FloatArray) -> FloatArray:
            return _rnea(model, data, q, v, a)

        def forward(q: FloatArray, v: FloatArray, tau: FloatArray) -> FloatArray:
            return _aba(model, data, q, v, tau)

        return inverse, forward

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
    robot = (Robot.from_urdf(**kw, name=name) if kind == "urdf"
             else Robot.from_example_robot_data(**kw, label=name))
    return robot.with_inertia_scale(scale) if scale is not None else robot


def _fmul(x: Any, y: Any) -> Any:
    """``x * y`` for entries that are floats (constants) or (B,) arrays, folding 0 and ±1."""
    if x.__class__ is float:
        if x == 0.0:
            return 0.0
        if y.__class__ is float:
            return x * y
        if x == 1.0:
            return y
        if x == -1.0:
            return -y
        return y * x
    if y.__class__ is float:
        if y == 0.0:
            return 0.0
        if y == 1.0:
            return x
        if y == -1.0:
            return -x
    return x * y


def _fadd(x: Any, y: Any) -> Any:
    """``x + y`` for float or (B,) array entries, folding zeros."""
    if x.__class__ is float:
        if x == 0.0:
            return y
        if y.__class__ is float:
            return x + y
        return y + x
    if y.__class__ is float and y == 0.0:
        return x
    return x + y


def _fsub(x: Any, y: Any) -> Any:
    """``x - y`` for float or (B,) array entries, folding zeros."""
    if y.__class__ is float:
        if y == 0.0:
            return x
        return x - y
    if x.__class__ is float and x == 0.0:
        return -y
    return x - y


def _rotate_columns(cols: list[list[Any]], w: Sequence[float]) -> list[Any]:
    """Column ``Σ_k cols[k] w[k]`` of a frame times a constant rotation (column ``w``)."""
    v: list[Any] = [0.0, 0.0, 0.0]
    for k in (0, 1, 2):
        wk = w[k]
        if wk != 0.0:
            ck = cols[k]
            v = [_fadd(v[0], _fmul(ck[0], wk)), _fadd(v[1], _fmul(ck[1], wk)),
                 _fadd(v[2], _fmul(ck[2], wk))]
    return v


def _snap(x: FloatArray, tol: float = 1e-15) -> FloatArray:
    """``x`` with entries within ``tol`` of 0 or ±1 set to exactly 0 or ±1."""
    x = np.array(x, dtype=float)
    x[np.abs(x) < tol] = 0.0
    x[np.abs(x - 1.0) < tol] = 1.0
    x[np.abs(x + 1.0) < tol] = -1.0
    return x


def _align_z(axis: FloatArray) -> FloatArray:
    """Return a rotation (3, 3) mapping e_z onto the unit ``axis`` (signed permutation if can)."""
    a = _snap(axis)
    for k, perm in ((2, (0, 1, 2)), (0, (1, 2, 0)), (1, (2, 0, 1))):
        if abs(a[k]) == 1.0:
            R = np.eye(3)[:, perm]  # cyclic permutation: columns (e_{k+1}, e_{k+2}, e_k)
            if a[k] < 0:
                R = R @ np.diag([1.0, -1.0, -1.0])  # then a half turn about the local x
            return R
    helper = np.eye(3)[int(np.argmin(np.abs(a)))]
    b0 = np.cross(helper, a)
    b0 /= np.linalg.norm(b0)
    return np.column_stack([b0, np.cross(a, b0), a])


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
