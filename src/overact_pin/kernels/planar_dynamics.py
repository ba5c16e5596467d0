"""Compiled rigid-body dynamics of planar arms and the closed loop's right-hand side.

For a chain of revolute z joints moving in the plane only the in-plane part of each link's
inertia acts on the joint torques: mass ``m_i`` [kg], centre of mass ``(cx_i, cy_i)`` [m] in the
joint frame and ``Izz_i`` [kg m²] about the centre of mass (``ω × Iω`` and the z offsets have no
z moment). The table ``inertia`` (n, 4) = ``(m, cx, cy, Izz)`` and the geometry table of
:mod:`.planar` give:

- :func:`planar_rnea`: τ = M(q) a + C(q, v) v + g(q), the planar recursive Newton–Euler pass
  (gravity's in-plane part through the base acceleration, like Pinocchio's RNEA);
- :func:`planar_forward`: q̈ = M⁻¹(τ − C v − g), M by composite-rigid-body sums, Cholesky solve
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
from ._linalg import cholesky_lower
from .planar import planar_geometry

#: Relative agreement with Pinocchio demanded by :func:`planar_inertia`.
DYNAMICS_CHECK_RTOL = 1e-11


#: Rows of the work array of :func:`rhs_into` (``(WORK_ROWS, n)``).
WORK_ROWS = 20


@nb.njit(cache=True, error_model="numpy")
def frames(q: Any, geom: Any, inertia: Any, F: Any) -> None:  # pragma: no cover - jit
    """Write the world-frame link vectors of configuration q (n,) into ``F`` (4, n).

    ``F[0], F[1]``: ``p_{i+1} − p_i`` (i < n − 1), ``F[2], F[3]``: centre of mass − ``p_i``;
    the only trigonometry of the dynamics (one cos and sin per joint).
    """
    n = q.shape[0]
    phi = 0.0
    for i in range(n):
        phi += geom[i, 0] + q[i]
        c = math.cos(phi)
        s = math.sin(phi)
        if i + 1 < n:
            tx = geom[i + 1, 1]
            ty = geom[i + 1, 2]
            F[0, i] = c * tx - s * ty
            F[1, i] = s * tx + c * ty
        cx = inertia[i, 1]
        cy = inertia[i, 2]
        F[2, i] = c * cx - s * cy
        F[3, i] = s * cx + c * cy


@nb.njit(cache=True, error_model="numpy")
def rnea_pass(F: Any, v: Any, a: Any, inertia: Any, gx: float, gy: float, S: Any,
              tau: Any) -> None:  # pragma: no cover - jit
    """τ (n,) = M a + C v + g from the link vectors ``F`` (4, n) of :func:`frames`.

    ``(gx, gy)``: the in-plane gravity [m/s²]; ``S`` (4, n) scratch.
    """
    n = v.shape[0]
    fx = S[0]  # m_i a_ci
    fy = S[1]
    om = S[2]
    al = S[3]
    w = 0.0
    dw = 0.0
    for i in range(n):
        w += v[i]
        dw += a[i]
        om[i] = w
        al[i] = dw
    # accelerations: base −g, then a_{p_{i+1}} = a_{p_i} + α × d − ω² d
    ax = -gx
    ay = -gy
    for i in range(n):
        rx = F[2, i]
        ry = F[3, i]
        acx = ax - al[i] * ry - om[i] * om[i] * rx
        acy = ay + al[i] * rx - om[i] * om[i] * ry
        fx[i] = inertia[i, 0] * acx
        fy[i] = inertia[i, 0] * acy
        if i + 1 < n:
            ax = ax - al[i] * F[1, i] - om[i] * om[i] * F[0, i]
            ay = ay + al[i] * F[0, i] - om[i] * om[i] * F[1, i]
    Fx = 0.0  # force of the links beyond i
    Fy = 0.0
    nz = 0.0  # moment of the links beyond i about p_{i+1}
    for i in range(n - 1, -1, -1):
        moment = inertia[i, 3] * al[i] + (F[2, i] * fy[i] - F[3, i] * fx[i]) + nz
        if i + 1 < n:
            moment += F[0, i] * Fy - F[1, i] * Fx
        Fx += fx[i]
        Fy += fy[i]
        nz = moment
        tau[i] = moment


@nb.njit(cache=True, error_model="numpy")
def forward_pass(F: Any, v: Any, tau: Any, inertia: Any, gx: float, gy: float, W: Any,
                 M: Any, L: Any, out: Any) -> bool:  # pragma: no cover - jit
    """q̈ (n,) = M⁻¹ (τ − C v − g) into ``out`` from the link vectors ``F`` (4, n).

    M by the composite-rigid-body sums of the chain, C v + g by one :func:`rnea_pass`, Cholesky
    solve. ``W`` (8, n), ``M``, ``L`` (n, n) scratch. False (and NaN) if M is not positive
    definite.
    """
    n = v.shape[0]
    S = W[:4]
    zero = W[4]
    e = W[5]
    col = W[6]
    b = W[7]
    for i in range(n):
        zero[i] = 0.0
        e[i] = 0.0
    rnea_pass(F, v, zero, inertia, gx, gy, S, col)
    for i in range(n):
        b[i] = tau[i] - col[i]
    # M by the composite-rigid-body sums of a planar chain (the lower triangle, which the
    # factorisation reads): M_ij = Σ_{k ≥ i} Izz_k + m_k (c_k − p_i)·(c_k − p_j) for i ≥ j,
    # with c_k − p_j = r_k + Σ_{j ≤ l < k} d_l accumulated backwards (e, col: x and y)
    for i in range(n):
        for j in range(i + 1):
            M[i, j] = 0.0
    for k in range(n):
        for j in range(k, -1, -1):
            if j == k:
                e[j] = F[2, k]
                col[j] = F[3, k]
            else:
                e[j] = e[j + 1] + F[0, j]
                col[j] = col[j + 1] + F[1, j]
        mk = inertia[k, 0]
        for i in range(k + 1):
            for j in range(i + 1):
                M[i, j] += inertia[k, 3] + mk * (e[i] * e[j] + col[i] * col[j])
    if not cholesky_lower(M, L):
        for i in range(n):
            out[i] = math.nan
        return False
    for i in range(n):  # L z = b, then Lᵀ x = z
        s = b[i]
        for p in range(i):
            s -= L[i, p] * out[p]
        out[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = out[i]
        for p in range(i + 1, n):
            s -= L[p, i] * out[p]
        out[i] = s / L[i, i]
    return True


@nb.njit(cache=True, error_model="numpy")
def planar_rnea(q: Any, v: Any, a: Any, geom: Any, inertia: Any,
                gravity: Any) -> Any:  # pragma: no cover - jit
    """τ (n,) [N m] = M(q) a + C(q, v) v + g(q); ``gravity`` (2,) in-plane part [m/s²]."""
    n = q.shape[0]
    F = np.empty((4, n))
    frames(q, geom, inertia, F)
    tau = np.empty(n)
    rnea_pass(F, v, a, inertia, gravity[0], gravity[1], np.empty((4, n)), tau)
    return tau


@nb.njit(cache=True, error_model="numpy")
def planar_forward(q: Any, v: Any, tau: Any, geom: Any, inertia: Any,
                   gravity: Any) -> Any:  # pragma: no cover - jit
    """q̈ (n,) [rad/s²] = M(q)⁻¹ (τ − C(q, v) v − g(q)) (NaN where M is not positive definite)."""
    n = q.shape[0]
    F = np.empty((4, n))
    frames(q, geom, inertia, F)
    out = np.empty(n)
    forward_pass(F, v, tau, inertia, gravity[0], gravity[1], np.empty((8, n)),
                 np.empty((n, n)), np.empty((n, n)), out)
    return out


@nb.njit(cache=True, error_model="numpy")
def closed_loop_rhs(x: Any, qdot_d: Any, kw: float, geom: Any, inertia_true: Any,
                    inertia_model: Any, gravity: Any) -> Any:  # pragma: no cover - jit
    """ẋ (2n,) = (q̇, q̈) for x = (q, q̇) (2n,), held q̇_d (n,) [rad/s], gain k_w [1/s].

    ``gravity`` (2,): :func:`planar_gravity` of the robot. No measurement noise
    (:func:`rhs_into` takes it).

    τ = RNEA_model(q, q̇, k_w (q̇_d − q̇)), q̈ = forward_true(q, q̇, τ).
    """
    n = qdot_d.shape[0]
    out = np.empty(2 * n)
    zero = np.zeros(n)
    rhs_into(x, qdot_d, zero, zero, False, kw, geom, inertia_true, inertia_model, gravity,
             np.empty((WORK_ROWS, n)), np.empty((2, n, n)), out)
    return out


@nb.njit(cache=True, error_model="numpy")
def low_level_torque(q: Any, v: Any, qdot_d: Any, noise_q: Any, noise_v: Any, kw: float,
                     geom: Any, inertia_model: Any, gravity: Any, W: Any,
                     tau: Any) -> None:  # pragma: no cover - jit
    """τ (n,) = RNEA_model(q_m, q̇_m, k_w (q̇_d − q̇_m)), q_m = q + n_q, q̇_m = q̇ + n_q̇.

    The low-level controller on the measured joints (``W`` (12, n) scratch).
    """
    n = q.shape[0]
    F = W[0:4]
    S = W[4:8]
    qm = W[8]
    vm = W[9]
    acc = W[10]
    for i in range(n):
        qm[i] = q[i] + noise_q[i]
        vm[i] = v[i] + noise_v[i]
        acc[i] = kw * (qdot_d[i] - vm[i])
    frames(qm, geom, inertia_model, F)
    rnea_pass(F, vm, acc, inertia_model, gravity[0], gravity[1], S, tau)


@nb.njit(cache=True, error_model="numpy")
def rhs_into(x: Any, qdot_d: Any, noise_q: Any, noise_v: Any, noisy: bool, kw: float,
             geom: Any, inertia_true: Any, inertia_model: Any, gravity: Any, W: Any, mats: Any,
             out: Any) -> bool:  # pragma: no cover - jit
    """Write the closed loop's ẋ into ``out`` (2n,); False if M(q) is not positive definite.

    With ``noisy`` the controller sees ``q + noise_q``, ``q̇ + noise_v`` (the measurement noise
    held over the interval); without, the true state (the model's link vectors are then those
    of the true configuration). ``W`` (:data:`WORK_ROWS`, n) and ``mats`` (2, n, n) scratch.
    """
    n = qdot_d.shape[0]
    q = x[:n]
    v = x[n:]
    tau = W[19]
    if noisy:
        low_level_torque(q, v, qdot_d, noise_q, noise_v, kw, geom, inertia_model, gravity,
                         W[8:20], tau)
    else:
        F = W[8:12]
        acc = W[12]
        for i in range(n):
            acc[i] = kw * (qdot_d[i] - v[i])
        frames(q, geom, inertia_model, F)
        rnea_pass(F, v, acc, inertia_model, gravity[0], gravity[1], W[13:17], tau)
    Ft = W[0:4]
    frames(q, geom, inertia_true, Ft)
    for i in range(n):
        out[i] = v[i]
    return forward_pass(Ft, v, tau, inertia_true, gravity[0], gravity[1], W[4:12], mats[0],
                        mats[1], out[n:])


def planar_gravity(robot: Robot) -> FloatArray:
    """Return the in-plane part (2,) [m/s²] of the model's gravity (0: horizontal arm)."""
    return np.ascontiguousarray(np.asarray(robot.model.gravity.linear, dtype=float)[:2])


def planar_inertia(robot: Robot, *, check_points: int = 6,
                   geometry: FloatArray | None = None) -> FloatArray:
    """Return the inertia table (n, 4) = (m [kg], cx [m], cy [m], Izz [kg m²]) of a planar arm.

    Read from Pinocchio's ``model.inertias`` of the robot (so an inertia-scaled model robot,
    :meth:`Robot.with_inertia_scale`, gives its own table), then checked against
    :meth:`Robot.inverse_dynamics` and :meth:`Robot.forward_dynamics` at ``check_points``
    deterministic states to :data:`DYNAMICS_CHECK_RTOL` (relative to the largest entry).

    ``geometry``: the robot's :func:`.planar.planar_geometry` if already computed.

    Raises
    ------
    RobotModelError
        Not a planar arm (see :func:`.planar.planar_geometry`) or the planar dynamics do not
        match Pinocchio's.
    """
    geom = planar_geometry(robot) if geometry is None else geometry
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
