"""Moore–Penrose pseudo-inverse allocator q̇_d = J⁺ ẏ_d (the baseline of spec §2).

J⁺ comes from the thin SVD J = U diag(s) Vᵀ, singular values below ``rcond · s_max`` treated
as zero, so the rates stay finite at an exact singularity (where the pseudo-inverse simply
gives no motion along the lost direction: started stretched with an inward command, the arm
does not move) while they grow without bound close to one.

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot
>>> from overact_pin.allocators import make_allocator
>>> robot = Robot.planar_3r()
>>> pinv = make_allocator("pinv", robot)
>>> pinv.step(np.zeros(3), np.array([-1.0, 0.0]))    # stretched: stuck
array([0., 0., 0.])
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import numpy as np

from .._validation import FloatArray, positive
from .base import Allocator, AllocatorParams, BatchAllocator, Kinematics

#: Relative cut-off of the singular values (not in the paper: 1e-12 ≫ the ~1e-16 round-off of
#: an exactly singular Jacobian, ≪ any physically meaningful singular value).
DEFAULT_RCOND = 1e-12


@dataclasses.dataclass(frozen=True)
class PinvParams(AllocatorParams):
    """Parameters of the pseudo-inverse.

    Parameters
    ----------
    rcond
        Singular values ``s_i <= rcond · s_max`` count as zero (> 0, default 1e-12).
    """

    rcond: float = DEFAULT_RCOND

    def __post_init__(self) -> None:
        object.__setattr__(self, "rcond", positive(self.rcond, "rcond"))


def _swap(X: FloatArray) -> FloatArray:
    return np.swapaxes(X, -1, -2)


def svd_parts(J: FloatArray, rcond: Any) -> tuple[FloatArray, FloatArray, FloatArray,
                                                  FloatArray, FloatArray]:
    """Thin SVD of J (..., m, n) with the pseudo-inverse's singular-value mask.

    Returns ``U`` (..., m, m), ``s`` (..., m) (descending), ``Vt`` (..., m, n), ``s_inv``
    (..., m) (1/s where kept, else 0) and ``kept`` (..., m) as 0.0/1.0.
    """
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    kept = s > np.asarray(rcond)[..., None] * s[..., :1]
    s_inv = np.divide(1.0, s, out=np.zeros_like(s), where=kept)
    return U, s, Vt, s_inv, kept.astype(float)


def pinv_rates(J: FloatArray, ydot: FloatArray, rcond: Any) -> FloatArray:
    """q̇ = J⁺ ẏ for J (..., m, n), ẏ (..., m), ``rcond`` scalar or (...,) → (..., n)."""
    U, _, Vt, s_inv, _ = svd_parts(J, rcond)
    return (_swap(Vt) @ (s_inv * (_swap(U) @ ydot[..., None])[..., 0])[..., None])[..., 0]


class PseudoInverse(Allocator):
    """q̇_d = J⁺(q) ẏ_d (Moore–Penrose, minimum-norm least squares).

    Parameters
    ----------
    robot, ts
        The robot (m ≤ n) and sampling period [s].
    params
        :class:`PinvParams` (``rcond``).

    Examples
    --------
    >>> import numpy as np
    >>> from overact_pin import Robot
    >>> robot = Robot.planar_3r()
    >>> q0 = np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3])
    >>> qdot = PseudoInverse(robot).step(q0, np.array([1.0, 0.0]))
    >>> np.allclose(robot.jacobian(q0) @ qdot, [1.0, 0.0])
    True
    """

    name: ClassVar[str] = "pinv"
    Params: ClassVar[type[AllocatorParams]] = PinvParams
    params: PinvParams

    _derived: ClassVar[tuple[str, ...]] = ("_jac", "_kernel")

    def _setup(self) -> None:
        self._jac = self.robot.jacobian
        self._kernel: Any = None
        if self.backend == "numba":
            from ..kernels.classical import pinv_step

            self._kernel = pinv_step

    def _step(self, q: FloatArray, ydot_d: FloatArray) -> FloatArray:
        if self._kernel is not None:
            return self._kernel(self._jac(q), ydot_d, self.params.rcond)
        return pinv_rates(self._jac(q), ydot_d, self.params.rcond)

    def _make_batch(self, params: list[AllocatorParams], **options: Any) -> BatchAllocator:
        return BatchPseudoInverse(self.robot, self.ts, params)


class BatchPseudoInverse(BatchAllocator):
    """B pseudo-inverse allocators (one batched SVD), ``rcond`` per row."""

    def _arrays(self) -> None:
        self._rcond = np.array([p.rcond for p in self.params])  # type: ignore[attr-defined]

    def step(self, Q: FloatArray, Ydot_d: FloatArray, kin: Kinematics) -> FloatArray:
        """Compute one sample for every row (see :meth:`BatchAllocator.step`)."""
        if self.backend == "numba":
            from ..kernels.classical import pinv_batch

            return pinv_batch(np.ascontiguousarray(kin[1]), Ydot_d, self._rcond)
        return pinv_rates(kin[1], Ydot_d, self._rcond)

