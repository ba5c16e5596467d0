"""Damped least squares / singularity-robust inverse q̇_d = Jᵀ(J Jᵀ + λ² I)⁻¹ ẏ_d (paper eq 6).

Two variants of the damping W = λ² I (``DLSParams.variant``):

- ``"constant"`` (Wampler 1986): λ = ``damping`` everywhere. It minimises
  ‖J q̇ − ẏ_d‖² + λ²‖q̇‖², so the tracking error is λ²(J Jᵀ + λ² I)⁻¹ ẏ_d: at most
  λ²/(σ_min² + λ²)·‖ẏ_d‖, small away from singularities, and the rates stay bounded by
  ‖ẏ_d‖/(2λ) at and near them.
- ``"nakamura"`` (Nakamura & Hanafusa 1986): the damping is switched on as the manipulability
  w = √det(J Jᵀ) falls below a threshold w0: λ = ``damping`` · (1 − w/w0) for w < w0, else 0
  (the exact pseudo-inverse away from singularities, full damping at one).

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot
>>> from overact_pin.allocators import make_allocator
>>> robot = Robot.planar_3r()
>>> dls = make_allocator("dls", robot, variant="nakamura")
>>> q0 = np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3])   # w = 0.139 > w0: exact
>>> np.allclose(robot.jacobian(q0) @ dls.step(q0, np.array([1.0, 0.0])), [1.0, 0.0])
True
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar, Literal

import numpy as np
from scipy.linalg import lapack

from .._validation import FloatArray, positive
from ..exceptions import InvalidInput
from ..robot import Robot
from .base import (
    Allocator,
    AllocatorParams,
    BatchAllocator,
    Kinematics,
    det_rows,
    det_small,
    solve_spd,
)
from .tunable import TunableParameter

VARIANTS = ("constant", "nakamura")
# Not given by the paper (eq 6 leaves W "to tune"); chosen for arms of ~1 m reach:
DEFAULT_DAMPING = 0.01  # λ [m]: λ² = 1e-4 m², 0.1 % of σ_min² = 0.08 m² at the paper's q0
DEFAULT_W0 = 0.05  # Nakamura threshold on w = √det(J Jᵀ) [m^m]; 0.36 × w(q0) of the planar arm


@dataclasses.dataclass(frozen=True)
class DLSParams(AllocatorParams):
    """Parameters of the damped least-squares allocator.

    Parameters
    ----------
    damping
        λ [m] (> 0): the constant damping, or the maximal damping (at w = 0) for
        ``"nakamura"``. Default 0.01 m.
    variant
        ``"constant"`` (W = λ² I) or ``"nakamura"`` (W = λ²(1 − w/w0)² I for w < w0, else 0).
    w0
        Manipulability threshold [m^m] of the ``"nakamura"`` variant (> 0, default 0.05).
    """

    damping: float = DEFAULT_DAMPING
    variant: Literal["constant", "nakamura"] = "constant"
    w0: float = DEFAULT_W0

    def __post_init__(self) -> None:
        object.__setattr__(self, "damping", positive(self.damping, "damping"))
        object.__setattr__(self, "w0", positive(self.w0, "w0"))
        if self.variant not in VARIANTS:
            raise InvalidInput(f"variant = {self.variant!r}, expected one of {list(VARIANTS)}",
                               name="variant", value=self.variant)

    def tunable(self, robot: Robot) -> tuple[TunableParameter, ...]:
        """Return λ (log, ±2 decades); the ``"nakamura"`` variant also w0 (log, ±2 decades).

        Around this instance's values (default λ = 0.01 m, w0 = 0.05 m^m); the variant is
        fixed.

        Example
        -------
        >>> from overact_pin import Robot
        >>> [(p.name, p.lower, p.upper) for p in DLSParams().tunable(Robot.planar_3r())]
        [('damping', 0.0001, 1.0)]
        """
        params = [TunableParameter.decades("damping", self.damping, unit="m",
                                           doc="damping λ (the maximal one for 'nakamura')")]
        if self.variant == "nakamura":
            params.append(TunableParameter.decades("w0", self.w0, unit="m^m",
                                                   doc="manipulability below which λ acts"))
        return tuple(params)


def damping_squared(M: FloatArray, damping: Any, nakamura: Any, w0: Any) -> Any:
    """λ² for J Jᵀ = ``M`` (..., m, m); parameters scalars or (...,) arrays."""
    lam2 = np.asarray(damping) ** 2
    if not np.any(nakamura):
        return lam2
    w = np.sqrt(np.maximum(det_small(M), 0.0))
    lam2_nh = np.where(w < w0, lam2 * (1.0 - w / w0) ** 2, 0.0)
    return np.where(nakamura, lam2_nh, lam2)


def dls_rates(J: FloatArray, ydot: FloatArray, damping: Any, nakamura: Any = False,
              w0: Any = DEFAULT_W0) -> FloatArray:
    """q̇ = Jᵀ(J Jᵀ + λ² I)⁻¹ ẏ for J (..., m, n), ẏ (..., m) → (..., n)."""
    Jt = np.swapaxes(J, -1, -2)
    M = J @ Jt
    lam2 = damping_squared(M, damping, nakamura, w0)
    m = J.shape[-2]
    A = M + np.asarray(lam2)[..., None, None] * np.eye(m)
    return (Jt @ solve_spd(A, ydot)[..., None])[..., 0]


class DLS(Allocator):
    """Damped least squares, constant or Nakamura–Hanafusa damping (paper eq 6).

    Parameters
    ----------
    robot, ts
        The robot (m ≤ n) and sampling period [s].
    params
        :class:`DLSParams` (``damping``, ``variant``, ``w0``).

    Examples
    --------
    >>> import numpy as np
    >>> from overact_pin import Robot
    >>> robot = Robot.planar_3r()
    >>> qdot = DLS(robot, damping=0.05).step(np.zeros(3), np.array([0.0, 1.0]))
    >>> bool(np.all(np.isfinite(qdot)))
    True
    """

    name: ClassVar[str] = "dls"
    Params: ClassVar[type[AllocatorParams]] = DLSParams
    params: DLSParams

    _derived: ClassVar[tuple[str, ...]] = ("_hot", "_kernel")

    def _setup(self) -> None:
        p = self.params
        m = self.m
        self._hot = (self.robot.jacobian, p.variant == "nakamura", p.damping**2,
                     p.damping**2 * np.eye(m), p.w0, np.eye(m))
        self._kernel: Any = None
        if self.backend == "numba":
            from ..kernels.classical import dls_step

            self._kernel = dls_step

    def _step(self, q: FloatArray, ydot_d: FloatArray) -> FloatArray:
        # The single-step hot path of dls_rates (the same formulas; Cholesky instead of LU).
        jacobian, nakamura, lam2, lam2_eye, w0, eye = self._hot
        J = jacobian(q)
        if self._kernel is not None:
            return self._kernel(J, ydot_d, self.params.damping, nakamura, w0)
        M = np.dot(J, J.T)
        if nakamura:
            w = math.sqrt(max(det_rows(M.tolist()), 0.0))
            M += (lam2 * (1.0 - w / w0) ** 2 if w < w0 else 0.0) * eye
        else:
            M += lam2_eye
        _, x, info = lapack.dposv(M, ydot_d)
        if info:  # not positive definite to round-off (undamped and singular): LU
            x = np.linalg.solve(M, ydot_d)
        return np.dot(J.T, x)

    def _make_batch(self, params: list[AllocatorParams], **options: Any) -> BatchAllocator:
        return BatchDLS(self.robot, self.ts, params)


class BatchDLS(BatchAllocator):
    """B damped least-squares allocators, parameters per row."""

    def _arrays(self) -> None:
        ps: list[DLSParams] = self.params  # type: ignore[assignment]
        self._damping = np.array([p.damping for p in ps])
        self._nakamura = np.array([p.variant == "nakamura" for p in ps], dtype=bool)
        self._w0 = np.array([p.w0 for p in ps])

    def step(self, Q: FloatArray, Ydot_d: FloatArray, kin: Kinematics) -> FloatArray:
        """Compute one sample for every row (see :meth:`BatchAllocator.step`)."""
        if self.backend == "numba":
            from ..kernels.classical import dls_batch

            return dls_batch(np.ascontiguousarray(kin[1]), Ydot_d, self._damping,
                             self._nakamura, self._w0)
        return dls_rates(kin[1], Ydot_d, self._damping, self._nakamura, self._w0)

