"""Compiled open-loop manoeuvre batch of one generation: planar arm, EKF allocator.

The kernel runs what :func:`overact_pin.open_loop.evaluate_batch` runs for the EKF on a planar
arm (spec §1 and §3): P parameter settings × N directions, each row a manoeuvre from ``q0``
under ``ẏ_d = V d_i`` with the kinematic model ``q_{k+1} = q_k + Ts q̇_d``, until the
saturation radius, ``t_max``, or a failure (non-finite rates or the stability monitor of
spec §2 on the posterior covariance P). Rows are independent and run in parallel
(``prange``), each row's whole manoeuvre in one thread; the thread count is bounded by
``workers`` (:func:`overact_pin.kernels.backend.set_workers`).

Per step and row, in the numpy path's order: the EKF step (:func:`.ekf.ekf_core`) at the
current kinematics, ``q̇ = v1 / Ts``, ``q⁺ = q + Ts q̇``; the monitor's verdict (the sufficient
Cholesky certificate of :func:`~overact_pin.allocators.ekf.certify_covariances`, else the
eigenvalue rule λ_min > λ_max / ``P_COND_LIMIT``, 0 < λ_max ≤ ``P_GROWTH_LIMIT`` × scale, with
``numpy.linalg.eigvalsh``); the planar kinematics at q⁺ (:func:`.planar.planar_row`); the
direction cosine of Δy when ‖Δy‖ > ``MOTION_THRESHOLD``; the saturation test.

Example
-------
>>> from overact_pin import Robot
>>> from overact_pin.allocators import EKFParams
>>> from overact_pin.maneuvers import ManeuverSuite
>>> from overact_pin.kernels.maneuver import evaluate_planar_batch
>>> ev = evaluate_planar_batch(Robot.planar_3r(), [EKFParams()] * 2,
...                            ManeuverSuite(n_directions=4))
>>> ev.criteria.shape, ev.feasible.tolist()
((2, 2), [True, True])
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numba as nb
import numpy as np

from .._validation import FloatArray
from ..allocators.ekf import CERTIFY_SHIFT, CERTIFY_TRACE_MARGIN, EKFParams
from ..exceptions import InvalidInput
from ..maneuvers import ManeuverSuite
from ..open_loop import MOTION_THRESHOLD, P_COND_LIMIT, P_GROWTH_LIMIT, BatchEvaluation
from ..robot import Robot
from ._linalg import cholesky_lower
from .backend import set_workers
from .ekf import ekf_core, work_arrays
from .planar import planar_geometry, planar_row

_CERTIFY_MIN_TRACE = 1e-200  # as allocators.ekf (trace(P) far from underflow)


@nb.njit(cache=True, error_model="numpy", inline="always")
def _monitor_ok(v: Any, P: Any, scale: float, work: Any) -> bool:  # pragma: no cover - jit
    """Return the verdict of ``open_loop``'s monitor on one posterior (state v, covariance P)."""
    N = v.shape[0]
    for i in range(N):
        if not math.isfinite(v[i]):
            return False
    bound = P_GROWTH_LIMIT * scale
    tr = 0.0
    for i in range(N):
        tr += P[i, i]
    if tr > _CERTIFY_MIN_TRACE and tr * (1.0 + CERTIFY_TRACE_MARGIN) <= bound:
        shift = (CERTIFY_SHIFT / P_COND_LIMIT) * tr
        M = work[0]
        for i in range(N):
            for j in range(N):
                M[i, j] = P[i, j]
            M[i, i] -= shift
        # P is exactly symmetric (mirrored by the step): a non-finite entry is in the lower
        # triangle, which the factorisation reads, and makes it fail
        if cholesky_lower(M, work[1]):
            return True
    for i in range(N):
        for j in range(N):
            if not math.isfinite(P[i, j]):
                return False
    lam = np.linalg.eigvalsh(P)
    lo = lam[0]
    hi = lam[N - 1]
    return lo > hi / P_COND_LIMIT and hi > 0.0 and not hi > bound


@nb.njit(cache=True, error_model="numpy")
def _maneuver_row(r: int, q0: Any, dirs: Any, speed: float, geom: Any, QD: Any, RD: Any,
                  P0: Any, KAPPA: Any, scale: Any, base: Any, ts: float, K: int, radius: float,
                  n_steps: Any, reached: Any, min_cos: Any, time: Any, finite: Any,
                  stable: Any) -> None:  # pragma: no cover - jit
    """Run manoeuvre ``r`` of :func:`maneuver_kernel`, writing row ``r`` of its outputs."""
    m = dirs.shape[1]
    n = q0.shape[0]
    N = 2 * n + m
    q = q0.copy()
    qn = np.empty(n)
    y = np.empty(m)
    yn = np.empty(m)
    J = np.empty((m, n))
    H = np.empty((m, n, n))
    v = np.zeros(N)
    P = np.zeros((N, N))
    for i in range(N):
        P[i, i] = P0[r, i]
    v2 = np.empty(N)
    P2 = np.empty((N, N))
    W, X, wv = work_arrays(N)
    work = np.empty((2, N, N))
    w = np.empty(m)
    for i in range(m):
        w[i] = (speed * dirs[r, i]) * ts
    planar_row(q, geom, y, J, H)
    d0 = 0.0
    for i in range(m):
        d0 += (y[i] - base[i]) * (y[i] - base[i])
    if math.sqrt(d0) >= radius:
        reached[r] = True
        time[r] = 0.0
        return
    for k in range(K):
        ekf_core(v, P, J, H, w, QD[r], RD[r], KAPPA[r], v2, P2, W, X, wv)
        fin = True
        for i in range(n):
            qn[i] = q[i] + ts * (v2[i] / ts)
            if not math.isfinite(qn[i]):
                fin = False
        mon = _monitor_ok(v2, P2, scale[r], work)
        if not (fin and mon):
            finite[r] = fin
            stable[r] = mon
            break
        v, v2 = v2, v
        P, P2 = P2, P
        planar_row(qn, geom, yn, J, H)
        nrm = 0.0
        dot = 0.0
        for i in range(m):
            d = yn[i] - y[i]
            nrm += d * d
        nrm = math.sqrt(nrm)
        if nrm > MOTION_THRESHOLD:
            for i in range(m):
                dot += (yn[i] - y[i]) * dirs[r, i]
            c = dot / nrm
            if c < min_cos[r]:
                min_cos[r] = c
        n_steps[r] = k + 1
        q, qn = qn, q
        y, yn = yn, y
        d0 = 0.0
        for i in range(m):
            d0 += (y[i] - base[i]) * (y[i] - base[i])
        if math.sqrt(d0) >= radius:
            reached[r] = True
            time[r] = (k + 1) * ts
            break


@nb.njit(cache=True, error_model="numpy", parallel=True)
def maneuver_kernel(q0: Any, dirs: Any, speed: float, geom: Any, QD: Any, RD: Any, P0: Any,
                    KAPPA: Any, scale: Any, base: Any, ts: float, K: int, radius: float,
                    penalty: float) -> Any:  # pragma: no cover - jit
    """R manoeuvres of the EKF on a planar arm, rows in parallel.

    Parameters (float64, C-contiguous): ``q0`` (n,) [rad], ``dirs`` (R, m) unit directions,
    ``speed`` V [m/s], ``geom`` (n + 1, 3), ``QD``, ``RD``, ``P0`` (R, N) covariance diagonals,
    ``KAPPA`` (R, 3) ``(g, e, on)``, ``scale`` (R,) (covariance scale of the growth bound),
    ``base`` (m,) [m], ``ts`` [s], ``K`` steps at most, ``radius`` [m], ``penalty`` [s].

    Returns
    -------
    n_steps (R,) int64, reached (R,) bool, min_cos (R,), time (R,) [s], finite (R,) bool,
    stable (R,) bool
    """
    R = dirs.shape[0]
    n_steps = np.zeros(R, dtype=np.int64)
    reached = np.zeros(R, dtype=np.bool_)
    min_cos = np.ones(R)
    time = np.full(R, penalty)
    finite = np.ones(R, dtype=np.bool_)
    stable = np.ones(R, dtype=np.bool_)
    # the loop body is one call: the parallel lowering stays small (compile time)
    for r in nb.prange(R):
        _maneuver_row(r, q0, dirs, speed, geom, QD, RD, P0, KAPPA, scale, base, ts, K, radius,
                      n_steps, reached, min_cos, time, finite, stable)
    return n_steps, reached, min_cos, time, finite, stable


def covariance_scale(params: Sequence[EKFParams]) -> FloatArray:
    """Per-row ``max(Qd ∪ P0)`` (P0 when given explicitly), as ``open_loop`` bounds λ_max(P)."""
    return np.array([max(max(p.qd or ()), max(p.p0 or (), default=-np.inf))
                     for p in params], dtype=float)


def evaluate_planar_batch(robot: Robot, params_list: Sequence[EKFParams], suite: ManeuverSuite,
                          *, geometry: FloatArray | None = None, radius: float | None = None,
                          workers: int | None = None) -> BatchEvaluation:
    """:func:`overact_pin.open_loop.evaluate_batch` for the EKF on a planar arm, compiled.

    Same rows (individual ``p``'s N manoeuvres are rows ``p·N … p·N + N − 1``), same criteria
    (tested to 1e-10 against the numpy path).

    Parameters
    ----------
    robot
        A planar arm (:func:`.planar.planar_geometry` accepts it).
    params_list
        P :class:`~overact_pin.allocators.EKFParams`.
    suite
        The manoeuvres.
    geometry
        The robot's planar geometry table if already computed (saves its check).
    radius
        ``suite.saturation_radius(robot)`` [m] if already computed (it costs ≈ 0.2–0.5 s per
        call for the default ``reach=None``: worth computing once per tuning run).
    workers
        Threads of the kernel (default: numba's current setting).

    Returns
    -------
    BatchEvaluation
        ``criteria`` (P, 2) = (max deviation [deg], mean time to saturation [s]), ``feasible``
        (P,) and the per-direction values (P, N).

    Raises
    ------
    InvalidInput
        Empty ``params_list`` or a parameter set that is not an ``EKFParams``.
    """
    params_list = list(params_list)
    if not params_list:
        raise InvalidInput("params_list is empty, expected at least one parameter setting",
                           name="params_list", value=params_list)
    for i, p in enumerate(params_list):
        if not isinstance(p, EKFParams):
            raise InvalidInput(f"params_list[{i}] is a {type(p).__name__}, expected EKFParams",
                               name="params_list", value=p)
    q0 = suite.check_robot(robot)
    geom = planar_geometry(robot) if geometry is None else np.ascontiguousarray(geometry)
    if workers is not None:
        set_workers(workers)
    res = [p.resolve(robot) for p in params_list]
    dirs = suite.directions(robot.m)
    N, P = len(dirs), len(res)
    QD = np.repeat(np.array([p.qd for p in res], dtype=float), N, axis=0)
    RD = np.repeat(np.array([p.rd for p in res], dtype=float), N, axis=0)
    P0 = np.repeat(np.array([p.p0_diagonal for p in res], dtype=float), N, axis=0)
    d_ref = robot.kappa_reference  # the scale-free κ (1 on the planar arm)
    KAPPA = np.repeat(np.array([[p.kappa_gain / d_ref, p.kappa_exponent, 1.0 if p.kappa else 0.0]
                                for p in res]), N, axis=0)
    scale = np.repeat(covariance_scale(res), N)
    n_steps, reached, min_cos, time, finite, stable = maneuver_kernel(
        q0, np.ascontiguousarray(np.tile(dirs, (P, 1))), float(suite.speed), geom, QD, RD, P0,
        KAPPA, scale, np.asarray(robot.base_output, dtype=np.float64), float(suite.ts),
        int(suite.n_steps_max),
        float(suite.saturation_radius(robot) if radius is None else radius),
        float(suite.penalty_time))
    dev = np.degrees(np.arccos(np.clip(min_cos, -1.0, 1.0))).reshape(P, N)
    time = time.reshape(P, N)
    ok = (finite & stable).reshape(P, N).all(axis=1)
    criteria = np.stack([dev.max(axis=1), time.mean(axis=1)], axis=1)
    return BatchEvaluation(criteria=criteria, feasible=ok, deviation_deg=dev,
                           time_to_saturation=time, reached=reached.reshape(P, N))
