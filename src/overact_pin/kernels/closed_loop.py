"""Compiled closed loop of a planar arm with the EKF allocator: the whole run in one call.

The loop of :func:`overact_pin.closed_loop.simulate_closed_loop` (``dynamics="rigid"``, the
package's Dormand–Prince integrator) for the EKF on a planar arm, step for step in the numpy
loop's order, at each sample ``t_k``:

1. measured joints ``q_m = q + n_q`` (held noise), closed-form kinematics at ``q_m``
   (:func:`.planar.planar_row`: the outer loop's ``h(q_m)`` and the EKF's J, H);
2. the outer loop ``u = C x + D e (+ ẏ_ref)``, ``x⁺ = A x + B e`` with ``e = y_d − h(q_m)``
   (or ``u = ẏ_ref`` in the open loop);
3. the EKF step (:func:`.ekf.ekf_core`, the compiled single filter's step) and
   ``q̇_d = v1 · (1/Ts)``;
4. the pure delay (a ring buffer of whole samples), the rate bounds of the position and rate
   limits at the true ``q`` (:func:`overact_pin.robot.limits.rate_bounds`);
5. the low-level torque at ``t_k⁺`` (:func:`.planar_dynamics.low_level_torque`) and the
   interval's integration (:func:`.dopri5.dopri5_planar_interval`);
6. the inelastic end stops of the position limits.

Python overhead per sample (≈ 40 µs in the loop of :mod:`overact_pin.closed_loop.simulate`)
goes; what remains is the arithmetic (≈ 3 µs of EKF step and ≈ 8 µs of integration per
sample on the paper's arm).

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot
>>> from overact_pin.allocators import make_allocator
>>> from overact_pin.closed_loop import simulate_closed_loop
>>> from overact_pin.references import Ramp
>>> robot = Robot.planar_3r()
>>> ekf = make_allocator("ekf", robot, backend="numba")
>>> run = simulate_closed_loop(robot, ekf, None, Ramp.from_angle(0.3), 0.2, backend="numba")
>>> run.q.shape
(21, 3)
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np

from .dopri5 import dopri5_planar_interval
from .ekf import ekf_core, work_arrays
from .planar import planar_row
from .planar_dynamics import low_level_torque

#: Status codes of :func:`planar_ekf_loop`.
OK, EKF_BROKEN, EKF_NOT_FINITE, INTEGRATION_FAILED = 0, 1, 2, 3


@nb.njit(cache=True, error_model="numpy")
def planar_ekf_loop(q0: Any, ts: float, Yd: Any, Vd: Any, closed: bool, feedforward: bool,
                    Ao: Any, Bo: Any, Co: Any, Do: Any, noise_q: Any, noise_v: Any,
                    noisy: bool, delay_steps: int, q_lim: Any, v_lim: Any, limited: bool,
                    kw: float, geom: Any, inertia_true: Any, inertia_model: Any, gravity: Any,
                    rtol: float, atol: float, TA: Any, TB: Any, TC: Any, TE: Any, v0: Any,
                    P0: Any, qd: Any, rd: Any, kappa: Any, Q: Any, V: Any, U: Any, QD: Any,
                    TAU: Any, PH: Any, KAP: Any) -> Any:  # pragma: no cover - jit
    """Run K = ``len(U)`` samples; return ``(steps done, status, nfev, v, P)``.

    Inputs: ``q0`` (n,) [rad] at rest, ``Yd``, ``Vd`` (K + 1, m) the reference, the outer
    loop's discrete matrices ``Ao``, ``Bo``, ``Co``, ``Do`` (``closed`` False: open loop),
    ``noise_q``, ``noise_v`` (K, n), ``q_lim`` (n, 2), ``v_lim`` (n,), the plant's tables
    (:mod:`.planar_dynamics`), the integrator's tolerances and tableau, the filter's
    ``v0`` (N,), ``P0`` (N, N), ``qd``, ``rd`` (N,), ``kappa`` (3,). Outputs written: ``Q``,
    ``V`` (K + 1, n), ``U`` (K, m), ``QD``, ``TAU`` (K, n), the posterior covariances ``PH``
    (K, N, N) and κ ``KAP`` (K,). ``status``: :data:`OK` or the failure at sample ``steps``.
    """
    K, m = U.shape
    n = q0.shape[0]
    N = v0.shape[0]
    nx = Ao.shape[0]
    inv_ts = 1.0 / ts  # as the single filter: q̇ = v1 · (1 / Ts)
    q = q0.copy()
    vel = np.zeros(n)
    qm = np.empty(n)
    y = np.empty(m)
    J = np.empty((m, n))
    H = np.empty((m, n, n))
    e = np.empty(m)
    u = np.empty(m)
    w = np.empty(m)
    xo = np.zeros(nx)
    xn = np.empty(nx)
    v = v0.copy()
    P = P0.copy()
    v2 = np.empty(N)
    P2 = np.empty((N, N))
    work = work_arrays(N)
    cmd = np.empty(n)
    ring = np.zeros((max(delay_steps, 1), n))
    head = 0
    tw = np.empty((12, n))
    tau = np.empty(n)
    x = np.empty(2 * n)
    nfev = 0
    for i in range(n):
        Q[0, i] = q[i]
        V[0, i] = 0.0
    for k in range(K):
        for i in range(n):
            qm[i] = q[i] + noise_q[k, i]
        planar_row(qm, geom, y, J, H)
        if closed:
            for a in range(m):
                e[a] = Yd[k, a] - y[a]
            for a in range(m):
                s = 0.0
                for j in range(nx):
                    s += Co[a, j] * xo[j]
                t = 0.0
                for b in range(m):
                    t += Do[a, b] * e[b]
                u[a] = s + t
                if feedforward:
                    u[a] = u[a] + Vd[k, a]
            for j in range(nx):
                s = 0.0
                for i in range(nx):
                    s += Ao[j, i] * xo[i]
                t = 0.0
                for b in range(m):
                    t += Bo[j, b] * e[b]
                xn[j] = s + t
            for j in range(nx):
                xo[j] = xn[j]
        else:
            for a in range(m):
                u[a] = Vd[k, a]
        for a in range(m):
            w[a] = u[a] * ts
        kap, ok = ekf_core(v, P, J, H, w, qd, rd, kappa, v2, P2, work)
        if not ok:
            return k, EKF_BROKEN, nfev, v, P
        KAP[k] = kap
        for i in range(N):
            v[i] = v2[i]
            for j in range(N):
                PH[k, i, j] = P2[i, j]
                P[i, j] = P2[i, j]
        fin = True
        for i in range(n):
            QD[k, i] = v[i] * inv_ts
            if not math.isfinite(QD[k, i]):
                fin = False
        if not fin:
            return k, EKF_NOT_FINITE, nfev, v, P
        for a in range(m):
            U[k, a] = u[a]
        for i in range(n):
            if delay_steps > 0:
                cmd[i] = ring[head, i]
                ring[head, i] = QD[k, i]
            else:
                cmd[i] = QD[k, i]
        if delay_steps > 0:
            head = (head + 1) % delay_steps
        for i in range(n):  # rate_bounds at the true q, then the saturation
            vmax = v_lim[i]
            lo = max(-vmax, min((q_lim[i, 0] - q[i]) / ts, vmax))
            hi = min(vmax, max((q_lim[i, 1] - q[i]) / ts, -vmax))
            cmd[i] = min(max(cmd[i], lo), hi)
        low_level_torque(q, vel, cmd, noise_q[k], noise_v[k], kw, geom, inertia_model, gravity,
                         tw, tau)
        for i in range(n):
            TAU[k, i] = tau[i]
            x[i] = q[i]
            x[n + i] = vel[i]
        x1, calls, good = dopri5_planar_interval(x, k * ts, (k + 1) * ts, rtol, atol, TA, TB,
                                                 TC, TE, cmd, noise_q[k], noise_v[k], noisy,
                                                 kw, geom, inertia_true, inertia_model, gravity)
        nfev += calls
        if not good:
            return k, INTEGRATION_FAILED, nfev, v, P
        for i in range(n):
            q[i] = x1[i]
            vel[i] = x1[n + i]
            if limited and (q[i] < q_lim[i, 0] or q[i] > q_lim[i, 1]):
                q[i] = min(max(q[i], q_lim[i, 0]), q_lim[i, 1])
                vel[i] = 0.0
            Q[k + 1, i] = q[i]
            V[k + 1, i] = vel[i]
    return K, OK, nfev, v, P
