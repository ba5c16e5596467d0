"""Compiled batched forward kinematics of a serial chain: y, J, H over a batch of configurations.

The same closed forms as :meth:`Robot.kinematics_batch <overact_pin.robot.Robot.kinematics_batch>`
(the numpy pass :func:`overact_pin.robot.batch._batch_pass` over the plan
:func:`~overact_pin.robot.batch._prepare_batch` made once per robot from Pinocchio's joint
placements and axes), one configuration per loop iteration instead of one joint per numpy
operation. For a revolute joint j, ``J_j = a_j × (p_e − p_j)``, for a prismatic one
``J_j = a_j``; ``H[:, j, k] = a_j × J_k`` for ``k ≥ j`` (0 for a prismatic j), mirrored
(``a_j``, ``p_j``: world axis and origin of joint j, ``p_e``: end effector).

The arithmetic is that of the numpy pass, operation for operation and in the same order: the
accumulated angle φ of a run of parallel axes, cos and sin from the half-angle tangent, the
frame columns rotated by the constant placements (zero entries skipped), the translations
(zero entries skipped). The numpy pass folds the constants 0 and ±1 (:func:`_fmul`); the
kernel multiplies them out, which for finite inputs changes at most the sign of a zero. The
two differ otherwise only where numpy's vectorised ``tan`` and the C library's differ (an ulp
on some CPUs): ``tests/kernels/test_chain.py`` checks y, J, H against the numpy pass to 1e-15
(times the arrays' scale; measured ≤ 3.4e-16) on the planar arm, the Panda (also at a
stretched singular configuration) and a chain with a prismatic joint, bit for bit when the
pass uses the C library's ``tan``, J and H against finite differences once, and that rows do
not depend on the split over threads (bit for bit).

:func:`chain_tables` converts a plan once into flat arrays (cached per plan);
:func:`chain_kinematics` runs the row kernel :func:`chain_rows` on threads
(:func:`~overact_pin.kernels.threads.run_in_threads`).

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot
>>> from overact_pin.kernels.chain import chain_kinematics
>>> robot = Robot.planar_3r()
>>> Y, J, H = chain_kinematics(robot._batch_plan, robot.rows, np.zeros((2, 3)), workers=1)
>>> (Y[0].round(12) + 0.0).tolist(), (H[0, :, 2, 2].round(12) + 0.0).tolist()
([1.2, 0.0], [-0.4, 0.0])
"""

from __future__ import annotations

import math
import weakref
from typing import Any

import numba as nb
import numpy as np

from ..robot.batch import _CONT, _NEW, _PRIS, _BatchPlan
from .threads import run_in_threads, thread_count

#: Flat tables of a plan (see :func:`chain_tables`), by ``id(plan)``; an entry is removed when
#: its plan is garbage-collected (so an id cannot be reused while its entry is alive).
_TABLES: dict[int, tuple[Any, ...]] = {}

#: Rows per thread below which :func:`chain_kinematics` stays in the calling thread (a thread
#: hand-off costs ≈ 50–100 µs; a row of the Panda's y, J, H costs ≈ 0.5 µs, measured).
THREAD_MIN_ROWS = 1024


def chain_tables(plan: _BatchPlan) -> tuple[Any, ...]:
    """Return the flat arrays of ``plan`` for :func:`chain_rows` (computed once per plan).

    ``(trans (n + 1, 3), rots (n, 3, 3), kinds (n,), thetas (n,), base (3, 3), origin (3,))``:
    translations of the steps and the end-effector offset (last row); the placement rotations
    as columns, ``rots[i, c]`` = column c (the identity where the step has none); the kinds
    (``_NEW``, ``_CONT``, ``_PRIS``); the run angles; the first joint's base frame as columns,
    and its origin.
    """
    key = id(plan)
    tables = _TABLES.get(key)
    if tables is not None:
        return tables
    steps = plan.steps
    n = len(steps)
    trans = np.array([st.translation for st in steps] + [plan.ee], dtype=np.float64)
    rots = np.empty((n, 3, 3))
    for i, st in enumerate(steps):
        rots[i] = np.eye(3) if st.rotation is None else np.array(st.rotation, dtype=np.float64)
    kinds = np.array([st.kind for st in steps], dtype=np.int64)
    thetas = np.array([st.theta for st in steps], dtype=np.float64)
    base = np.array(plan.base, dtype=np.float64).reshape(3, 3)
    origin = np.array(plan.origin, dtype=np.float64).reshape(3)
    tables = (trans, rots, kinds, thetas, base, origin)
    _TABLES[key] = tables
    weakref.finalize(plan, _TABLES.pop, key, None)
    return tables


@nb.njit(cache=True, nogil=True, error_model="numpy")
def chain_rows(r0: int, r1: int, Q: Any, trans: Any, rots: Any, kinds: Any, thetas: Any,
               base0: Any, origin: Any, rows: Any, Y: Any, J: Any,
               H: Any) -> None:  # pragma: no cover - jit
    """Write Y[b], J[b], H[b] for the rows ``r0 … r1 − 1`` of ``Q`` (GIL released).

    Tables from :func:`chain_tables`; ``rows`` (m,) the output rows (0, 1, 2: x, y, z).
    """
    n = Q.shape[1]
    m = rows.shape[0]
    cs = np.empty(n)
    sn = np.empty(n)
    cols = np.empty((3, 3))
    base = np.empty((3, 3))
    axes = np.empty((n, 3))
    origins = np.empty((n, 3))
    Jc = np.empty((n, 3))
    p = np.empty(3)
    pe = np.empty(3)
    for b in range(r0, r1):
        q = Q[b]
        # accumulated angle of each rotating joint (its run's rotation so far), cos, sin from
        # the half-angle tangent
        phi = 0.0
        for i in range(n):
            kd = kinds[i]
            if kd == _PRIS:
                continue
            if kd == _NEW:
                phi = q[i]
            elif thetas[i] != 0.0:
                phi = (phi + thetas[i]) + q[i]
            else:
                phi = phi + q[i]
            tq = math.tan(phi * 0.5)
            t2 = tq * tq
            inv = 1.0 / (1.0 + t2)
            cs[i] = (1.0 - t2) * inv
            sn[i] = (tq + tq) * inv
        # pass along the chain: cols = moved frame of the previous joint, p = its position
        for c in range(3):
            p[c] = origin[c]
            for d in range(3):
                cols[c, d] = base0[c, d]
                base[c, d] = base0[c, d]
        for i in range(n):
            for k in range(3):
                tk = trans[i, k]
                if tk != 0.0:
                    for d in range(3):
                        p[d] = p[d] + cols[k, d] * tk
            kd = kinds[i]
            if kd != _CONT:
                for c in range(3):
                    for d in range(3):
                        v = 0.0
                        for k in range(3):
                            wk = rots[i, c, k]
                            if wk != 0.0:
                                v = v + cols[k, d] * wk
                        base[c, d] = v
            for d in range(3):
                axes[i, d] = base[2, d]
                origins[i, d] = p[d]
            if kd == _PRIS:
                qi = q[i]
                for d in range(3):
                    p[d] = p[d] + base[2, d] * qi
                    for c in range(3):
                        cols[c, d] = base[c, d]
                continue
            c_ = cs[i]
            s_ = sn[i]
            for d in range(3):
                b0 = base[0, d]
                b1 = base[1, d]
                cols[0, d] = b0 * c_ + b1 * s_
                cols[1, d] = b1 * c_ - b0 * s_
                cols[2, d] = base[2, d]
        for d in range(3):
            pe[d] = p[d]
        for k in range(3):
            tk = trans[n, k]
            if tk != 0.0:
                for d in range(3):
                    pe[d] = pe[d] + cols[k, d] * tk
        for o in range(m):
            Y[b, o] = pe[rows[o]]
        # J_i = a_i × (p_e − p_i) (revolute), a_i (prismatic): every component, for H
        for i in range(n):
            a0 = axes[i, 0]
            a1 = axes[i, 1]
            a2 = axes[i, 2]
            if kinds[i] == _PRIS:
                Jc[i, 0] = a0
                Jc[i, 1] = a1
                Jc[i, 2] = a2
                continue
            d0 = pe[0] - origins[i, 0]
            d1 = pe[1] - origins[i, 1]
            d2 = pe[2] - origins[i, 2]
            Jc[i, 0] = a1 * d2 - a2 * d1
            Jc[i, 1] = a2 * d0 - a0 * d2
            Jc[i, 2] = a0 * d1 - a1 * d0
        for o in range(m):
            row = rows[o]
            for k in range(n):
                J[b, o, k] = Jc[k, row]
            # H[j, k] = a_j × J_k for k >= j (0 for a prismatic j), mirrored
            r1_ = (row + 1) % 3
            r2_ = (row + 2) % 3
            for j in range(n):
                if kinds[j] == _PRIS:
                    for k in range(j, n):
                        H[b, o, j, k] = 0.0
                        H[b, o, k, j] = 0.0
                    continue
                x1 = axes[j, r1_]
                x2 = axes[j, r2_]
                for k in range(j, n):
                    v = x1 * Jc[k, r2_] - x2 * Jc[k, r1_]
                    H[b, o, j, k] = v
                    H[b, o, k, j] = v


def chain_kinematics(plan: _BatchPlan, rows: Any, Q: Any, *,
                     workers: int | None = None) -> tuple[Any, Any, Any]:
    """``(Y (B, m) [m], J (B, m, n), H (B, m, n, n))`` for ``Q`` (B, n) (compiled).

    ``plan`` is a robot's serial-chain plan (``robot._batch_plan``), ``rows`` its output rows
    (``robot.rows``). Inputs are trusted (no validation: this is the hot loop). Rows are split
    over ``workers`` threads (default :func:`~overact_pin.kernels.threads.thread_count`) when
    there are at least :data:`THREAD_MIN_ROWS` per thread; the numbers do not depend on the
    split. The arrays are fresh and C-contiguous.
    """
    Qc = np.ascontiguousarray(Q, dtype=np.float64)
    B, n = Qc.shape
    trans, rots, kinds, thetas, base, origin = chain_tables(plan)
    rsel = np.asarray(rows, dtype=np.int64)
    m = rsel.shape[0]
    Y = np.empty((B, m))
    J = np.empty((B, m, n))
    H = np.empty((B, m, n, n))
    use = max(1, min(thread_count(workers), B // THREAD_MIN_ROWS))

    def run(bounds: tuple[int, int]) -> None:
        chain_rows(bounds[0], bounds[1], Qc, trans, rots, kinds, thetas, base, origin, rsel,
                   Y, J, H)

    run_in_threads(run, B, use)
    return Y, J, H


__all__ = ["THREAD_MIN_ROWS", "chain_kinematics", "chain_rows", "chain_tables"]
