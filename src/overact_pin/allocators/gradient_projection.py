"""Gradient projection q̇_d = J⁺ẏ_d + (I − J⁺J) k ∇w(q), w = √det(J Jᵀ) (Yoshikawa 1985).

The self-motion follows the gradient of the manipulability w, projected on the null space of J
so that it does not disturb the output (J(I − J⁺J) = 0 away from singularities).

Gradient (analytic, from the robot's Hessian, no finite differences). With M = J Jᵀ and
J_k = ∂J/∂q_k = ``H[:, :, k]``: ∂det M/∂q_k = det M · tr(M⁻¹(J_k Jᵀ + J J_kᵀ))
= 2 det M · tr(M⁻¹ J J_kᵀ), hence ∂w/∂q_k = w · tr(M⁻¹ J J_kᵀ). With the thin SVD
J = U diag(s) Vᵀ, w = Π_i s_i and M⁻¹J = U diag(1/s) Vᵀ, so

    ∂w/∂q_k = Σ_i (Π_{j≠i} s_j) · u_iᵀ J_k v_i,

which has no division and stays finite at w = 0. There w (≥ 0, like ``|s|``) is not
differentiable; the formula returns the one-sided derivative along the SVD's (deterministic)
choice of sign of the vanishing singular pair, a direction along which w increases
— a valid ascent direction out of the singularity. With two or more vanishing singular values
the gradient is 0.

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot
>>> from overact_pin.allocators.gradient_projection import manipulability_gradient
>>> robot = Robot.planar_3r()
>>> q = np.array([0.3, 0.5, 0.7])
>>> _, J, H = robot.kinematics(q)
>>> g = manipulability_gradient(J, H)
>>> eps = 1e-6
>>> fd = [(robot.manipulability(q + eps * e) - robot.manipulability(q - eps * e)) / (2 * eps)
...       for e in np.eye(3)]
>>> np.allclose(g, fd, atol=1e-8)
True
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import numpy as np

from .._validation import FloatArray, positive
from ..robot import Robot
from .base import Allocator, AllocatorParams, BatchAllocator, Kinematics
from .pinv import DEFAULT_RCOND, svd_parts
from .tunable import TunableParameter

# Not given by the paper: gain k of the self-motion [rad/s per unit of w (m^m)], chosen so the
# null-space motion of the planar arm (|∇w| ≲ 0.5 m) stays below ~0.5 rad/s.
DEFAULT_GAIN = 1.0
#: Upper bound of the tuned gain (linear scale from 0, the pseudo-inverse): 10 × the default.
GAIN_SEARCH_MAX = 10.0


@dataclasses.dataclass(frozen=True)
class GPParams(AllocatorParams):
    """Parameters of the gradient-projection allocator.

    Parameters
    ----------
    gain
        k ≥ 0 [rad/s per m^m]: step along ∇w projected on the null space (0 = pseudo-inverse).
    rcond
        Relative singular-value cut-off of J⁺ (> 0, default 1e-12, as ``"pinv"``).
    """

    gain: float = DEFAULT_GAIN
    rcond: float = DEFAULT_RCOND

    def __post_init__(self) -> None:
        object.__setattr__(self, "gain", positive(self.gain, "gain", strict=False))
        object.__setattr__(self, "rcond", positive(self.rcond, "rcond"))

    def tunable(self, robot: Robot) -> tuple[TunableParameter, ...]:
        """Return the null-space gain k, linear on [0, 10] (0: the pseudo-inverse); rcond fixed.

        The upper bound grows to 2k if this instance's k is beyond 10.

        Example
        -------
        >>> from overact_pin import Robot
        >>> [(p.name, p.scale, p.lower, p.upper) for p in GPParams().tunable(Robot.planar_3r())]
        [('gain', 'linear', 0.0, 10.0)]
        """
        return (TunableParameter("gain", self.gain, 0.0, max(GAIN_SEARCH_MAX, 2.0 * self.gain),
                                 "linear", unit="rad/s per m^m",
                                 doc="step along the manipulability gradient"),)


def _swap(X: FloatArray) -> FloatArray:
    return np.swapaxes(X, -1, -2)


def _others_product(s: FloatArray) -> FloatArray:
    """c_i = Π_{j≠i} s_j for s (..., m) (no division)."""
    m = s.shape[-1]
    mask = np.eye(m, dtype=bool)
    return np.prod(np.where(mask, 1.0, s[..., None, :]), axis=-1)


def _gradient_from_svd(U: FloatArray, s: FloatArray, Vt: FloatArray, H: FloatArray) -> FloatArray:
    c = _others_product(s)  # (..., m)
    # u_iᵀ J_k v_i = Σ_a Σ_j U[a, i] H[a, j, k] Vt[i, j]
    UH = np.einsum("...ai,...ajk->...ijk", U, H)  # (..., m, n, n)
    uJv = np.einsum("...ijk,...ij->...ik", UH, Vt)  # (..., m, n)
    return (c[..., None, :] @ uJv)[..., 0, :]


def manipulability_gradient(J: FloatArray, H: FloatArray) -> FloatArray:
    """∇w (..., n) of w = √det(J Jᵀ) from J (..., m, n) and H (..., m, n, n) [m^m / rad].

    See the module docstring for the derivation and the value at w = 0.
    """
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    return _gradient_from_svd(U, s, Vt, H)


def gp_rates(J: FloatArray, H: FloatArray, ydot: FloatArray, gain: Any, rcond: Any) -> FloatArray:
    """q̇ = J⁺ẏ + (I − J⁺J) k ∇w for J (..., m, n), H (..., m, n, n), ẏ (..., m) → (..., n)."""
    U, s, Vt, s_inv, kept = svd_parts(J, rcond)
    V = _swap(Vt)
    qdot = (V @ (s_inv * (_swap(U) @ ydot[..., None])[..., 0])[..., None])[..., 0]
    g = np.asarray(gain)[..., None] * _gradient_from_svd(U, s, Vt, H)
    # (I − J⁺J) g = g − V diag(kept) Vᵀ g
    proj = (V @ (kept * (Vt @ g[..., None])[..., 0])[..., None])[..., 0]
    return qdot + g - proj


class GradientProjection(Allocator):
    """Pseudo-inverse plus the manipulability gradient projected on the null space of J.

    Parameters
    ----------
    robot, ts
        The robot (m ≤ n) and sampling period [s].
    params
        :class:`GPParams` (``gain``, ``rcond``).

    Examples
    --------
    >>> import numpy as np
    >>> from overact_pin import Robot
    >>> robot = Robot.planar_3r()
    >>> q = np.array([0.3, 0.5, 0.7])
    >>> qdot = GradientProjection(robot).step(q, np.array([0.1, 0.0]))
    >>> np.allclose(robot.jacobian(q) @ qdot, [0.1, 0.0], atol=1e-12)
    True
    """

    name: ClassVar[str] = "gradient_projection"
    Params: ClassVar[type[AllocatorParams]] = GPParams
    params: GPParams

    _derived: ClassVar[tuple[str, ...]] = ("_kin", "_kernel")

    def _setup(self) -> None:
        self._kin = self.robot.kinematics
        self._kernel: Any = None
        if self.backend == "numba":
            from ..kernels.classical import gp_step

            self._kernel = gp_step

    def _step(self, q: FloatArray, ydot_d: FloatArray) -> FloatArray:
        _, J, H = self._kin(q)
        if self._kernel is not None:
            return self._kernel(J, np.ascontiguousarray(H), ydot_d,
                                self.params.gain, self.params.rcond)
        return gp_rates(J, H, ydot_d, self.params.gain, self.params.rcond)

    def _make_batch(self, params: list[AllocatorParams], **options: Any) -> BatchAllocator:
        return BatchGradientProjection(self.robot, self.ts, params)


class BatchGradientProjection(BatchAllocator):
    """B gradient-projection allocators (batched SVD), parameters per row."""

    def _arrays(self) -> None:
        ps: list[GPParams] = self.params  # type: ignore[assignment]
        self._gain = np.array([p.gain for p in ps])
        self._rcond = np.array([p.rcond for p in ps])

    def step(self, Q: FloatArray, Ydot_d: FloatArray, kin: Kinematics) -> FloatArray:
        """Compute one sample for every row (see :meth:`BatchAllocator.step`)."""
        if self.backend == "numba":
            from ..kernels.classical import gp_batch

            return gp_batch(np.ascontiguousarray(kin[1]),
                            np.ascontiguousarray(kin[2]), Ydot_d, self._gain, self._rcond)
        return gp_rates(kin[1], kin[2], Ydot_d, self._gain, self._rcond)

