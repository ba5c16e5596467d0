"""Which chain of a robot's kinematic tree is controlled: default tip, locked root and branches.

A URDF is a tree of joints. overact_pin controls one end-effector frame and actuates the joints
that move it (its support chain); every other joint is locked (Pinocchio's
``buildReducedModel``), its bodies kept in the dynamics, rigidly attached.

Default end effector ("the tip of the longest kinematic chain"), :func:`default_end_effector`:

1. From the base, follow the child joint with the deepest subtree (most joints below it).
   Where several children tie for the deepest:

   - at the base, they are identical arms: take the first in model order (Baxter: the left
     arm, ``left_s0`` comes before ``right_s0``);
   - below the base, they are a gripper's fingers: stop at this joint (the fingers are locked;
     the Panda stops at ``panda_joint7``, not at a finger).

2. Among the frames the tip joint carries (its body, fixed links, tool frames), follow the
   frame tree the same way: the child frame with the deepest subtree; children that tie for the
   deepest are skipped when a shallower sibling exists (Kinova's fixed finger links beside
   ``j2s6s200_end_effector``), otherwise the first in model order is taken (UR: ``ee_link``
   before ``tool0``). The frame reached is the end effector (the Panda: ``panda_hand_tcp``).

A single-joint gripper (a jaw: so100, z1, TALOS's arm) cannot be told from an arm joint by the
tree's shape: it stays in the chain. Give the frame explicitly to leave it out.

A floating root (``JointModelFreeFlyer``: so100, so101 put the arm on one) is locked at the
identity by :func:`lock_floating_root` (``fixed_base=True`` of the loaders); on a model whose
root is already fixed that is a no-op, recorded as such in :attr:`ChainChoice.notes`.

Example
-------
>>> from overact_pin import Robot
>>> from overact_pin.robot import shipped_urdf
>>> import pinocchio as pin
>>> default_end_effector(pin.buildModelFromUrdf(str(shipped_urdf("planar_3r"))))
'ee'
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidInput, RobotModelError, UnknownName

_LOG = logging.getLogger("overact_pin")

#: Root joint types that make a model's base floating (locked by ``fixed_base=True``).
FLOATING_ROOTS: frozenset[str] = frozenset({"JointModelFreeFlyer", "JointModelPlanar"})

_CONTINUOUS = frozenset({"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ",
                         "JointModelRevoluteUnboundedUnaligned"})


@dataclass(frozen=True)
class ChainChoice:
    """What a loader chose for a robot (recorded as :attr:`Robot.chain`, logged at INFO).

    Attributes
    ----------
    ee_frame
        The end-effector frame (``None`` for a robot built on a general output without one).
    ee_frame_is_default
        True when the caller gave no frame and :func:`default_end_effector` picked it.
    locked
        The joints locked out of the chain, with the value each is locked at, in model order:
        ``(name, value)`` [rad or m] (a continuous joint's value is its angle).
    root
        Name of the floating root joint locked by ``fixed_base=True`` (``None``: none locked).
    notes
        Sentences about the choices, e.g. that ``fixed_base=True`` was a no-op.
    """

    ee_frame: str | None
    ee_frame_is_default: bool = False
    locked: tuple[tuple[str, float], ...] = ()
    root: str | None = None
    notes: tuple[str, ...] = ()

    def describe(self) -> str:
        """One line naming the choices (the loaders log it at INFO).

        Example
        -------
        >>> ChainChoice("tool0", True, (("finger", 0.0),)).describe()
        "end effector 'tool0' (default: tip of the longest chain); locked: finger = 0"
        """
        parts = [f"end effector {self.ee_frame!r}"
                 + (" (default: tip of the longest chain)" if self.ee_frame_is_default else "")]
        if self.root is not None:
            parts.append(f"floating root {self.root!r} locked (fixed base)")
        if self.locked:
            parts.append("locked: " + ", ".join(f"{n} = {v:.4g}" for n, v in self.locked))
        parts.extend(self.notes)
        return "; ".join(parts)


def _children(parents: list[int], count: int) -> dict[int, list[int]]:
    kids: dict[int, list[int]] = {i: [] for i in range(count)}
    for i in range(1, count):
        if parents[i] != i:
            kids[parents[i]].append(i)
    return kids


def _heights(kids: dict[int, list[int]], root: int) -> dict[int, int]:
    """Height of every node below ``root`` (a leaf: 1), without recursion."""
    order, stack = [], [root]
    while stack:
        node = stack.pop()
        order.append(node)
        stack.extend(kids[node])
    height: dict[int, int] = {}
    for node in reversed(order):
        height[node] = 1 + max((height[c] for c in kids[node]), default=0)
    return height


def tip_joint(model: pin.Model) -> int:
    """Index of the joint at the tip of the longest chain (rule 1 of the module docstring)."""
    kids = _children([int(p) for p in model.parents], model.njoints)
    height = _heights(kids, 0)
    joint = 0
    while kids[joint]:
        top = max(height[c] for c in kids[joint])
        best = [c for c in kids[joint] if height[c] == top]
        if len(best) > 1 and joint != 0:
            break  # a gripper's fingers: stop here
        joint = best[0]
    return joint


def default_end_effector(model: pin.Model) -> str:
    """Name of the default end-effector frame: the tip of the longest kinematic chain.

    See the module docstring for the rule (ties at the base, fingers, tool frames).

    Raises
    ------
    RobotModelError
        The model has no joint at all.
    """
    joint = tip_joint(model)
    if joint == 0:
        raise RobotModelError(f"model {model.name!r} has no joint: no chain to control",
                              model=model.name)
    frames = model.frames
    mine = [i for i in range(len(frames)) if int(frames[i].parentJoint) == joint]
    inside = set(mine)
    parents = [int(f.parentFrame) for f in frames]
    kids = {i: [c for c in mine if parents[c] == i and c != i] for i in mine}
    # the frame where the joint's own subtree starts: its first frame whose parent is outside
    start = next(i for i in mine if parents[i] not in inside or parents[i] == i)
    height = _heights(kids, start)
    frame = start
    while kids[frame]:
        top = max(height[c] for c in kids[frame])
        best = [c for c in kids[frame] if height[c] == top]
        rest = [c for c in kids[frame] if height[c] < top]
        if len(best) > 1 and rest:  # tied finger links beside a tool frame: take the tool's
            low = max(height[c] for c in rest)
            frame = next(c for c in rest if height[c] == low)
        else:
            frame = best[0]
    return str(frames[frame].name)


def lock_floating_root(model: pin.Model, geometry: list[Any]) -> tuple[pin.Model, list[Any],
                                                                       str | None]:
    """Lock a floating root joint at the identity: ``(model, geometry models, root name)``.

    A model whose first joint is not floating (:data:`FLOATING_ROOTS`) is returned unchanged
    with root name ``None`` (the caller records the no-op).
    """
    if model.njoints < 2 or model.joints[1].shortname() not in FLOATING_ROOTS:
        return model, geometry, None
    reduced, geoms = _reduce(model, geometry, [1], pin.neutral(model))
    return reduced, geoms, str(model.names[1])


def _reduce(model: pin.Model, geometry: list[Any], lock: list[int],
            q_ref: Any) -> tuple[pin.Model, list[Any]]:
    """``buildReducedModel`` with the geometry when Pinocchio can reduce it, else without it.

    Pinocchio's geometry reduction looks frames up by name and fails on a URDF where a link and
    a joint share a name (so100's ``gripper``): the robot is then built without geometry, with
    a warning (the viewer draws a skeleton), as for a missing mesh.
    """
    if geometry:
        try:
            reduced, geoms = pin.buildReducedModel(model, geometry, lock, q_ref)
            return reduced, list(geoms)
        except (RuntimeError, ValueError) as e:
            warnings.warn(f"robot geometry not kept ({e}); the viewer will draw a simplified "
                          "skeleton", stacklevel=4)
    return pin.buildReducedModel(model, lock, q_ref), []


def _frame_id(model: pin.Model, ee_frame: str) -> int:
    if not model.existFrame(ee_frame):
        frames = [f.name for f in model.frames if f.name != "universe"]
        raise UnknownName(
            f"end-effector frame {ee_frame!r} does not exist; frames: {', '.join(frames)}",
            name=ee_frame, valid=frames,
        )
    return int(model.getFrameId(ee_frame))


def chain_of(model: pin.Model, ee_frame: str) -> list[int]:
    """Joint indices (in model order) of the support chain of ``ee_frame``.

    Raises
    ------
    UnknownName
        ``ee_frame`` is not a frame of the model.
    RobotModelError
        No joint moves ``ee_frame`` (a frame of the fixed base: on no chain).
    """
    fid = _frame_id(model, ee_frame)
    chain = [int(j) for j in model.supports[model.frames[fid].parentJoint] if j != 0]
    if not chain:
        hint = (f"the default end effector is {default_end_effector(model)!r}"
                if model.njoints > 1 else "the model has no joint")
        raise RobotModelError(
            f"end-effector frame {ee_frame!r} is on no chain: it is attached to the fixed base "
            f"(no joint moves it); {hint}", frame=ee_frame)
    return chain


def reduce_to_chain(
    model: pin.Model, ee_frame: str, geometry: list[Any], *,
    locked: Mapping[str, float] | None = None,
) -> tuple[pin.Model, list[Any], tuple[tuple[str, float], ...]]:
    """Lock every joint outside the chain of ``ee_frame`` (and those of ``locked``).

    Parameters
    ----------
    model
        A model with a fixed root.
    ee_frame
        The end-effector frame.
    geometry
        Geometry models to reduce alongside (may be empty).
    locked
        ``{joint name: value}`` [rad or m] for joints to lock at a given value instead of their
        neutral (0; a continuous joint's value is its angle); may name joints of the chain too
        (they leave it). Joints outside the chain not named are locked at neutral.

    Returns
    -------
    tuple
        ``(reduced model, reduced geometry models, ((name, value), ...))``: the locked joints in
        model order with their values.

    Raises
    ------
    UnknownName
        ``ee_frame`` or a joint of ``locked`` does not exist (the message lists the names).
    InvalidInput
        A locked value is not finite or lies outside the joint's limits.
    RobotModelError
        ``ee_frame`` is on no chain, or every joint of its chain is locked.
    """
    chain = chain_of(model, ee_frame)
    given = dict(locked or {})
    names = [str(model.names[j]) for j in range(1, model.njoints)]
    for name in given:
        if name not in names:
            raise UnknownName(f"locked joint {name!r} does not exist; joints: {', '.join(names)}",
                              name=name, valid=names)
    lock = [j for j in range(1, model.njoints)
            if j not in chain or str(model.names[j]) in given]
    if all(j in lock for j in chain):
        raise RobotModelError(
            f"the chain of end-effector frame {ee_frame!r} has no actuated joint: its joints "
            f"{[str(model.names[j]) for j in chain]} are all locked",
            frame=ee_frame, joints=[str(model.names[j]) for j in chain])
    q_ref = pin.neutral(model)
    values = []
    for j in lock:
        name, jm = str(model.names[j]), model.joints[j]
        value = float(given.get(name, 0.0))
        if name in given:
            _check_locked_value(model, j, value)
            if jm.nq == 1:
                q_ref[jm.idx_q] = value
            elif jm.shortname() in _CONTINUOUS:
                q_ref[jm.idx_q:jm.idx_q + 2] = (np.cos(value), np.sin(value))
            else:
                raise InvalidInput(f"locked joint {name!r} ({jm.shortname()}) takes no single "
                                   "value; lock it at its neutral by leaving it out",
                                   name=name, value=value)
        values.append((name, value if jm.nq <= 2 else 0.0))
    if not lock:
        return model, geometry, ()
    reduced, geoms = _reduce(model, geometry, lock, q_ref)
    return reduced, geoms, tuple(values)


def choose_chain(
    model: pin.Model, geometry: list[Any], ee_frame: str | None, *, fixed_base: bool = False,
    locked: Mapping[str, float] | None = None, root_locked: str | None = None,
) -> tuple[pin.Model, list[Any], ChainChoice]:
    """Choose the chain of a loaded model: lock the root if asked, pick the frame, reduce.

    Parameters
    ----------
    model, geometry
        The parsed model and its geometry models (may be empty).
    ee_frame
        The end-effector frame; ``None`` = :func:`default_end_effector`.
    fixed_base
        Lock a floating root joint (:func:`lock_floating_root`); on a model whose root is
        fixed, a no-op stated in :attr:`ChainChoice.notes`.
    locked
        ``{joint: value}`` locked at a given value (see :func:`reduce_to_chain`).
    root_locked
        Name of a floating root the caller already removed (example-robot-data robots are
        re-parsed without it), recorded as :attr:`ChainChoice.root`.

    Returns
    -------
    tuple
        ``(reduced model, reduced geometry, choice)``; the choice is also logged at INFO on
        the ``overact_pin`` logger.

    Raises
    ------
    RobotModelError
        A floating root without ``fixed_base=True`` (the message says so), a frame on no
        chain, or a chain whose joints are all locked.
    UnknownName, InvalidInput
        As :func:`reduce_to_chain`.
    """
    notes: list[str] = []
    root = root_locked
    if fixed_base and root is None:
        model, geometry, root = lock_floating_root(model, geometry)
        if root is None:
            notes.append("fixed_base=True is a no-op: the model's root is already fixed")
    if model.njoints > 1 and model.joints[1].shortname() in FLOATING_ROOTS:
        raise RobotModelError(
            f"joint {model.names[1]!r} is a floating base ({model.joints[1].shortname()}): "
            "load the robot with fixed_base=True to lock it at the identity",
            joint=str(model.names[1]), joint_type=model.joints[1].shortname())
    chosen = ee_frame if ee_frame is not None else default_end_effector(model)
    model, geometry, values = reduce_to_chain(model, chosen, geometry, locked=locked)
    choice = ChainChoice(chosen, ee_frame is None, values, root, tuple(notes))
    _LOG.info("%s: %s", model.name, choice.describe())
    return model, geometry, choice


def _check_locked_value(model: pin.Model, j: int, value: float) -> None:
    name, jm = str(model.names[j]), model.joints[j]
    if not np.isfinite(value):
        raise InvalidInput(f"locked joint {name!r} = {value!r}, expected a finite value",
                           name=name, value=value)
    if jm.nq == 1:
        lo = float(model.lowerPositionLimit[jm.idx_q])
        hi = float(model.upperPositionLimit[jm.idx_q])
        if lo < hi and not lo <= value <= hi:
            raise InvalidInput(f"locked joint {name!r} = {value!r}, expected a value within its "
                               f"limits [{lo:.6g}, {hi:.6g}]", name=name, value=value)


__all__ = ["FLOATING_ROOTS", "ChainChoice", "chain_of", "check_chain", "check_frame",
           "choose_chain", "default_end_effector", "lock_floating_root", "reduce_to_chain",
           "tip_joint"]


def check_frame(model: pin.Model, ee_frame: Any) -> None:
    """Check that ``ee_frame`` names a frame of ``model``.

    Raises
    ------
    UnknownName
        No such frame (the message lists the frames).
    """
    if not isinstance(ee_frame, str) or not model.existFrame(ee_frame):
        frames = [f.name for f in model.frames if f.name != "universe"]
        raise UnknownName(
            f"end-effector frame {ee_frame!r} does not exist; frames: {', '.join(frames)}",
            name=ee_frame,
            valid=frames,
        )


def check_chain(model: pin.Model, frame_id: int, *, joints: Sequence[Any],
                joint_ids: Sequence[int], ee_frame: str | None) -> None:
    """Check that every actuated joint moves the frame ``frame_id`` and that one does.

    ``joints`` are the actuated joints (with a ``name``), ``joint_ids`` their Pinocchio ids.

    Raises
    ------
    RobotModelError
        A joint off the frame's support chain, or no joint at all.
    """
    support = set(model.supports[model.frames[frame_id].parentJoint])
    outside = [j.name for j, jid in zip(joints, joint_ids, strict=True) if jid not in support]
    if outside:
        raise RobotModelError(
            f"joints {outside} do not move the end-effector frame {ee_frame!r}; "
            "lock them (Robot.from_urdf does this automatically)",
            joints=outside,
        )
    if not joints:
        raise RobotModelError(f"frame {ee_frame!r} is moved by no joint")
