"""The batched forward kinematics of a serial chain: y, J, H over B configurations at once.

:meth:`Robot.kinematics_batch <overact_pin.robot.Robot.kinematics_batch>` runs
:func:`_batch_pass` on the plan :func:`_prepare_batch` made once per robot. Pure numpy over the
batch (loops over the joints, none over configurations); every operation is element-wise over
the batch, so a row's result does not depend on the batch size or on the other rows.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import FloatArray
from .loading import _Joint

_NEW, _CONT, _PRIS = 0, 1, 2  # batched pass: joint starts a run / continues it / prismatic


@dataclass(frozen=True)
class _BatchStep:
    """One joint of the batched forward pass (see :func:`_prepare_batch`).

    ``translation`` (3,) places the joint's axis-aligned frame in the previous joint's moved
    frame, then ``rotation`` (its columns, None for the identity) unless the joint continues
    a run of parallel axes, in which case ``theta`` [rad] is the rotation about z instead.
    """

    translation: tuple[float, ...]
    rotation: tuple[tuple[float, ...], ...] | None
    kind: int  # _NEW, _CONT or _PRIS
    theta: float
    need: tuple[bool, bool]  # columns 0 / 1 of the moved frame are used after this joint



@dataclass(frozen=True)
class _BatchPlan:
    """The precomputed pass of one robot (made by :func:`_prepare_batch`).

    Its steps, the first joint's base frame (columns) and origin, the end-effector offset in
    the last joint's frame and the number of rotating joints.
    """

    steps: list[_BatchStep]
    base: list[list[float]]
    origin: list[float]
    ee: tuple[float, ...]
    nrot: int


def _prepare_batch(
    model: pin.Model, joints: Sequence[_Joint], joint_ids: Sequence[int], frame_id: int
) -> _BatchPlan:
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
    parent = model.parents[joint_ids[0]]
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
    for i, j in enumerate(joints):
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
    ee = _snap(prev.T @ np.asarray(model.frames[frame_id].placement.translation))
    trans.append(tuple(float(x) for x in ee))
    # columns 0 / 1 of the moved frame needed after joint i: by the next translation, or by
    # the next joint when it starts a new run / is prismatic (its placement rotation)
    need: list[tuple[bool, bool]] = []
    n = len(joints)
    for i in range(n):
        t_next = trans[i + 1]
        use = [t_next[0] != 0.0, t_next[1] != 0.0]
        if i + 1 < n and kinds[i + 1] != _CONT:
            rot = rots[i + 1]
            for c in (0, 1):
                use[c] = use[c] or rot is None or any(w[c] != 0.0 for w in rot)
        need.append((use[0], use[1]))
    steps = [_BatchStep(trans[i], rots[i], kinds[i], thetas[i], need[i]) for i in range(n)]
    return _BatchPlan(steps, [[float(x) for x in base[:, c]] for c in range(3)],
                      [float(x) for x in origin], trans[n], sum(k != _PRIS for k in kinds))


def _batch_pass(
    plan: _BatchPlan, rows: tuple[int, ...], Q: FloatArray, need_j: bool, need_h: bool
) -> tuple[FloatArray, FloatArray | None, FloatArray | None]:
    """Batched forward pass over ``Q`` (B, n) (validated): ``(Y, J or None, H or None)``.

    Vectors are kept as three entries, each a Python float (a constant: the same for every
    configuration) or a (B,) array; :func:`_fmul`, :func:`_fadd`, :func:`_fsub` fold the
    constants, so structural zeros (the planar arm's z components) cost nothing. Every
    array operation is element-wise over the batch, hence row results do not depend on B.
    """
    B, n = Q.shape
    steps = plan.steps
    QT = Q.T  # (n, B)
    # accumulated angle of each rotating joint (its run's rotation so far), then cos, sin
    # from the half-angle tangent (numpy's tan is vectorised, its sin and cos are not)
    phi = np.empty((plan.nrot, B))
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
    cols: list[list[Any]] = plan.base
    base = cols
    p: list[Any] = plan.origin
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
        tk = plan.ee[k]
        if tk != 0.0:
            ck = cols[k]
            pe = [_fadd(pe[0], _fmul(ck[0], tk)), _fadd(pe[1], _fmul(ck[1], tk)),
                  _fadd(pe[2], _fmul(ck[2], tk))]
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

