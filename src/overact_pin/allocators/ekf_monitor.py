"""Covariance monitor of the EKF allocator (spec §2): per-step record and a sufficient certificate.

:class:`StepRecord` keeps one filter's posterior covariances and computes their extreme
eigenvalues in one vectorised call; :func:`certify_covariances` clears rows of a stack that
certainly pass the stability monitor's eigenvalue rule without computing eigenvalues.

Example
-------
>>> import numpy as np
>>> lo, hi, fin = eig_extremes(np.stack([np.diag([1.0, 3.0]), np.full((2, 2), np.nan)]))
>>> lo.tolist()[0], hi.tolist()[0], fin.tolist()
(1.0, 3.0, [True, False])
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .._validation import FloatArray
from .linalg import cholesky_flags

BoolArray = NDArray[np.bool_]


class StepRecord:
    """Per-step monitor of one filter.

    The step only keeps a reference to its (fresh, never mutated) posterior P and κ; the
    eigenvalues are computed in one vectorised call when :meth:`result` is asked for, or every
    :attr:`FLUSH` steps to bound the memory (long simulations then pay ~2.5 µs per step for
    them in the step itself).
    """

    FLUSH = 4096

    def __init__(self) -> None:
        self.P: list[FloatArray] = []
        self.kappa: list[float] = []
        self._done: list[tuple[FloatArray, FloatArray, BoolArray, FloatArray]] = []

    def flush(self) -> None:
        """Compute the eigenvalues of the kept covariances and drop the matrices."""
        if self.P:
            lo, hi, fin = eig_extremes(np.stack(self.P))
            self._done.append((lo, hi, fin, np.array(self.kappa, dtype=float)))
            self.P.clear()
            self.kappa.clear()

    def result(self) -> dict[str, FloatArray]:
        """Return ``p_eig_min``, ``p_eig_max``, ``finite`` and ``kappa`` (K,) since reset."""
        self.flush()
        if not self._done:
            return {"p_eig_min": np.empty(0), "p_eig_max": np.empty(0),
                    "finite": np.empty(0, dtype=bool), "kappa": np.empty(0)}
        lo, hi, fin, kap = (np.concatenate(x) for x in zip(*self._done, strict=True))
        self._done = [(lo, hi, fin, kap)]
        return {"p_eig_min": lo.copy(), "p_eig_max": hi.copy(), "finite": fin.copy(),
                "kappa": kap.copy()}


def eig_extremes(P: FloatArray) -> tuple[FloatArray, FloatArray, BoolArray]:
    """λ_min, λ_max (B,) of symmetric (B, N, N) and the finiteness (B,); NaN where not finite."""
    finite: BoolArray = np.asarray(np.isfinite(P).all(axis=(-2, -1)))
    lo: FloatArray = np.full(P.shape[0], np.nan)
    hi: FloatArray = np.full(P.shape[0], np.nan)
    if finite.any():
        eig = np.linalg.eigvalsh(P[finite])
        lo[finite] = eig[:, 0]
        hi[finite] = eig[:, -1]
    return lo, hi, finite


#: Shift of the certification test relative to ``trace(P) / cond_limit``
#: (:func:`certify_covariances`): 4 leaves a margin of 3·10⁻¹² trace(P) at the default
#: condition limit 10¹², ~75 times the worst-case round-off of the Cholesky factorisation and
#: of the eigenvalue solver (≲ 4·10⁻¹⁴ trace(P) for N ≤ 17, the Panda's N).
CERTIFY_SHIFT = 4.0
#: Relative margin of the trace test against the growth bound (covers the round-off of the
#: computed trace and eigenvalues, ≲ N·10⁻¹⁶).
CERTIFY_TRACE_MARGIN = 1e-6
# The certification is trusted only when its shift stays ≥ 10⁻¹² trace(P) (a larger condition
# limit certifies nothing) and trace(P) is far from underflow.
_CERTIFY_MIN_SHIFT = 1e-12
_CERTIFY_MIN_TRACE = 1e-200


def certify_covariances(P: FloatArray, bound: FloatArray, cond_limit: float) -> BoolArray:
    """Rows of P that certainly pass the stability monitor's eigenvalue rule (a sufficient test).

    The rule (``open_loop``, spec §2) computes ``lo, hi`` = λ_min, λ_max of each P with
    ``numpy.linalg.eigvalsh`` and accepts ``lo > hi / cond_limit``, ``0 < hi ≤ bound``, both
    finite. This test clears a row without eigenvalues when P is finite and

    - the Cholesky factorisation of ``P − s I`` succeeds, ``s = CERTIFY_SHIFT · trace(P) /
      cond_limit``: then λ_min(P) ≥ s − ε₁ ≥ 10 λ_max(P) / cond_limit − ε₁, and
    - ``trace(P) (1 + CERTIFY_TRACE_MARGIN) ≤ bound``: then λ_max(P) ≤ trace(P) ≤ bound
      (P is positive definite),

    where the round-off ε₁ of the factorisation and that of the computed eigenvalues are
    ≲ 10⁻¹³ trace(P) (backward stability of Cholesky and of the symmetric eigensolver), far
    inside the margins: a cleared row gets the same verdict as from its eigenvalues. A row
    that is not cleared is undecided (it may still pass): evaluate the rule on it.

    The factorisation runs on the whole batch at once
    (:func:`~overact_pin.allocators.linalg.cholesky_flags`).
    Like ``eigvalsh``, it reads only the lower triangle of P.

    Parameters
    ----------
    P
        Symmetric matrices (B, N, N).
    bound
        Upper bound on λ_max per row (B,) (NaN: the row is not cleared).
    cond_limit
        Largest accepted condition number λ_max/λ_min, > 0.

    Returns
    -------
    numpy.ndarray
        (B,) bool: True where the row certainly passes.

    Examples
    --------
    >>> import numpy as np
    >>> P = np.stack([np.diag([1.0, 2.0]), np.diag([1.0, 1e-13]), np.diag([1.0, 2e3])])
    >>> certify_covariances(P, np.full(3, 1e3), 1e12).tolist()
    [True, False, False]
    """
    B = P.shape[0]
    out = np.zeros(B, dtype=bool)
    rel = CERTIFY_SHIFT / cond_limit
    if not rel >= _CERTIFY_MIN_SHIFT or B == 0:
        return out
    with np.errstate(all="ignore"):
        tr = np.einsum("bii->b", P)
        cand = (np.isfinite(P).all(axis=(-2, -1)) & (tr > _CERTIFY_MIN_TRACE)
                & (tr * (1.0 + CERTIFY_TRACE_MARGIN) <= bound))
        if not cand.any():
            return out
        every = bool(cand.all())
        M = P.copy() if every else P[cand]
        np.einsum("bii->bi", M)[...] -= (rel * tr if every else rel * tr[cand])[:, None]
        out[cand] = cholesky_flags(M)
    return out
