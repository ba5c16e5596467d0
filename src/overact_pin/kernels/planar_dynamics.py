"""Compiled rigid-body dynamics of planar arms and the closed loop's right-hand side.

For a chain of revolute z joints moving in the plane only the in-plane part of each link's
inertia acts on the joint torques: mass ``m_i`` [kg], centre of mass ``(cx_i, cy_i)`` [m] in the
joint frame and ``Izz_i`` [kg m²] about the centre of mass (``ω × Iω`` and the z offsets have no
z moment). The table ``inertia`` (n, 4) = ``(m, cx, cy, Izz)`` and the geometry table of
:mod:`.planar` give:

- :func:`planar_rnea`: τ = M(q) a + C(q, v) v + g(q), the planar recursive Newton–Euler pass
  (gravity's in-plane part through the base acceleration, like Pinocchio's RNEA);
- :func:`planar_forward`: q̈ = M⁻¹(τ − C v − g), M from n RNEA columns, Cholesky solve
  (Pinocchio's ABA computes the same quantity by another recursion: agreement to round-off);
- :func:`closed_loop_rhs`: ẋ = (q̇, q̈) of the closed loop's rigid body under the low-level
  controller τ = k_w M̂(q)(q̇_d − q̇) + Ĉ(q, q̇) with the model's inertia table (M̂, Ĉ = RNEA of
  the model), integrated by the closed loop's Dormand–Prince scheme.

:func:`planar_inertia` reads the table from a :class:`~overact_pin.Robot` (Pinocchio's
``model.inertias``, public) and checks :func:`planar_rnea` and :func:`planar_forward` against
the robot's own inverse and forward dynamics before returning it.

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot
>>> from overact_pin.kernels.planar import planar_geometry
>>> from overact_pin.kernels.planar_dynamics import (closed_loop_rhs, planar_gravity,
...                                                  planar_inertia)
>>> robot = Robot.planar_3r()
>>> geom, inert, g = planar_geometry(robot), planar_inertia(robot), planar_gravity(robot)
>>> xdot = closed_loop_rhs(np.zeros(6), np.ones(3), 50.0, geom, inert, inert, g)
>>> np.allclose(xdot[3:], 50.0)   # exact model: q̈ = k_w (q̇_d − q̇)
True
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np

from .._validation import FloatArray
from ..exceptions import RobotModelError
from ..robot import Robot
from ._linalg import cholesky_lower, cholesky_solve
from .planar import planar_geometry

#: Relative agreement with Pinocchio demanded by :func:`planar_inertia`.
DYNAMICS_CHECK_RTOL = 1e-11


@nb.njit(cache=True, error_model="numpy")
def planar_rnea(q: Any, v: Any, a: Any, geom: Any, inertia: Any,
                gravity: Any) -> Any:  # pragma: no cover - jit
    """τ (n,) [N m] = M(q) a + C(q, v) v + g(q); ``gravity`` (2,) in-plane part [m/s²]."""
    n = q.shape[0]
    tau = np.empty(n)
    _rnea(q, v, a, geom, inertia, gravity, np.empty((8, n)), tau)
    return tau


@nb.njit(cache=True, error_model="numpy", inline="always")
def _rnea(q: Any, v: Any, a: Any, geom: Any, inertia: Any, gravity: Any, work: Any,
          tau: Any) -> None:  # pragma: no cover - jit
    """:func:`planar_rnea` into ``tau`` (n,) with the work array ``work`` (8, n)."""
    n = q.shape[0]
    dx = work[0]  # p_{i+1} − p_i (world), i < n − 1
    dy = work[1]
    rx = work[2]  # centre of mass − p_i (world)
    ry = work[3]
    fx = work[4]  # m_i a_ci
    fy = work[5]
    om = work[6]
    al = work[7]
    phi = 0.0
    w = 0.0
    dw = 0.0
    for i in range(n):
        phi += geom[i, 0] + q[i]
        w += v[i]
        dw += a[i]
        om[i] = w
        al[i] = dw
        c = math.cos(phi)
        s = math.sin(phi)
        if i + 1 < n:
            tx = geom[i + 1, 1]
            ty = geom[i + 1, 2]
            dx[i] = c * tx - s * ty
            dy[i] = s * tx + c * ty
        cx = inertia[i, 1]
        cy = inertia[i, 2]
        rx[i] = c * cx - s * cy
        ry[i] = s * cx + c * cy
    # accelerations: base −g, then a_{p_{i+1}} = a_{p_i} + α × d − ω² d
    ax = -gravity[0]
    ay = -gravity[1]
    for i in range(n):
        acx = ax - al[i] * ry[i] - om[i] * om[i] * rx[i]
        acy = ay + al[i] * rx[i] - om[i] * om[i] * ry[i]
        fx[i] = inertia[i, 0] * acx
        fy[i] = inertia[i, 0] * acy
        if i + 1 < n:
            ax = ax - al[i] * dy[i] - om[i] * om[i] * dx[i]
            ay = ay + al[i] * dx[i] - om[i] * om[i] * dy[i]
    Fx = 0.0  # force of the links beyond i
    Fy = 0.0
    nz = 0.0  # moment of the links beyond i about p_{i+1}
    for i in range(n - 1, -1, -1):
        moment = inertia[i, 3] * al[i] + (rx[i] * fy[i] - ry[i] * fx[i]) + nz
        if i + 1 < n:
            moment += dx[i] * Fy - dy[i] * Fx
        Fx += fx[i]
        Fy += fy[i]
        nz = moment
        tau[i] = moment


@nb.njit(cache=True, error_model="numpy")
def planar_forward(q: Any, v: Any, tau: Any, geom: Any, inertia: Any,
                   gravity: Any) -> Any:  # pragma: no cover - jit
    """q̈ (n,) [rad/s²] = M(q)⁻¹ (τ − C(q, v) v − g(q))."""
    n = q.shape[0]
    out = np.empty(n)
    _forward(q, v, tau, geom, inertia, gravity, np.empty((11, n)), np.empty((2, n, n)), out)
    return out


@nb.njit(cache=True, error_model="numpy", inline="always")
def _forward(q: Any, v: Any, tau: Any, geom: Any, inertia: Any, gravity: Any, work: Any,
             mats: Any, out: Any) -> None:  # pragma: no cover - jit
    """:func:`planar_forward` into ``out`` (n,); work arrays (11, n) and (2, n, n)."""
    n = q.shape[0]
    M, F = mats[0], mats[1]
    zero = work[8]
    e = work[9]
    h = work[10]
    for i in range(n):
        zero[i] = 0.0
        e[i] = 0.0
    _rnea(q, v, zero, geom, inertia, gravity, work, h)
    rhs = np.empty((n, 1))
    for i in range(n):
        rhs[i, 0] = tau[i] - h[i]
    g0 = np.zeros(2)
    col = out  # scratch until the solution is written
    for k in range(n):
        e[k] = 1.0
        _rnea(q, zero, e, geom, inertia, g0, work, col)
        e[k] = 0.0
        for i in range(n):
            M[i, k] = col[i]
    if not cholesky_lower(M, F):
        for i in range(n):
            out[i] = math.nan
        return
    cholesky_solve(F, rhs)
    for i in range(n):
        out[i] = rhs[i, 0]


@nb.njit(cache=True, error_model="numpy")
def closed_loop_rhs(x: Any, qdot_d: Any, kw: float, geom: Any, inertia_true: Any,
                    inertia_model: Any, gravity: Any) -> Any:  # pragma: no cover - jit
    """ẋ (2n,) = (q̇, q̈) for x = (q, q̇) (2n,), held q̇_d (n,) [rad/s], gain k_w [1/s].

    ``gravity`` (2,): :func:`planar_gravity` of the robot.

    τ = RNEA_model(q, q̇, k_w (q̇_d − q̇)), q̈ = forward_true(q, q̇, τ).
    """
    n = qdot_d.shape[0]
    out = np.empty(2 * n)
    rhs_into(x, qdot_d, kw, geom, inertia_true, inertia_model, gravity, np.empty((11, n)),
             np.empty((2, n, n)), np.empty((2, n)), out)
    return out


@nb.njit(cache=True, error_model="numpy", inline="always")
def rhs_into(x: Any, qdot_d: Any, kw: float, geom: Any, inertia_true: Any, inertia_model: Any,
             gravity: Any, work: Any, mats: Any, vecs: Any,
             out: Any) -> None:  # pragma: no cover - jit
    """:func:`closed_loop_rhs` into ``out`` (2n,); work arrays (11, n), (2, n, n), (2, n)."""
    n = qdot_d.shape[0]
    q = x[:n]
    v = x[n:]
    acc = vecs[0]
    tau = vecs[1]
    for i in range(n):
        acc[i] = kw * (qdot_d[i] - v[i])
    _rnea(q, v, acc, geom, inertia_model, gravity, work, tau)
    for i in range(n):
        out[i] = v[i]
    _forward(q, v, tau, geom, inertia_true, gravity, work, mats, out[n:])


def planar_gravity(robot: Robot) -> FloatArray:
    """Return the in-plane part (2,) [m/s²] of the model's gravity (0: horizontal arm)."""
    return np.ascontiguousarray(np.asarray(robot.model.gravity.linear, dtype=float)[:2])


def planar_inertia(robot: Robot, *, check_points: int = 6) -> FloatArray:
    """Return the inertia table (n, 4) = (m [kg], cx [m], cy [m], Izz [kg m²]) of a planar arm.

    Read from Pinocchio's ``model.inertias`` of the robot (so an inertia-scaled model robot,
    :meth:`Robot.with_inertia_scale`, gives its own table), then checked against
    :meth:`Robot.inverse_dynamics` and :meth:`Robot.forward_dynamics` at ``check_points``
    deterministic states to :data:`DYNAMICS_CHECK_RTOL` (relative to the largest entry).

    Raises
    ------
    RobotModelError
        Not a planar arm (see :func:`.planar.planar_geometry`) or the planar dynamics do not
        match Pinocchio's.
    """
    geom = planar_geometry(robot)
    model = robot.model
    rows = []
    for i in range(1, model.njoints):
        link = model.inertias[i]
        c = np.asarray(link.lever)
        rows.append([float(link.mass), float(c[0]), float(c[1]),
                     float(np.asarray(link.inertia)[2, 2])])
    table = np.array(rows)
    grav = planar_gravity(robot)
    rng = np.random.default_rng(0)
    n = robot.n
    for _ in range(check_points):
        q, v, a = (rng.uniform(-np.pi, np.pi, n) for _ in range(3))
        for mine, ref in ((planar_rnea(q, v, a, geom, table, grav),
                           robot.inverse_dynamics(q, v, a)),
                          (planar_forward(q, v, a, geom, table, grav),
                           robot.forward_dynamics(q, v, a))):
            err = float(np.abs(mine - ref).max())
            if not err <= DYNAMICS_CHECK_RTOL * max(1.0, float(np.abs(ref).max())):
                raise RobotModelError(
                    f"robot {robot.name!r}: the planar dynamics differ from Pinocchio by "
                    f"{err:.3g} at q = {q.tolist()} (expected a planar arm whose links move "
                    "in the plane only)", robot=robot.name, error=err)
    return table
