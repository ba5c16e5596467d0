"""Singular gimbal configurations: where they are and whether null motion leaves them.

Example
-------
>>> classify(np.deg2rad([-90.0, 0.0, 90.0, 0.0])).kind
'elliptic'
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..._validation import FloatArray, as_array
from ...exceptions import InvalidInput
from .closed_form import momentum, momentum_jacobian
from .parameters import DEFAULT_BETA, gimbal_axes, skew_angle, spin_axes_at_zero


def singular_gimbal_angles(u: ArrayLike, signs: Sequence[int], *,
                           beta: float = DEFAULT_BETA) -> FloatArray:
    """Return the gimbal angles (4,) [rad] of a singular configuration of singular direction u.

    At a singularity every torque axis g_i × h_i is ⟂ u, so h_i is along ±(u − (u·g_i) g_i)
    (for u not parallel to any g_i); ``signs`` (4,) of ±1 choose the branch of each CMG. All
    +1 is the saturation surface (:func:`envelope`); mixed signs give internal singularities.

    Example
    -------
    >>> (np.rad2deg(singular_gimbal_angles([1, 0, 0], [1, -1, 1, 1])).round(6) + 0.0).tolist()
    [-90.0, 0.0, 90.0, 0.0]
    """
    uu = as_array(u, "u", (3,))
    sg = np.asarray(signs)
    if sg.shape != (4,) or not np.all(np.isin(sg, (-1, 1))):
        raise InvalidInput(f"signs = {signs!r}, expected four entries of +1 or -1",
                           name="signs", value=signs)
    g, s = gimbal_axes(beta), spin_axes_at_zero(beta)
    proj = uu[None, :] - (g @ uu)[:, None] * g
    if np.any(np.linalg.norm(proj, axis=1) < 1e-12):
        raise InvalidInput(f"u = {uu.tolist()} is parallel to a gimbal axis: its singular "
                           "configurations are not isolated", name="u", value=uu)
    target = sg[:, None] * proj
    t = np.cross(g, s)
    return np.arctan2(np.einsum("ij,ij->i", t, target), np.einsum("ij,ij->i", s, target))


class Singularity(NamedTuple):
    """Singularity analysis of a gimbal configuration.

    Attributes
    ----------
    det
        det(A Aᵀ) [N³·m³·s³ squared = h0⁶].
    direction
        (3,) unit singular direction u (the left singular vector of A's smallest singular value).
    kind
        ``"elliptic"`` (no null motion leaves: the quadratic form Nᵀ diag(u·h_i) N of the
        null-space basis N is definite), ``"hyperbolic"`` (indefinite), ``"degenerate"``
        (semi-definite), or ``"nonsingular"`` when rank A = 3 (σ_min > ``tol`` h0).
    h_norm
        ‖h‖ [N·m·s].
    """

    det: float
    direction: FloatArray
    kind: str
    h_norm: float


def classify(delta: ArrayLike, *, beta: float = DEFAULT_BETA, h0: float = 1.0,
             tol: float = 1e-9) -> Singularity:
    """Classify the gimbal configuration ``delta`` (4,) (Bedrossian's / Kurokawa's test).

    Along a null motion Δδ (A Δδ = 0) the momentum along u changes at second order by
    −½ Σ_i (u·h_i) Δδ_i²; if that form is definite on the null space, no null motion leaves
    the singular surface (elliptic), else some does (hyperbolic).

    Example
    -------
    >>> classify(np.deg2rad([-90.0, 0.0, 90.0, 0.0])).kind
    'elliptic'
    """
    d = as_array(delta, "delta", (4,))
    A = momentum_jacobian(d, beta=beta, h0=h0)
    U, sv, Vt = np.linalg.svd(A)
    det = float(np.linalg.det(A @ A.T))
    h = momentum(d, beta=beta, h0=h0)
    u = U[:, -1]
    if sv[-1] > tol * h0:
        return Singularity(det, u, "nonsingular", float(np.linalg.norm(h)))
    b = skew_angle(beta)
    s, t = spin_axes_at_zero(b), np.cross(gimbal_axes(b), spin_axes_at_zero(b))
    hi = h0 * (np.cos(d)[:, None] * s + np.sin(d)[:, None] * t)  # (4, 3) each CMG's momentum
    rank = int(np.sum(sv > tol * h0))
    N = Vt[rank:].T  # (4, 4 - rank)
    Q = N.T @ np.diag(hi @ u) @ N
    ev = np.linalg.eigvalsh(Q)
    scale = max(float(np.max(np.abs(ev))), 1e-300)
    if np.all(ev > tol * scale) or np.all(ev < -tol * scale):
        kind = "elliptic"
    elif np.any(ev > tol * scale) and np.any(ev < -tol * scale):
        kind = "hyperbolic"
    else:
        kind = "degenerate"
    return Singularity(det, u, kind, float(np.linalg.norm(h)))


__all__ = ["Singularity", "classify", "singular_gimbal_angles"]
