"""Compiled closed-form kinematics of planar arms: y, J and H over a batch of configurations.

A planar arm here is a serial chain of revolute joints about parallel z axes with the output
``"xy"`` (the paper's 3R arm). Its geometry is a table ``geometry`` (n + 1, 3): row i < n holds
``(θ_i [rad], tx_i [m], ty_i [m])``, the rotation about z and the in-plane translation of joint
i's placement in the previous joint's frame; row n the end-effector frame's placement in the
last joint's frame. With φ_i = Σ_{j≤i} (θ_j + q_j), joint origins p_i and the end effector p_e
follow by accumulation, and (serial-chain closed forms, as :meth:`Robot.kinematics_batch`)

- ``J[:, k] = e_z × (p_e − p_k) = (−(p_e − p_k)_y, (p_e − p_k)_x)``,
- ``H[:, j, k] = ∂J[:, j]/∂q_k = e_z × J[:, max(j, k)]``.

:func:`planar_geometry` reads the table from a :class:`~overact_pin.Robot` (Pinocchio's joint
and frame placements, public API) and checks the closed form against the robot's own
:meth:`~overact_pin.Robot.kinematics` before returning it.

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot
>>> from overact_pin.kernels.planar import planar_geometry, planar_kinematics
>>> geom = planar_geometry(Robot.planar_3r())
>>> Y, J, H = planar_kinematics(np.zeros((2, 3)), geom)
>>> (Y[0].round(12) + 0.0).tolist(), (H[0, :, 2, 2].round(12) + 0.0).tolist()
([1.2, 0.0], [-0.4, 0.0])
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np

from .._validation import FloatArray
from ..exceptions import RobotModelError
from ..robot import Robot

#: Agreement with Pinocchio demanded by :func:`planar_geometry` [m] (round-off is ~1e-16).
GEOMETRY_CHECK_ATOL = 1e-12


@nb.njit(cache=True, error_model="numpy")
def planar_row(q: Any, geom: Any, y: Any, J: Any, H: Any) -> None:  # pragma: no cover - jit
    """Write y (2,), J (2, n), H (2, n, n) of one configuration q (n,) (compiled)."""
    n = q.shape[0]
    px = 0.0
    py = 0.0
    phi = 0.0
    c = 1.0
    s = 0.0
    for i in range(n):
        tx = geom[i, 1]
        ty = geom[i, 2]
        px += c * tx - s * ty
        py += s * tx + c * ty
        phi += geom[i, 0] + q[i]
        c = math.cos(phi)
        s = math.sin(phi)
        J[0, i] = px  # joint origins, kept in J until p_e is known (no allocation)
        J[1, i] = py
    tx = geom[n, 1]
    ty = geom[n, 2]
    ex = px + (c * tx - s * ty)
    ey = py + (s * tx + c * ty)
    y[0] = ex
    y[1] = ey
    for k in range(n):
        ox = J[0, k]
        oy = J[1, k]
        J[0, k] = -(ey - oy)
        J[1, k] = ex - ox
    for j in range(n):
        for k in range(n):
            mx = j if j > k else k
            H[0, j, k] = -J[1, mx]
            H[1, j, k] = J[0, mx]


@nb.njit(cache=True, error_model="numpy")
def planar_kinematics(Q: Any, geom: Any) -> Any:  # pragma: no cover - jit
    """``(Y (B, 2) [m], J (B, 2, n), H (B, 2, n, n))`` for ``Q`` (B, n) [rad] (compiled).

    ``geom`` (n + 1, 3) from :func:`planar_geometry`.
    """
    B, n = Q.shape
    Y = np.empty((B, 2))
    J = np.empty((B, 2, n))
    H = np.empty((B, 2, n, n))
    for b in range(B):
        planar_row(Q[b], geom, Y[b], J[b], H[b])
    return Y, J, H


def planar_geometry(robot: Robot, *, check_points: int = 8) -> FloatArray:
    """Return the geometry table (n + 1, 3) of a planar arm for the kernels of this module.

    Read from the robot's Pinocchio model (joint placements and the end-effector frame's
    placement), then checked: the closed form must equal :meth:`Robot.kinematics` to
    :data:`GEOMETRY_CHECK_ATOL` at ``check_points`` deterministic configurations.

    Raises
    ------
    RobotModelError
        The robot is not a planar chain of revolute z joints with the output ``"xy"``.

    Example
    -------
    >>> from overact_pin import Robot
    >>> planar_geometry(Robot.planar_3r()).tolist()
    [[0.0, 0.0, 0.0], [0.0, 0.4, 0.0], [0.0, 0.4, 0.0], [0.0, 0.4, 0.0]]
    """
    model = robot.model
    kinds = [model.joints[i].shortname() for i in range(1, model.njoints)]
    if robot.rows != (0, 1) or any(k != "JointModelRZ" for k in kinds) or model.nq != robot.n:
        raise RobotModelError(
            f"robot {robot.name!r} is not a planar arm (revolute z joints, output 'xy'): joints "
            f"{kinds}, output rows {list(robot.rows)}", robot=robot.name)
    rows: list[list[float]] = []
    placements = [model.jointPlacements[i] for i in range(1, model.njoints)]
    placements.append(model.frames[robot.frame_id].placement)
    for pl in placements:
        R = np.asarray(pl.rotation)
        t = np.asarray(pl.translation)
        if abs(R[2, 2] - 1.0) > 1e-15:
            raise RobotModelError(f"robot {robot.name!r}: a placement rotates out of the plane "
                                  f"(R = {R.tolist()})", robot=robot.name)
        rows.append([float(math.atan2(R[1, 0], R[0, 0])), float(t[0]), float(t[1])])
    geom = np.array(rows)
    Q = np.random.default_rng(0).uniform(-np.pi, np.pi, (check_points, robot.n))
    # planar_row, the manoeuvre kernel's own kinematics, on the kernel's argument types: a
    # reproduce compiles it once for both (planar_kinematics would be one more kernel to compile
    # in a cold start, issue 16 item 4)
    n = robot.n
    Y, J, H = np.empty((check_points, 2)), np.empty((check_points, 2, n)), \
        np.empty((check_points, 2, n, n))
    for b, q in enumerate(Q):
        planar_row(q, geom, Y[b], J[b], H[b])
        y, Jr, Hr = robot.kinematics(q)
        err = max(float(np.abs(Y[b] - y).max()), float(np.abs(J[b] - Jr).max()),
                  float(np.abs(H[b] - Hr).max()))
        if not err <= GEOMETRY_CHECK_ATOL:
            raise RobotModelError(
                f"robot {robot.name!r}: the planar closed form differs from Pinocchio by "
                f"{err:.3g} at q = {q.tolist()} (expected ≤ {GEOMETRY_CHECK_ATOL})",
                robot=robot.name, error=err)
    return geom


def planar_geometry_or_none(robot: Robot) -> FloatArray | None:
    """:func:`planar_geometry` of a planar arm, ``None`` for any other robot.

    Example
    -------
    >>> from overact_pin import Robot
    >>> planar_geometry_or_none(Robot.planar_3r()).shape
    (4, 3)
    """
    try:
        return planar_geometry(robot)
    except RobotModelError:
        return None
