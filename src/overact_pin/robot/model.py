"""The :class:`Robot` class: a Pinocchio model seen through ``y, J, T, M, C``.

This file holds the constructors and the properties; the methods of :class:`Robot` live in
its bases: kinematics (single and batched, :mod:`.kinematics`), dynamics (:mod:`.dynamics`) and
coordinate conversions (:mod:`.coordinates`); the batched closed forms are in :mod:`.batch`,
model loading in :mod:`.loading`, the chain checks in :mod:`.chains`. The conventions
are in the package docstring (:mod:`overact_pin.robot`).

Example
-------
>>> import numpy as np
>>> from overact_pin.robot import Robot
>>> y, J, H = Robot.planar_3r().kinematics(np.zeros(3))
>>> y.shape, J.shape, H.shape
((2,), (2, 3), (2, 3, 3))
"""

from __future__ import annotations

import functools
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import FloatArray, as_vector
from ..exceptions import InvalidInput
from ..outputs import FramePosition
from .batch import _prepare_batch
from .chains import ChainChoice, check_chain, check_frame
from .dynamics import _Dynamics
from .general import GeneralOutput, check_dimensions, check_support, is_output_object, named_output
from .inertia import check_model
from .kinematics import _Kinematics
from .loading import _actuated_joints, _check_joint_types, _load_erd_model, _load_urdf_model
from .output import NAMED_OUTPUTS, OutputSpec, _output_rows
from .resources import shipped_urdf

#: Wie's skew angle of the CMG pyramid [rad] (54.73°; :mod:`overact_pin.systems.cmg`).
DEFAULT_BETA = float(np.deg2rad(54.73))


class Robot(_Kinematics, _Dynamics):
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
    chain
        What the loader chose (:class:`~overact_pin.robot.chains.ChainChoice`: end effector,
        whether it is the default, locked joints and root), kept as :attr:`chain`; ``None`` =
        ``ChainChoice(ee_frame)`` (nothing chosen, nothing locked).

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
        ee_frame: str | None,
        output: OutputSpec | Any = "position",
        *,
        visual_model: pin.GeometryModel | None = None,
        collision_model: pin.GeometryModel | None = None,
        name: str | None = None,
        source: tuple[str, dict[str, Any]] | None = None,
        inertia_scale: Sequence[float] | None = None,
        chain: ChainChoice | None = None,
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
        obj: Any = None
        if isinstance(output, str) and output in NAMED_OUTPUTS:
            check_frame(model, ee_frame)
            obj = named_output(model, str(ee_frame), output)
        elif is_output_object(output):
            obj = output
            frames = list(getattr(obj, "frames", ()))
            if ee_frame is None and frames:
                ee_frame = str(frames[0])
        if obj is None or ee_frame is not None:
            check_frame(model, ee_frame)
        self.ee_frame = ee_frame
        self.chain = chain if chain is not None else ChainChoice(ee_frame)
        self.frame_id = 0 if ee_frame is None else int(model.getFrameId(ee_frame))
        _check_joint_types(model)
        check_model(model)  # impossible masses, inertias, NaN origins or limits
        self._joints = _actuated_joints(model)
        self._joint_ids = [int(model.getJointId(j.name)) for j in self._joints]
        self._general: GeneralOutput | None = None
        if obj is None:
            self.rows = _output_rows(output)
            self.output_name = (output if isinstance(output, str)
                                else "rows" + str(list(self.rows)))
            check_chain(model, self.frame_id, joints=self._joints, joint_ids=self._joint_ids,
                        ee_frame=ee_frame)
        else:
            self._general = GeneralOutput(obj, model, [j.idx_v for j in self._joints])
            check_support(model, obj, joint_ids=self._joint_ids,
                          names=[j.name for j in self._joints])
            check_dimensions(self._general.m, len(self._joints), obj)
            self.rows = tuple(range(self._general.m))
            self.output_name = (output if isinstance(output, str)
                                else str(getattr(obj, "name", type(obj).__name__)))
        self._identity_q = all(j.kind != "continuous" for j in self._joints) and model.nq == len(
            self._joints
        )
        self._direct = self._identity_q and self._general is None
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
        self._batch_plan = (None if self._general is not None else
                            _prepare_batch(model, self._joints, self._joint_ids, self.frame_id))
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
    def cmg_pyramid(cls, beta: float = DEFAULT_BETA, h0: float = 1.0) -> Robot:
        """Build the four-CMG pyramid cluster: n = 4 gimbal angles, output its momentum (m = 3).

        The model of :func:`overact_pin.systems.cmg.build_model` (skew angle ``beta`` [rad],
        default 54.73°; zero gravity: a spacecraft) with its rotor joints locked
        (:func:`~overact_pin.systems.cmg.lock_rotors`: the rotor angle does not change the
        momentum), and the output h(δ) = Σ_i h0 R_i(δ) s_i [N·m·s] in the bus frame
        (:func:`~overact_pin.systems.cmg.momentum_output`, ``h0`` [N·m·s] per rotor). The locked
        model's gimbal dynamics are exact for a bus held fixed: a spinning rotor's gyroscopic
        torque ω_g × h is perpendicular to its gimbal axis (taken by the bearings).

        Example
        -------
        >>> import numpy as np
        >>> cmg = Robot.cmg_pyramid()
        >>> cmg.n, cmg.m, cmg.joint_names[0]
        (4, 3, 'gimbal1')
        >>> (cmg.output(np.array([-np.pi / 2, 0, np.pi / 2, 0])).round(4) + 0.0).tolist()
        [1.1549, 0.0, 0.0]
        """
        from ..systems import cmg

        model = cmg.lock_rotors(cmg.build_model(beta))
        model.gravity.setZero()
        output = cmg.momentum_output(model, h0=h0)
        output.name = "momentum"  # type: ignore[attr-defined]
        return cls(model, None, output, name="cmg_pyramid",
                   source=("cmg", {"beta": float(beta), "h0": float(h0)}))

    @classmethod
    def from_urdf(
        cls,
        urdf: str | os.PathLike[str],
        ee_frame: str | None = None,
        output: OutputSpec = "position",
        *,
        package_dirs: Sequence[str | os.PathLike[str]] | None = None,
        load_geometry: bool = True,
        name: str | None = None,
        fixed_base: bool = False,
        locked: Mapping[str, float] | None = None,
    ) -> Robot:
        """Build a robot from a URDF file path or a URDF XML string.

        Parameters
        ----------
        urdf
            Path of a ``.urdf`` file, or the XML text itself (anything starting with ``<``).
        ee_frame
            Name of the end-effector frame (a link or a joint of the URDF); ``None`` = the tip
            of the longest kinematic chain
            (:func:`~overact_pin.robot.chains.default_end_effector`), recorded in
            :attr:`chain` and logged at INFO on the ``overact_pin`` logger.
        output
            ``"xy"`` (m = 2), ``"position"`` (m = 3) or explicit rows of the frame position.
        package_dirs
            Folders searched for ``package://`` meshes (visual geometry only).
        load_geometry
            Load visual/collision geometry for the viewer; a missing mesh is a warning and the
            robot is still built without it.
        name
            The robot's label; ``None`` = the file's stem (or the model's name for XML text).
        fixed_base
            Lock a floating root joint at the identity; on a fixed-base model a no-op, stated
            in ``chain.notes``.
        locked
            ``{joint name: value}`` [rad or m]: lock these joints at these values instead of at
            neutral (joints off the end effector's chain are locked in any case; a chain joint
            named here leaves the chain).

        Raises
        ------
        RobotFileNotFound
            The file does not exist.
        RobotModelError
            Malformed XML, a floating base without ``fixed_base=True``, an unsupported joint
            type, an end-effector frame on no chain (attached to the base), or a chain whose
            joints are all locked.
        UnknownName
            ``ee_frame`` or a ``locked`` joint does not exist (the message lists the names),
            or ``output`` is not a known output name.
        InvalidInput
            A ``locked`` value outside its joint's limits.

        Example
        -------
        >>> robot = Robot.from_urdf(shipped_urdf("planar_3r"), "ee", output="xy")
        >>> robot.n, robot.m
        (3, 2)
        """
        model, visual, collision, source, default, chain = _load_urdf_model(
            urdf, ee_frame, output, package_dirs=package_dirs, load_geometry=load_geometry,
            fixed_base=fixed_base, locked=locked)
        return cls(model, chain.ee_frame, output, visual_model=visual, collision_model=collision,
                   name=default if name is None else name, source=source, chain=chain)

    @classmethod
    def from_example_robot_data(
        cls, name: str, ee_frame: str | None = None, output: OutputSpec = "position", *,
        label: str | None = None, fixed_base: bool = False,
        locked: Mapping[str, float] | None = None,
    ) -> Robot:
        """Load a robot shipped by ``example-robot-data-loaders`` (offline), e.g. ``"panda"``.

        Joints outside the end-effector's chain (e.g. Panda's fingers) are locked at neutral
        (or at their ``locked`` value). The robot's :attr:`name` is ``label``, by default
        ``name``. ``ee_frame``, ``fixed_base`` and ``locked`` are as in :meth:`from_urdf`:
        without a frame, the tip of the longest chain; ``fixed_base=True`` for the arms the
        package puts on a floating root (so100, so101).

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
        model, visual, collision, chain = _load_erd_model(name, ee_frame, output,
                                                          fixed_base=fixed_base, locked=locked)
        source = ("erd", {"name": name, "ee_frame": ee_frame, "output": output,
                          "fixed_base": fixed_base,
                          "locked": None if locked is None else dict(locked)})
        return cls(model, chain.ee_frame, output, visual_model=visual, collision_model=collision,
                   name=name if label is None else label, source=source, chain=chain)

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
                     inertia_scale=tuple(float(x) for x in total), chain=self.chain)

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
        end-effector offset) plus the largest stroke of each prismatic joint. For an output
        object (in its own units): the largest ‖y − base_output‖ over 256 configurations drawn
        within the joint limits (±π where unbounded; seed 0), an estimate for plot scales.
        """
        if self._general is not None:
            lim = np.clip(self.q_limits, -np.pi, np.pi)
            Q = np.random.default_rng(0).uniform(lim[:, 0], lim[:, 1], size=(256, self.n))
            d = self.output_batch(Q) - self.base_output
            return round(float(np.max(np.linalg.norm(d, axis=1))), 12)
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
        """Output-space position (m,) [m] of the first actuated joint (the arm's base).

        The same for a :class:`~overact_pin.outputs.FramePosition` output (its rows); for any
        other output object: the output at the neutral configuration q = 0 (the centre of the
        CMG cluster's momentum envelope, h(0) = 0).
        """
        rows = self._rows_idx
        if self._general is not None:
            if not isinstance(self._general.output, FramePosition):
                return np.array(self.output(np.zeros(self.n)))
            rows = np.asarray(self._general.output.rows, dtype=np.intp)
        data = self.model.createData()
        pin.forwardKinematics(self.model, data, pin.neutral(self.model))
        return np.array(data.oMi[self._joint_ids[0]].translation)[rows]

    @functools.cached_property
    def kappa_reference(self) -> float:
        """Characteristic value d_ref of det(J Jᵀ) (units of det(J Jᵀ) / m⁴), 1 on the planar arm.

        The EKF's κ term uses det(J Jᵀ) / d_ref (:mod:`overact_pin.robot.characteristic`).
        Computed on first use (a batch of 1024 configurations), then kept.
        """
        from .characteristic import kappa_reference

        return kappa_reference(self)

    @property
    def neutral(self) -> FloatArray:
        """The zero configuration (n,)."""
        return np.zeros(self.n)

    def __repr__(self) -> str:
        unit = " m" if self._general is None else ""
        return (f"Robot({self.name!r}, n={self.n}, m={self.m}, ee_frame={self.ee_frame!r}, "
                f"output={self.output_name!r}, reach={self.reach:.4g}{unit})")

    def summary(self) -> str:
        """Describe the robot in a few human-readable lines."""
        lines = [repr(self), f"  joints: {', '.join(self.joint_names)}",
                 f"  kinds: {', '.join(self.joint_kinds)}",
                 f"  total mass: {sum(i.mass for i in self.model.inertias):.4g} kg"]
        return "\n".join(lines)


def _rebuild(source: tuple[str, dict[str, Any]], name: str,
             scale: tuple[float, ...] | None) -> Robot:
    kind, kw = source
    if kind == "cmg":
        robot = Robot.cmg_pyramid(**kw)
    elif kind == "urdf":
        robot = Robot.from_urdf(**kw, name=name)
    else:
        robot = Robot.from_example_robot_data(**kw, label=name)
    return robot.with_inertia_scale(scale) if scale is not None else robot

