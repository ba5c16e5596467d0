"""Loading a robot's Pinocchio model: URDF text or example-robot-data, joint kinds, reduction.

A URDF (a file or its XML text) or an example-robot-data robot becomes a Pinocchio model whose
joints are all supported (revolute, continuous, prismatic; axis-aligned or not), reduced to
the joints that move the end-effector frame (the others locked at neutral or a given value with
Pinocchio's ``buildReducedModel``; which chain, and a floating root, see :mod:`.chains`), with
its optional visual and collision geometry.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import FloatArray
from ..exceptions import RobotFileNotFound, RobotModelError, UnknownName
from .chains import ChainChoice, choose_chain
from .inertia import check_urdf_links
from .native_stderr import captured_stderr, parser_message, replay
from .output import _check_output_name

_REVOLUTE = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}
_PRISMATIC = {"JointModelPX": 0, "JointModelPY": 1, "JointModelPZ": 2}
_CONTINUOUS = {"JointModelRUBX": 0, "JointModelRUBY": 1, "JointModelRUBZ": 2}
_UNALIGNED = {
    "JointModelRevoluteUnaligned": "revolute",
    "JointModelPrismaticUnaligned": "prismatic",
    "JointModelRevoluteUnboundedUnaligned": "continuous",
}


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
    """``(kind, unit axis in the joint frame)`` of a supported 1-DoF joint, else ``None``.

    An unaligned joint's axis is read from its motion subspace ``S`` (6, 1): the angular part
    for a revolute or continuous joint, the linear part for a prismatic one (Pinocchio's
    ``JointModelRevoluteUnboundedUnaligned`` binding has no ``axis`` attribute).
    """
    sn = jm.shortname()
    if sn in _REVOLUTE:
        return "revolute", np.eye(3)[_REVOLUTE[sn]]
    if sn in _PRISMATIC:
        return "prismatic", np.eye(3)[_PRISMATIC[sn]]
    if sn in _CONTINUOUS:
        return "continuous", np.eye(3)[_CONTINUOUS[sn]]
    if sn in _UNALIGNED:
        kind = _UNALIGNED[sn]
        S = np.array(jm.createData().S, dtype=float).reshape(6)
        axis = S[:3] if kind == "prismatic" else S[3:]
        return kind, axis / np.linalg.norm(axis)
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


def missing_meshes(text: str, dirs: Sequence[str]) -> list[str]:
    """Return the mesh file names of a URDF text that are found in none of ``dirs``.

    ``package://pkg/file`` is looked up as ``dir/pkg/file`` (and ``dir/file``), ``file://``
    and absolute names as they are, relative names under each directory.

    Example
    -------
    >>> missing_meshes('<robot name="r"><link name="a"><visual><geometry>'
    ...                '<mesh filename="package://p/m.stl"/></geometry></visual></link></robot>',
    ...                [])
    ['package://p/m.stl']
    """
    import xml.etree.ElementTree as ET

    try:
        root = ET.fromstring(text)
    except ET.ParseError:
        return []
    missing = []
    for mesh in root.iter("mesh"):
        name = mesh.get("filename", "")
        if name.startswith("package://"):
            rest = name.removeprefix("package://")
            tails = [rest, rest.split("/", 1)[-1]]
            found = any((Path(d) / t).is_file() for d in dirs for t in tails)
        elif name.startswith("file://") or Path(name).is_absolute():
            found = Path(name.removeprefix("file://")).is_file()
        else:
            found = any((Path(d) / name).is_file() for d in dirs)
        if not found and name not in missing:
            missing.append(name)
    return missing


def _load_geometry(model: pin.Model, text: str, dirs: list[str]) -> tuple[Any, Any]:
    env = [d for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
    missing = missing_meshes(text, [*dirs, *env])  # Pinocchio searches ROS_PACKAGE_PATH too
    if missing:  # Pinocchio would print the first one and raise an unrelated TypeError
        where = f" (searched {', '.join(repr(d) for d in dirs)})" if dirs else ""
        warnings.warn(f"robot geometry not loaded: mesh file{'s' if len(missing) > 1 else ''} "
                      f"{', '.join(repr(m) for m in missing)} not found{where}; the viewer "
                      "will draw a simplified skeleton (give package_dirs to find them)",
                      stacklevel=3)
        return None, None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            visual = pin.buildGeomFromUrdfString(model, text, pin.GeometryType.VISUAL, dirs)
            collision = pin.buildGeomFromUrdfString(model, text, pin.GeometryType.COLLISION, dirs)
        return visual, collision
    except (RuntimeError, ValueError, OSError, TypeError) as e:
        warnings.warn(f"robot geometry not loaded ({e}); the viewer will draw a simplified "
                      "skeleton", stacklevel=3)
        return None, None



def _parse_urdf(build: Callable[[], pin.Model], where: str, path: Any) -> pin.Model:
    """Run Pinocchio's URDF parser ``build``; a failure is one :class:`RobotModelError`.

    urdfdom's own diagnosis, printed by C++ to stderr, is captured and put into the message
    (:mod:`.native_stderr`); after a successful parse it is printed as before.
    """
    try:
        with captured_stderr() as printed:
            model = build()
    except (RuntimeError, ValueError) as e:
        said = parser_message(printed.text)
        detail = f" (urdfdom: {said})" if said else ""
        raise RobotModelError(f"cannot parse {where} as URDF: {str(e).rstrip('.')}{detail}",
                              path=path) from e
    replay(printed.text)
    return model


def _load_urdf_model(
    urdf: str | os.PathLike[str], ee_frame: str | None, output: Any, *,
    package_dirs: Sequence[str | os.PathLike[str]] | None, load_geometry: bool,
    fixed_base: bool = False, locked: Mapping[str, float] | None = None,
) -> tuple[pin.Model, Any, Any, tuple[str, dict[str, Any]], str, ChainChoice]:
    """Parse, check and reduce a URDF.

    Returns ``(model, visual, collision, source, default name, chain choice)``.
    """
    text, path = _read_urdf(urdf)
    check_urdf_links(text)  # per <link>, before fixed joints merge them into one body
    where = f"{str(path)!r}" if path else "the URDF string"
    model = _parse_urdf(lambda: pin.buildModelFromXML(text), where, path)
    _check_output_name(output)  # fail on a bad output before the (slower) geometry loading
    visual = collision = None
    dirs = [str(d) for d in (package_dirs or [])]
    if path is not None:
        dirs.append(str(Path(path).parent))
    if load_geometry:
        visual, collision = _load_geometry(model, text, dirs)
    model, visual, collision, chain = _choose(model, visual, collision, ee_frame,
                                              fixed_base=fixed_base, locked=locked)
    source = (
        "urdf",
        {
            "urdf": text,
            "ee_frame": ee_frame,
            "output": output,
            "package_dirs": dirs,
            "load_geometry": load_geometry,
            "fixed_base": fixed_base,
            "locked": None if locked is None else dict(locked),
        },
    )
    return model, visual, collision, source, (Path(path).stem if path else model.name), chain


def _load_erd_model(
    name: str, ee_frame: str | None, output: Any, *, fixed_base: bool = False,
    locked: Mapping[str, float] | None = None,
) -> tuple[pin.Model, Any, Any, ChainChoice]:
    """Load, check and reduce an example-robot-data robot: ``(model, visual, collision, chain)``.

    With ``fixed_base=True``, a robot its loader puts on a free flyer (so100, so101) is parsed
    again from its URDF without it (:func:`_erd_without_root`).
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
    _check_output_name(output)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            loader = erd.robots_loader.loader(name)
    except Exception as e:  # noqa: BLE001 - loader raises various types
        raise RobotModelError(f"example-robot-data could not load {name!r}: {e}",
                              name=name) from e
    wrapper = loader.robot
    model, visual, collision = wrapper.model, wrapper.visual_model, wrapper.collision_model
    root = None
    if fixed_base and getattr(loader, "free_flyer", False):
        model, visual, collision, root = _erd_without_root(loader)
    return _choose(model, visual, collision, ee_frame, fixed_base=fixed_base, locked=locked,
                   root=root)


def _choose(model: pin.Model, visual: Any, collision: Any, ee_frame: str | None, *,
            fixed_base: bool, locked: Mapping[str, float] | None,
            root: str | None = None) -> tuple[pin.Model, Any, Any, ChainChoice]:
    """Lock the root if asked, pick the end effector, lock every joint off its chain."""
    geometry = [visual, collision] if visual is not None and collision is not None else []
    model, geoms, chain = choose_chain(model, geometry, ee_frame, fixed_base=fixed_base,
                                       locked=locked, root_locked=root)
    _check_joint_types(model)
    visual, collision = (geoms[0], geoms[1]) if geoms else (None, None)
    return model, visual, collision, chain


def _erd_without_root(loader: Any) -> tuple[pin.Model, Any, Any, str]:
    """Re-parse an example-robot-data robot loaded on a free flyer without it (fixed base).

    The loader's URDF (``df_path``) is parsed again with no root joint, so the arm's base is
    the world; Pinocchio's reduction of the free flyer is not used because it fails on models
    where a link and a joint share a name (so100's ``gripper``).
    """
    path = str(loader.df_path)
    dirs = [os.path.join(str(loader.model_path), "..", "..")]
    model = _parse_urdf(lambda: pin.buildModelFromUrdf(path), repr(path), path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            visual = pin.buildGeomFromUrdf(model, path, pin.GeometryType.VISUAL, dirs)
            collision = pin.buildGeomFromUrdf(model, path, pin.GeometryType.COLLISION, dirs)
        except (RuntimeError, ValueError, OSError):
            visual = collision = None
    return model, visual, collision, str(loader.robot.model.names[1])
