"""An independent H-infinity norm for the tests: Boyd–Balakrishnan bisection (no shared code)."""

from __future__ import annotations

import numpy as np


def _has_crossing(A, B, C, D, g):
    m, p = B.shape[1], C.shape[0]
    R = g * g * np.eye(m) - D.T @ D
    Ri = np.linalg.inv(R)
    Ah = A + B @ Ri @ D.T @ C
    H = np.block([[Ah, B @ Ri @ B.T],
                  [-C.T @ (np.eye(p) + D @ Ri @ D.T) @ C, -Ah.T]])
    ev = np.linalg.eigvals(H)
    return bool(np.any(np.abs(ev.real) < 1e-9 * max(1.0, np.abs(ev).max())))


def bisection_norm(A, B, C, D, rtol=1e-10):
    """||C (sI - A)^-1 B + D||_inf of a stable system by bisection on gamma."""
    A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, C, D))
    assert np.linalg.eigvals(A).real.max() < 0
    g0 = np.linalg.svd(C @ np.linalg.solve(-A, B) + D, compute_uv=False)[0]
    lo = max(np.linalg.svd(D, compute_uv=False)[0] if D.size else 0.0, g0)
    hi = 2.0 * lo + 1e-12
    while _has_crossing(A, B, C, D, hi):
        lo, hi = hi, 2.0 * hi
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        if _has_crossing(A, B, C, D, mid):
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def random_stable(rng, n, p, m, strictly_proper=False):
    """A random stable state space (n states, p outputs, m inputs) from a numpy Generator."""
    A = rng.standard_normal((n, n))
    A -= (np.linalg.eigvals(A).real.max() + rng.uniform(0.05, 1.0)) * np.eye(n)
    B, C = rng.standard_normal((n, m)), rng.standard_normal((p, n))
    D = np.zeros((p, m)) if strictly_proper else rng.standard_normal((p, m))
    return A, B, C, D
