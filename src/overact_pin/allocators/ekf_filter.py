"""The EKF allocator's step (spec §2, paper eqs 7–9): one implementation for one filter and a stack.

:func:`ekf_update` is the only statement of the filter's equations in numpy. It runs on a single
filter (arrays without a leading axis) and on a stack of B filters (a leading (B,) axis) alike:
the few operations whose fastest numpy form differs between the two — matrix products, the
linear solve of the gain and the Cholesky factor of P⁻ — come from a :class:`Linalg` bundle,
:data:`SINGLE` or :data:`STACK`. The compiled kernels (:mod:`overact_pin.kernels.ekf`)
transcribe the same equations into loops and are tested against this function.

The arrangement exploits spec §2's structure:

- A and Q are diagonal: ``P⁻ = (a aᵀ)∘P + diag(Qd)`` and ``v⁻ = a∘v + B w``.
- C is written into a preallocated array whose constant identity blocks are set once.
- ``h(v⁻) = C v⁻ + [0; v1⁻∘v1⁻; 0]``, so the innovation costs one product with C.
- ``Kᵀ`` solves ``S Kᵀ = C P⁻`` (S symmetric positive definite; never inverted): a Cholesky
  solve (LAPACK ``dposv``) for one filter, an LU solve (``numpy.linalg.solve``) over a stack
  (one call for all rows; the two agree to round-off).
- The Joseph form ``(I − K C) P⁻ (I − K C)ᵀ + K R Kᵀ`` (valid for any gain) is evaluated in
  factored form: with the Cholesky factor P⁻ = F Fᵀ it equals X Xᵀ for
  X = [(I − K C) F, K R^½], which numpy computes with a symmetric rank-k product, so P is
  exactly symmetric and positive semi-definite by construction.

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot
>>> robot = Robot.planar_3r()
>>> st = Structure(robot.n, robot.m)
>>> qd, rd = np.full(st.N, 1e-4), np.full(st.N, 1e-3)
>>> work = st.work((), qd, rd)
>>> _, J, T = robot.kinematics(np.array([0.1, 0.5, 0.5]))
>>> v, P, kap, info = ekf_update(st, SINGLE, np.zeros(st.N), np.diag(qd), J, T,
...                              np.array([0.005, 0.0]), work, (1000.0, 5.0, 1.0))
>>> info is None, v.shape, bool(np.all(P == P.T))
(True, (8,), True)
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple, cast

import numpy as np
from numpy import multiply, negative, subtract
from scipy.linalg import lapack

from .._validation import FloatArray
from .base import det_rows, det_small

# Diagonal of the state transition A = blockdiag(2/3 I_n, 4/9 I_n, 1/2 I_m) (spec §2, eq 7).
A_BLOCKS = (2.0 / 3.0, 4.0 / 9.0, 0.5)


class Work(NamedTuple):
    """Constants, buffers and views of :func:`ekf_update` for one filter or a stack (lead ``…``).

    Built by :meth:`Structure.work`; a tuple so that the step unpacks it at C speed.
    """

    Qm: FloatArray  # (…, N, N) diag(Qd)
    Rm: FloatArray  # (…, N, N) diag(Rd)
    sqrt_rd: FloatArray  # (…, 1, N) or (N,) √Rd, broadcast over the rows of K
    vm: FloatArray  # (…, N) prior state buffer
    vm3: FloatArray  # view: its v3 block (…, m)
    C: FloatArray  # (…, N, N) preallocated C
    Ct: FloatArray  # view Cᵀ
    C_J: FloatArray  # view: −J block (…, m, n)
    C_H: FloatArray  # view: −½H block (…, m, n)
    C_diag: FloatArray  # view: diagonal of −2 diag(v1⁻) (…, n)
    zbuf: FloatArray  # (…, N) z − [0; v1∘v1; 0]
    z1: FloatArray  # its m1 block view (…, m)
    z2: FloatArray  # m2 block (…, n)
    z3: FloatArray  # m3 block (…, n)
    X: FloatArray  # (…, N, 2N) factored Joseph form
    X_L: FloatArray  # view X[…, :N]
    X_K: FloatArray  # view X[…, N:]
    Xt: FloatArray  # view Xᵀ


class Structure:
    """Constant arrays of the filter for n joints, m outputs (shared by single and stack)."""

    def __init__(self, n: int, m: int) -> None:
        self.n, self.m, self.N = n, m, 2 * n + m
        self.a = np.repeat(A_BLOCKS, [n, n, m])  # (N,) diagonal of A
        self.aa = np.outer(self.a, self.a)  # (N, N): A P Aᵀ = (a aᵀ)∘P
        self.eye = np.eye(self.N)

    def work(self, lead: tuple[int, ...], qd: FloatArray, rd: FloatArray) -> Work:
        """Return the :class:`Work` of filters with leading shape ``lead`` (``()``: one filter).

        ``qd``, ``rd`` are the diagonals of Q and R, shaped ``lead + (N,)``.
        """
        n, m, N = self.n, self.m, self.N
        C = np.zeros((*lead, N, N))
        C[..., :m, 2 * n:] = np.eye(m)  # m1 row: + I_m on v3
        C[..., m:m + n, n:2 * n] = np.eye(n)  # m2 row: + I_n on v2
        C[..., m + n:, :n] = np.eye(n)  # m3 row: + I_n on v1
        diag = np.einsum("...ii->...i", C[..., m:m + n, :n])  # writable view
        qd, rd = np.asarray(qd, dtype=float), np.asarray(rd, dtype=float)
        sqrt_rd = np.sqrt(rd) if not lead else np.sqrt(rd)[..., None, :]
        vm = np.zeros((*lead, N))
        zbuf = np.zeros((*lead, N))
        X = np.zeros((*lead, N, 2 * N))
        return Work(qd[..., :, None] * self.eye, rd[..., :, None] * self.eye, sqrt_rd, vm,
                    vm[..., 2 * n:], C, np.swapaxes(C, -1, -2), C[..., :m, :n],
                    C[..., :m, n:2 * n], diag, zbuf, zbuf[..., :m], zbuf[..., m:m + n],
                    zbuf[..., m + n:], X, X[..., :N], X[..., N:], np.swapaxes(X, -1, -2))


class Linalg(NamedTuple):
    """The operations of :func:`ekf_update` whose fastest numpy form depends on the layout."""

    dot: Callable[[Any, Any], Any]  # matrix product
    matvec: Callable[[Any, Any], Any]  # A x
    tmatvec: Callable[[Any, Any], Any]  # T v1 for T (…, m, n, n), v1 (…, n)
    vecmat: Callable[[Any, Any], Any]  # xᵀ A
    det: Callable[[Any], Any]  # det(J Jᵀ), shaped like κ's parameters
    fill: Callable[[Any, Any], Any]  # write κ into the m3 block of z
    factor: Callable[[Any, Any, Any], Any]  # (S, U, P⁻) -> (Kᵀ = S⁻¹U, chol(P⁻), info)


def _factor_single(S: FloatArray, U: FloatArray, Pm: FloatArray) -> Any:
    """Kᵀ by Cholesky (``dposv``), F = chol(P⁻) (``dpotrf``); info ``None`` or LAPACK's codes."""
    _, Kt, info = lapack.dposv(S, U)
    F, info_f = lapack.dpotrf(Pm, 1)  # lower
    return Kt, F, ((info, info_f) if info or info_f else None)


def _solve_stack(S: FloatArray, U: FloatArray) -> FloatArray:
    """Solve S X = U for a stack of symmetric positive definite S (LU, ``numpy.linalg.solve``).

    Rows that cannot be solved come back NaN (flagged by the monitor) instead of failing the
    stack.
    """
    try:
        return cast(FloatArray, np.linalg.solve(S, U))
    except np.linalg.LinAlgError:
        X = np.full_like(U, np.nan)
        for b in range(S.shape[0]):
            try:
                X[b] = np.linalg.solve(S[b], U[b])
            except np.linalg.LinAlgError:
                continue
        return X


def _cholesky_stack(P: FloatArray) -> FloatArray:
    """Lower Cholesky factors of a stack of matrices; NaN where not positive definite."""
    try:
        return cast(FloatArray, np.linalg.cholesky(P))
    except np.linalg.LinAlgError:
        F = np.full_like(P, np.nan)
        for b in range(P.shape[0]):
            try:
                F[b] = np.linalg.cholesky(P[b])
            except np.linalg.LinAlgError:
                continue
        return F


#: One filter: ``np.dot`` (less call overhead than ``@`` on small 2-D arrays), Python-float
#: determinant, Cholesky solve; a breakdown is reported through ``info``.
SINGLE = Linalg(
    dot=np.dot,
    matvec=np.dot,
    tmatvec=np.dot,
    vecmat=np.dot,
    det=lambda M: det_rows(M.tolist()),
    fill=np.ndarray.fill,
    factor=_factor_single,
)

#: A stack (B, …): ``np.matmul`` over the rows, κ's parameters shaped (B, 1), LU solve; a row
#: that breaks down becomes NaN (``info`` is always ``None``).
STACK = Linalg(
    dot=np.matmul,
    matvec=lambda A, x: (A @ x[..., :, None])[..., 0],
    tmatvec=lambda T, v1: (T @ v1[..., None, :, None])[..., 0],
    vecmat=lambda x, A: (x[..., None, :] @ A)[..., 0, :],
    det=lambda M: det_small(M)[..., None],
    fill=np.copyto,
    factor=lambda S, U, Pm: (_solve_stack(S, U), _cholesky_stack(Pm), None),
)


def ekf_update(st: Structure, la: Linalg, v: FloatArray, P: FloatArray, J: FloatArray,
               T: FloatArray, bw: FloatArray, work: Work,
               kappa: tuple[Any, Any, Any]) -> tuple[FloatArray, FloatArray, Any, Any]:
    """One EKF step of spec §2, for one filter (``la = SINGLE``) or a stack (``STACK``).

    Parameters
    ----------
    st
        The filter's constant structure (n, m, A).
    la
        :data:`SINGLE` (arrays without a leading axis) or :data:`STACK` (leading (B,) axis).
    v, P
        Posterior state (…, N) and covariance (…, N, N) of the previous step (not modified).
    J, T
        Jacobian (…, m, n) and Hessian (…, m, n, n) at the measured configuration.
    bw
        ``B w`` on the v3 block: ½ ẏ_d Ts (…, m) [m].
    work
        :meth:`Structure.work` of the same layout (buffers are overwritten).
    kappa
        ``(gain, exponent, on)``: floats for one filter, (B, 1) arrays for a stack; ``on`` is
        1.0 or 0.0.

    Returns
    -------
    v, P, kappa, info
        Posterior state, covariance, the κ value(s) of this step (float, or (B, 1)), and
        ``None``, or for one filter LAPACK's ``(info of S, info of P⁻)`` when one of them is
        not positive definite (then v and P are the prior's and must not be used).
    """
    n = st.n
    (Qm, Rm, sqrt_rd, vm, vm3, C, Ct, C_J, C_H, C_diag, zbuf, z1, z2, z3, X, X_L, X_K,
     Xt) = work
    dot, matvec, tmatvec, vecmat, det, fill, factor = la
    # prediction (A, Q diagonal; B w enters the v3 block)
    multiply(st.a, v, out=vm)
    vm3 += bw
    Pm = st.aa * P
    Pm += Qm
    v1 = vm[..., :n]
    Hd = T.diagonal(0, -2, -1)  # (…, m, n): column i = T[…, :, i, i]
    # κ = (1 + g det(J Jᵀ))^(−e) (eq 9); times 0 when disabled
    gain, expo, on = kappa
    kap = on * (1.0 + gain * det(dot(J, J.mT))) ** (-expo)
    # C = [[-J, -H/2, I], [-2 diag(v1), I, 0], [I, 0, 0]]
    negative(J, out=C_J)
    multiply(Hd, -0.5, out=C_H)
    multiply(v1, -2.0, out=C_diag)
    # innovation e = z − h(v⁻) = [½ Σ_j v1_j H'_j v1; −v1∘v1; κ 1] − C v⁻ (cross terms j ≠ k
    # only in the m1 block)
    v1sq = v1 * v1
    subtract(matvec(tmatvec(T, v1), v1), matvec(Hd, v1sq), out=z1)  # v1ᵀ T_i v1 − …
    z1 *= 0.5
    negative(v1sq, out=z2)
    fill(z3, kap)
    e = zbuf - matvec(C, vm)
    # gain Kᵀ = S⁻¹ C P⁻, S = C P⁻ Cᵀ + R
    U = dot(C, Pm)
    S = dot(U, Ct)
    S += Rm
    Kt, F, info = factor(S, U, Pm)
    if info is not None:
        return vm, Pm, kap, info
    v_new = vm + vecmat(e, Kt)
    # Joseph form (I − K C) P⁻ (I − K C)ᵀ + K R Kᵀ = X Xᵀ, X = [(I − K C) F, K R^½]
    K = Kt.mT
    L = dot(K, C)
    subtract(st.eye, L, out=L)
    np.matmul(L, F, out=X_L)
    multiply(K, sqrt_rd, out=X_K)
    return v_new, dot(X, Xt), kap, None
