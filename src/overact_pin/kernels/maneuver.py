"""Compiled open-loop manoeuvre batch of one generation: planar arm, EKF allocator.

The kernel runs what :func:`overact_pin.open_loop.evaluate_batch` runs for the EKF on a planar
arm (spec §1 and §3): P parameter settings × N directions, each row a manoeuvre from ``q0``
under ``ẏ_d = V d_i`` with the kinematic model ``q_{k+1} = q_k + Ts q̇_d``, until the
saturation radius, ``t_max``, or a failure (non-finite rates or the stability monitor of
spec §2 on the posterior covariance P). Rows are independent and run in parallel, each
row's whole manoeuvre in one thread; the kernel releases the GIL and the rows are split over
``workers`` Python threads (:mod:`.threads`).

Per step and row, in the numpy path's order: the EKF step (:func:`.ekf.ekf_core`'s, the step
of the compiled single filter too, bit for bit; here :data:`.ekf_lanes.LANES` rows step
together in :func:`.ekf_lanes.ekf_lanes`, ≈ 1.8× less CPU per row-step) at the current
kinematics, ``q̇ = v1 · (1/Ts)`` (as the single
filter), ``q⁺ = q + Ts q̇``; the monitor's verdict (the sufficient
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
from typing import Any, NamedTuple

import numba as nb
import numpy as np

from .._validation import FloatArray
from ..allocators.ekf import CERTIFY_SHIFT, CERTIFY_TRACE_MARGIN, EKFParams
from ..exceptions import InvalidInput
from ..maneuvers import ManeuverSuite
from ..open_loop import MOTION_THRESHOLD, P_COND_LIMIT, P_GROWTH_LIMIT, BatchEvaluation
from ..robot import Robot
from ._linalg import cholesky_lower
from .ekf_lanes import LANES, chol_lanes, ekf_lanes, lane_work
from .planar import planar_geometry, planar_row
from .threads import run_in_threads, thread_count

_CERTIFY_MIN_TRACE = 1e-200  # as allocators.ekf (trace(P) far from underflow)


@nb.njit(cache=True, error_model="numpy")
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
def _extremes(P: Any) -> Any:  # pragma: no cover - jit
    """``(λ_min, λ_max)`` of a symmetric P, NaN if P is not finite."""
    N = P.shape[0]
    for i in range(N):
        for j in range(N):
            if not math.isfinite(P[i, j]):
                return math.nan, math.nan
    lam = np.linalg.eigvalsh(P)
    return lam[0], lam[N - 1]


@nb.njit(cache=True, error_model="numpy")
def _start_row(r: int, lane: int, q0: Any, dirs: Any, speed: float, geom: Any, QD: Any,
               RD: Any, P0: Any, KAPPA: Any, ts: float, Q: Any, Y: Any, V: Any, P: Any,
               J: Any, H: Any, w: Any, qd: Any, rd: Any, kap: Any, qs: Any, ys: Any, Js: Any,
               Hs: Any) -> None:  # pragma: no cover - jit
    """Load manoeuvre r into ``lane``: q0, v = 0, P = diag(P0[r]), its parameters, y, J, H."""
    m = dirs.shape[1]
    n = q0.shape[0]
    N = 2 * n + m
    for i in range(n):
        qs[i] = q0[i]
        Q[i, lane] = q0[i]
    for i in range(N):
        V[i, lane] = 0.0
        for j in range(N):
            P[i, j, lane] = 0.0
        P[i, i, lane] = P0[r, i]
        qd[i, lane] = QD[r, i]
        rd[i, lane] = RD[r, i]
    for i in range(3):
        kap[i, lane] = KAPPA[r, i]
    for i in range(m):
        w[i, lane] = (speed * dirs[r, i]) * ts
    planar_row(qs, geom, ys, Js, Hs)
    _set_kinematics(lane, ys, Js, Hs, Y, J, H)


@nb.njit(cache=True, error_model="numpy")
def _set_kinematics(lane: int, ys: Any, Js: Any, Hs: Any, Y: Any, J: Any,
                    H: Any) -> None:  # pragma: no cover - jit
    """Copy one configuration's y, J, H into ``lane`` of the lane arrays."""
    m, n = Js.shape
    for a in range(m):
        Y[a, lane] = ys[a]
        for k in range(n):
            J[a, k, lane] = Js[a, k]
            for j in range(n):
                H[a, k, j, lane] = Hs[a, k, j]


@nb.njit(cache=True, error_model="numpy")
def _certified(V: Any, P: Any, scale: Any, row: Any, active: Any, W: Any, T: Any,
               cert: Any) -> None:  # pragma: no cover - jit
    """``cert[l]``: lane l's posterior passes :func:`_monitor_ok`'s Cholesky certificate.

    The certificate's operations per lane (trace, shift, factor of P − shift I); a lane that
    fails it is decided by :func:`_monitor_ok` itself (the eigenvalue rule).
    """
    N = V.shape[0]
    tr = T[0, 0]
    for lane in range(LANES):
        cert[lane] = active[lane]
        if not active[lane]:
            continue
        for i in range(N):
            if not math.isfinite(V[i, lane]):
                cert[lane] = False
        t = 0.0
        for i in range(N):
            t += P[i, i, lane]
        tr[lane] = t
        if not (t > _CERTIFY_MIN_TRACE
                and t * (1.0 + CERTIFY_TRACE_MARGIN) <= P_GROWTH_LIMIT * scale[row[lane]]):
            cert[lane] = False
    for i in range(N):
        for j in range(N):
            for lane in range(LANES):
                W[0, i, j, lane] = P[i, j, lane]
        for lane in range(LANES):
            W[0, i, i, lane] -= (CERTIFY_SHIFT / P_COND_LIMIT) * tr[lane]
    chol_lanes(W, 0, 1, N, T, cert)


@nb.njit(cache=True, error_model="numpy", nogil=True)
def maneuver_rows(r0: int, r1: int, q0: Any, dirs: Any, speed: float, geom: Any, QD: Any,
                  RD: Any, P0: Any, KAPPA: Any, scale: Any, base: Any, ts: float, K: int,
                  radius: float, n_steps: Any, reached: Any, min_cos: Any, time: Any,
                  finite: Any, stable: Any, record: bool, Qrec: Any, Yrec: Any, p_lo: Any,
                  p_hi: Any) -> None:  # pragma: no cover - jit
    """Run manoeuvres ``r0 … r1 − 1``, writing their rows of the outputs (GIL released).

    With ``record``, also the trajectories ``Qrec`` (R, K + 1, n), ``Yrec`` (R, K + 1, m)
    (NaN-filled by the caller) and the extreme eigenvalues ``p_lo``, ``p_hi`` (R,) of the
    posterior covariances over the steps (±inf-filled).

    The rows run :data:`.ekf_lanes.LANES` at a time, one per lane of
    :func:`.ekf_lanes.ekf_lanes` (a lane that ends takes the next row); each row's numbers
    are those of the row run alone (a lane's step is :func:`.ekf.ekf_core`'s, bit for bit).
    """
    m = dirs.shape[1]
    n = q0.shape[0]
    N = 2 * n + m
    inv_ts = 1.0 / ts  # as the single filter: q̇ = v1 · (1 / Ts) (allocators.ekf.EKF)
    L = LANES
    Q, Y = np.empty((n, L)), np.empty((m, L))
    V, P = np.empty((N, L)), np.empty((N, N, L))
    J, H = np.empty((m, n, L)), np.empty((m, n, n, L))
    w, qd, rd, kap = np.empty((m, L)), np.empty((N, L)), np.empty((N, L)), np.empty((3, L))
    W, X, T = lane_work(N)
    kap_out, ok = np.empty(L), np.empty(L, dtype=np.bool_)
    cert = np.empty(L, dtype=np.bool_)
    row = np.empty(L, dtype=np.int64)
    step = np.empty(L, dtype=np.int64)
    active = np.empty(L, dtype=np.bool_)
    for lane in range(L):
        active[lane] = False
        row[lane] = r0
        step[lane] = 0
    qs, ys, Js, Hs = np.empty(n), np.empty(m), np.empty((m, n)), np.empty((m, n, n))
    qn, vs, Ps = np.empty(n), np.empty(N), np.empty((N, N))
    work = np.empty((2, N, N))
    nxt = r0
    while True:
        for lane in range(L):  # refill idle lanes
            while not active[lane] and nxt < r1:
                r = nxt
                nxt += 1
                _start_row(r, lane, q0, dirs, speed, geom, QD, RD, P0, KAPPA, ts, Q, Y, V, P,
                           J, H, w, qd, rd, kap, qs, ys, Js, Hs)
                if record:
                    for i in range(n):
                        Qrec[r, 0, i] = Q[i, lane]
                    for i in range(m):
                        Yrec[r, 0, i] = Y[i, lane]
                d0 = 0.0
                for i in range(m):
                    d0 += (Y[i, lane] - base[i]) * (Y[i, lane] - base[i])
                if math.sqrt(d0) >= radius:
                    reached[r] = True
                    time[r] = 0.0
                elif K > 0:
                    row[lane] = r
                    step[lane] = 0
                    active[lane] = True
        n_active = 0
        for lane in range(L):
            if active[lane]:
                n_active += 1
        if n_active == 0:
            return
        ekf_lanes(n, m, V, P, J, H, w, qd, rd, kap, W, X, T, kap_out, ok)
        _certified(V, P, scale, row, active, W, T, cert)
        for lane in range(L):
            if not active[lane]:
                continue
            r = row[lane]
            k = step[lane]
            fin = True
            for i in range(n):
                qn[i] = Q[i, lane] + ts * (V[i, lane] * inv_ts)
                if not math.isfinite(qn[i]):
                    fin = False
            if record or not cert[lane]:
                for i in range(N):
                    vs[i] = V[i, lane]
                    for j in range(N):
                        Ps[i, j] = P[i, j, lane]
            if record:
                lo, hi = _extremes(Ps)
                if lo < p_lo[r]:  # NaN (a broken P) leaves the record: numpy's fmin/fmax
                    p_lo[r] = lo
                if hi > p_hi[r]:
                    p_hi[r] = hi
            mon = True if cert[lane] else _monitor_ok(vs, Ps, scale[r], work)
            if not (fin and mon):
                finite[r] = fin
                stable[r] = mon
                active[lane] = False
                continue
            planar_row(qn, geom, ys, Js, Hs)
            nrm = 0.0
            dot = 0.0
            for i in range(m):
                d = ys[i] - Y[i, lane]
                nrm += d * d
            nrm = math.sqrt(nrm)
            if nrm > MOTION_THRESHOLD:
                for i in range(m):
                    dot += (ys[i] - Y[i, lane]) * dirs[r, i]
                c = dot / nrm
                if c < min_cos[r]:
                    min_cos[r] = c
            n_steps[r] = k + 1
            for i in range(n):
                Q[i, lane] = qn[i]
            _set_kinematics(lane, ys, Js, Hs, Y, J, H)
            if record:
                for i in range(n):
                    Qrec[r, k + 1, i] = Q[i, lane]
                for i in range(m):
                    Yrec[r, k + 1, i] = Y[i, lane]
            d0 = 0.0
            for i in range(m):
                d0 += (Y[i, lane] - base[i]) * (Y[i, lane] - base[i])
            step[lane] = k + 1
            if math.sqrt(d0) >= radius:
                reached[r] = True
                time[r] = (k + 1) * ts
                active[lane] = False
            elif k + 1 >= K:
                active[lane] = False


class ManeuverRuns(NamedTuple):
    """Per-row outcome of :func:`maneuver_kernel` (R rows).

    ``q`` (R, K + 1, n) [rad], ``y`` (R, K + 1, m) [m] (NaN after a row's end) and ``p_eig_min``,
    ``p_eig_max`` (R,) (NaN for a row that never stepped) only with ``record``; otherwise
    (R, 0, n), (R, 0, m) and NaN.
    """

    n_steps: Any
    reached: Any
    min_cos: FloatArray
    time: FloatArray
    finite: Any
    stable: Any
    q: FloatArray
    y: FloatArray
    p_eig_min: FloatArray
    p_eig_max: FloatArray


def maneuver_kernel(q0: FloatArray, dirs: FloatArray, speed: float, geom: FloatArray,
                    QD: FloatArray, RD: FloatArray, P0: FloatArray, KAPPA: FloatArray,
                    scale: FloatArray, base: FloatArray, ts: float, K: int, radius: float,
                    penalty: float, *, workers: int = 1, record: bool = False) -> ManeuverRuns:
    """R manoeuvres of the EKF on a planar arm, rows split over ``workers`` threads.

    Parameters (float64, C-contiguous): ``q0`` (n,) [rad], ``dirs`` (R, m) unit directions,
    ``speed`` V [m/s], ``geom`` (n + 1, 3), ``QD``, ``RD``, ``P0`` (R, N) covariance diagonals,
    ``KAPPA`` (R, 3) ``(g, e, on)``, ``scale`` (R,) (covariance scale of the growth bound),
    ``base`` (m,) [m], ``ts`` [s], ``K`` steps at most, ``radius`` [m], ``penalty`` [s];
    ``record``: keep the trajectories and the covariance eigenvalues. The kernel releases the
    GIL (the threads run in parallel); a row's numbers do not depend on the split.
    """
    R, m = dirs.shape
    n = q0.shape[0]
    if m > 3:
        raise InvalidInput(f"dirs has {m} columns, expected at most 3 outputs (a planar arm's)",
                           name="dirs", value=dirs.shape)
    n_steps, reached = np.zeros(R, dtype=np.int64), np.zeros(R, dtype=np.bool_)
    min_cos, time = np.ones(R), np.full(R, penalty)
    finite, stable = np.ones(R, dtype=np.bool_), np.ones(R, dtype=np.bool_)
    Qrec = np.full((R, K + 1 if record else 0, n), np.nan)
    Yrec = np.full((R, K + 1 if record else 0, m), np.nan)
    p_lo, p_hi = np.full(R, np.inf), np.full(R, -np.inf)

    def run(bounds: tuple[int, int]) -> None:
        maneuver_rows(bounds[0], bounds[1], q0, dirs, speed, geom, QD, RD, P0, KAPPA, scale,
                      base, ts, K, radius, n_steps, reached, min_cos, time, finite, stable,
                      record, Qrec, Yrec, p_lo, p_hi)

    run_in_threads(run, R, workers)
    p_lo = np.where(np.isinf(p_lo), np.nan, p_lo)
    p_hi = np.where(np.isinf(p_hi), np.nan, p_hi)
    return ManeuverRuns(n_steps, reached, min_cos, time, finite, stable, Qrec, Yrec, p_lo, p_hi)


def planar_maneuvers(robot: Robot, rows: Sequence[EKFParams], directions: FloatArray,
                     suite: ManeuverSuite, *, geometry: FloatArray | None = None,
                     radius: float | None = None, workers: int | None = None,
                     record: bool = False) -> ManeuverRuns:
    """Run R manoeuvres of the EKF on a planar arm (:func:`maneuver_kernel`).

    Row r has the parameters ``rows[r]`` (resolved here) and the direction ``directions[r]``
    (R, m). ``workers`` threads (default :func:`.threads.thread_count`); ``geometry`` and ``radius``
    as :func:`evaluate_planar_batch`.
    """
    q0 = suite.check_robot(robot)
    geom = planar_geometry(robot) if geometry is None else np.ascontiguousarray(geometry)
    # rows repeat their individual's parameters: resolve and tabulate each object once
    index: dict[int, int] = {}
    unique: list[EKFParams] = []
    take = np.empty(len(rows), dtype=np.int64)
    for r, p in enumerate(rows):
        if id(p) not in index:
            index[id(p)] = len(unique)
            unique.append(p.resolve(robot))
        take[r] = index[id(p)]
    d_ref = robot.kappa_reference  # the scale-free κ (1 on the planar arm)

    def table(values: list[Any]) -> FloatArray:
        return np.ascontiguousarray(np.array(values, dtype=float)[take])

    return maneuver_kernel(
        q0, np.ascontiguousarray(directions, dtype=np.float64), float(suite.speed), geom,
        table([p.qd for p in unique]), table([p.rd for p in unique]),
        table([p.p0_diagonal for p in unique]),
        table([[p.kappa_gain / d_ref, p.kappa_exponent, 1.0 if p.kappa else 0.0]
               for p in unique]),
        table([p.covariance_scale() for p in unique]),
        np.asarray(robot.base_output, dtype=np.float64), float(suite.ts),
        int(suite.n_steps_max),
        float(suite.saturation_radius(robot) if radius is None else radius),
        float(suite.penalty_time), workers=thread_count(workers), record=record)


def evaluate_planar_batch(robot: Robot, params_list: Sequence[EKFParams], suite: ManeuverSuite,
                          *, geometry: FloatArray | None = None, radius: float | None = None,
                          workers: int | None = None) -> BatchEvaluation:
    """:func:`overact_pin.open_loop.evaluate_batch` for the EKF on a planar arm, compiled.

    Same rows (individual ``p``'s N manoeuvres are rows ``p·N … p·N + N − 1``), same criteria
    (tested to 1e-10 against the numpy path), the same numbers as the compiled single step
    (:class:`~overact_pin.allocators.EKF` with ``backend="numba"``) replayed manoeuvre by
    manoeuvre, bit for bit (one step function, :func:`.ekf.ekf_core`).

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
        Threads of the kernel (default :func:`.threads.thread_count`: the enclosing
        :func:`.threads.threads_scope`, else numba's thread count).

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
    dirs = suite.directions(robot.m)
    N, P = len(dirs), len(params_list)
    runs = planar_maneuvers(robot, [p for p in params_list for _ in range(N)],
                            np.tile(dirs, (P, 1)), suite, geometry=geometry, radius=radius,
                            workers=workers)
    dev = np.degrees(np.arccos(np.clip(runs.min_cos, -1.0, 1.0))).reshape(P, N)
    time = runs.time.reshape(P, N)
    ok = (runs.finite & runs.stable).reshape(P, N).all(axis=1)
    criteria = np.stack([dev.max(axis=1), time.mean(axis=1)], axis=1)
    return BatchEvaluation(criteria=criteria, feasible=ok, deviation_deg=dev,
                           time_to_saturation=time, reached=runs.reached.reshape(P, N))
