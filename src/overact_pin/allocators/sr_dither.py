"""Singularity-robust inverse with dither (Wie, Bailey & Heiberg 2001), the CMG steering law.

    q̇_d = Jᵀ (J Jᵀ + λ E(t))⁻¹ ẏ_d,   λ = λ0 exp(−μ det J Jᵀ),

    E(t) = symmetric, ones on the diagonal, off-diagonal ε_i(t) = ε0 sin(ω t + φ_i).

For m = 3 this is the paper's E = [[1, ε3, ε2], [ε3, 1, ε1], [ε2, ε1, 1]]; in general the
p = m(m − 1)/2 off-diagonal entries are numbered like that from the bottom-right:
ε_1 at (m−2, m−1), ε_2 at (m−3, m−1), …, ε_p at (0, 1) (:func:`offdiagonal_pairs`; for m = 2
the single ε_1 sits at (0, 1)). Time t = k·ts at the k-th step since :meth:`reset` (k = 0, 1, …).

Why the dither: the plain SR inverse (E = I) has (J Jᵀ + λI)⁻¹ ẏ_d along the singular
direction u when ẏ_d ∥ u, and Jᵀu = 0 there, so it gives no motion at all (it stays stuck, like
the pseudo-inverse). The off-diagonal terms rotate the solution out of u: a small torque error
in the other directions moves the joints and the singularity is left (passed through) even
when it is elliptic (no null motion escapes).

On the ``"numba"`` backend :class:`SRDither` and :class:`BatchSRDither` run the compiled
:func:`overact_pin.kernels.classical.sr_dither_step` / ``sr_dither_batch`` (the same
operations; tested against :func:`sr_dither_rates` to round-off); :func:`sr_dither_rates` is the
numpy reference.

Units: det J Jᵀ has the output's units to the power 2m (times rad⁻²ᵐ), e.g. h0⁶ = (N·m·s)⁶ for
the CMG momentum, m⁴ for the planar arm's position; μ has the inverse units and λ the output's
units squared. The defaults are the paper's, tuned for momentum normalised by h0 = 1 N·m·s.

Defaults (Wie, Bailey & Heiberg, "Singularity robust steering logic for redundant
single-gimbal control moment gyros", JGCD 24(5), 2001; repeated in Wie, "Singularity
escape/avoidance steering logic for control moment gyro systems", JGCD 28(5), 2005):
λ0 = 0.01, μ = 10, ε0 = 0.01, ω = π/2 rad/s, φ = (0, π/2, π) for m = 3, with A the Jacobian of
the momentum normalised by h0. The same values and the same placement of ε1, ε2, ε3 in E are
in Valk, Berry & Vallery's public implementation of Wie (2005) (JGCD 41(10), 2018, code at
github.com/laurensvalk/directional-singularity-escape-avoidance-for-gyroscopes,
``configuration_smallsat_FIG5_ODSR.m``).

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot
>>> robot = Robot.planar_3r()
>>> sr = SRDither(robot, phases=(np.pi / 2,))   # ε(0) = ε0 (the default phase 0 gives ε(0) = 0)
>>> qdot = sr.step(np.zeros(3), np.array([-1.0, 0.0]))   # stretched, inward: pinv is stuck
>>> bool(np.linalg.norm(qdot) > 0)
True
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

import numpy as np

from .._validation import FloatArray, as_array, positive
from ..exceptions import InvalidInput
from ..robot import Robot
from .base import Allocator, AllocatorParams, BatchAllocator, Kinematics, det_small, solve_spd
from .tunable import TunableParameter

#: λ0 [output units²] (Wie, Bailey & Heiberg 2001).
DEFAULT_LAMBDA0 = 0.01
#: μ [1/det J Jᵀ units] (ibid.).
DEFAULT_MU = 10.0
#: ε0, amplitude of the off-diagonal dither (ibid.).
DEFAULT_EPS0 = 0.01
#: ω [rad/s], frequency of the dither (ibid.: ε_i = 0.01 sin(π t/2 + φ_i)).
DEFAULT_OMEGA = math.pi / 2
#: Largest ε0 searched: 0.5, and at most 0.9/(m − 1) (E must stay positive definite).
EPS0_SEARCH_MAX = 0.5


def offdiagonal_pairs(m: int) -> list[tuple[int, int]]:
    """Positions (row < column) of ε_1 … ε_p in E (m, m), p = m(m − 1)/2 (Wie's order for m = 3).

    Example
    -------
    >>> offdiagonal_pairs(3)
    [(1, 2), (0, 2), (0, 1)]
    """
    rows, cols = np.triu_indices(m, 1)
    return [(int(r), int(c)) for r, c in zip(rows[::-1], cols[::-1], strict=True)]


def default_phases(m: int) -> tuple[float, ...]:
    """Default phases φ_i [rad] for an m-dimensional output (p = m(m − 1)/2 of them).

    Wie's 0, π/2, π continued by steps of π/2 while that keeps them distinct (p ≤ 4); for
    p > 4, evenly spread 2π i/p.
    """
    p = m * (m - 1) // 2
    if p <= 4:
        return tuple(i * math.pi / 2 for i in range(p))
    return tuple(2 * math.pi * i / p for i in range(p))


@dataclasses.dataclass(frozen=True)
class SRDitherParams(AllocatorParams):
    """Parameters of the singularity-robust inverse with dither.

    Parameters
    ----------
    lambda0
        λ0 (> 0) [output units²]: the damping at a singularity (det J Jᵀ = 0). Default 0.01.
    mu
        μ (≥ 0) [1/(units of det J Jᵀ)]: how fast the damping fades away from singularities.
        Default 10.
    eps0
        ε0 (≥ 0): dither amplitude; must be < 1/(m − 1) so that E stays positive definite
        (diagonally dominant). Default 0.01. ε0 = 0 is the plain SR inverse.
    omega
        ω [rad/s] (≥ 0): dither frequency. Default π/2.
    phases
        φ_i [rad], p = m(m − 1)/2 distinct values (mod 2π), or None for :func:`default_phases`
        (resolved per robot).
    """

    lambda0: float = DEFAULT_LAMBDA0
    mu: float = DEFAULT_MU
    eps0: float = DEFAULT_EPS0
    omega: float = DEFAULT_OMEGA
    phases: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "lambda0", positive(self.lambda0, "lambda0"))
        object.__setattr__(self, "mu", positive(self.mu, "mu", strict=False))
        object.__setattr__(self, "eps0", positive(self.eps0, "eps0", strict=False))
        object.__setattr__(self, "omega", positive(self.omega, "omega", strict=False))
        if self.phases is not None:
            ph = as_array(self.phases, "phases", (None,))
            wrapped = np.sort(np.mod(ph, 2 * np.pi))
            gaps = np.diff(np.concatenate([wrapped, wrapped[:1] + 2 * np.pi]))
            if ph.size > 1 and np.any(gaps < 1e-9):
                raise InvalidInput(f"phases = {ph.tolist()}, expected distinct values modulo "
                                   "2π (each ε_i must dither out of step)", name="phases",
                                   value=ph.tolist())
            object.__setattr__(self, "phases", tuple(float(x) for x in ph))

    def tunable(self, robot: Robot) -> tuple[TunableParameter, ...]:
        """Return λ0, μ (log, ±2 decades), ε0, ω (linear); the phases are fixed.

        Around this instance's values (the paper's): ε0 on [0, min(0.5, 0.9/(m − 1))], ω on
        [0, 2π] rad/s.

        A μ of 0 is searched linearly on [0, 1000].

        Example
        -------
        >>> from overact_pin import Robot
        >>> [(p.name, p.scale) for p in SRDitherParams().tunable(Robot.planar_3r())]
        [('lambda0', 'log'), ('mu', 'log'), ('eps0', 'linear'), ('omega', 'linear')]
        """
        m = robot.m
        eps_max = EPS0_SEARCH_MAX if m < 2 else min(EPS0_SEARCH_MAX, 0.9 / (m - 1))
        mu = (TunableParameter.decades("mu", self.mu, doc="fade of λ away from singularities")
              if self.mu > 0 else TunableParameter("mu", 0.0, 0.0, 1e3, "linear"))
        return (
            TunableParameter.decades("lambda0", self.lambda0, unit="output units²",
                                     doc="damping at a singularity"),
            mu,
            TunableParameter("eps0", self.eps0, 0.0, max(eps_max, self.eps0), "linear",
                             doc="dither amplitude"),
            TunableParameter("omega", self.omega, 0.0, max(2 * math.pi, self.omega), "linear",
                             unit="rad/s", doc="dither frequency"),
        )

    def resolve(self, robot: Robot) -> SRDitherParams:
        """Return these parameters with explicit ``phases`` for ``robot``'s m, checked."""
        m = robot.m
        p = m * (m - 1) // 2
        if m > 1 and not self.eps0 < 1.0 / (m - 1):
            raise InvalidInput(f"eps0 = {self.eps0!r}, expected < 1/(m - 1) = {1 / (m - 1):.6g} "
                               f"for m = {m} outputs (E must stay positive definite)",
                               name="eps0", value=self.eps0)
        if self.phases is None:
            return dataclasses.replace(self, phases=default_phases(m))
        if len(self.phases) != p:
            raise InvalidInput(f"phases has {len(self.phases)} entries, expected m(m - 1)/2 = "
                               f"{p} for m = {m} outputs", name="phases", value=self.phases)
        return self


def dither_matrix(t: float, m: int, *, eps0: Any, omega: Any, phases: Any) -> FloatArray:
    """E(t) (..., m, m): ones on the diagonal, ε_i = ε0 sin(ω t + φ_i) at :func:`offdiagonal_pairs`.

    ``eps0``, ``omega`` scalars or (B,), ``phases`` (p,) or (B, p).
    """
    ph = np.asarray(phases, dtype=float)
    eps = (np.asarray(eps0, dtype=float)[..., None]
           * np.sin(np.asarray(omega, dtype=float)[..., None] * t + ph))  # (..., p)
    E = np.zeros((*eps.shape[:-1], m, m))
    idx = np.arange(m)
    E[..., idx, idx] = 1.0
    for i, (r, c) in enumerate(offdiagonal_pairs(m)):
        E[..., r, c] = E[..., c, r] = eps[..., i]
    return E


def sr_dither_rates(J: FloatArray, ydot: FloatArray, t: float, *, lambda0: Any, mu: Any,
                    eps0: Any, omega: Any, phases: Any) -> FloatArray:
    """q̇ = Jᵀ(J Jᵀ + λ E(t))⁻¹ ẏ for J (..., m, n), ẏ (..., m) → (..., n).

    Parameters are scalars (``phases`` (p,)) or per-row (B,) arrays (``phases`` (B, p)).
    """
    Jt = np.swapaxes(J, -1, -2)
    M = J @ Jt
    m = J.shape[-2]
    lam = np.asarray(lambda0) * np.exp(-np.asarray(mu) * det_small(M))
    E = dither_matrix(t, m, eps0=eps0, omega=omega, phases=phases)
    A = M + np.asarray(lam)[..., None, None] * E
    return (Jt @ solve_spd(A, ydot)[..., None])[..., 0]


class SRDither(Allocator):
    """Singularity-robust inverse with dither (Wie, Bailey & Heiberg 2001).

    Parameters
    ----------
    robot, ts
        The robot (m ≤ n) and sampling period [s].
    params
        :class:`SRDitherParams` (``lambda0``, ``mu``, ``eps0``, ``omega``, ``phases``).

    Examples
    --------
    >>> import numpy as np
    >>> from overact_pin import Robot
    >>> robot = Robot.planar_3r()
    >>> q0 = np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3])
    >>> sr = SRDither(robot, mu=1e6)   # λ ≈ 0 away from singularities: J q̇ = ẏ_d
    >>> np.allclose(robot.jacobian(q0) @ sr.step(q0, np.array([1.0, 0.0])), [1.0, 0.0])
    True
    """

    name: ClassVar[str] = "sr_dither"
    Params: ClassVar[type[AllocatorParams]] = SRDitherParams
    params: SRDitherParams

    _derived: ClassVar[tuple[str, ...]] = ("_jac", "_args", "_kernel")

    def _setup(self) -> None:
        p = self.params
        self._jac = self.robot.jacobian
        self._args = {"lambda0": p.lambda0, "mu": p.mu, "eps0": p.eps0, "omega": p.omega,
                      "phases": np.array(p.phases, dtype=float)}
        self._kernel: Any = None
        if self.backend == "numba":
            from ..kernels.classical import sr_dither_step

            self._kernel = sr_dither_step

    def _reset(self, q0: FloatArray) -> None:
        self._k = 0

    def _step(self, q: FloatArray, ydot_d: FloatArray) -> FloatArray:
        t = self._k * self.ts
        self._k += 1
        if self._kernel is not None:
            a = self._args
            return self._kernel(self._jac(q), ydot_d, t, a["lambda0"], a["mu"], a["eps0"],
                                a["omega"], a["phases"])
        return sr_dither_rates(self._jac(q), ydot_d, t, **self._args)

    def _make_batch(self, params: list[AllocatorParams], **options: Any) -> BatchAllocator:
        return BatchSRDither(self.robot, self.ts, params)


class BatchSRDither(BatchAllocator):
    """B SR-dither allocators in lock-step (one clock), parameters per row."""

    def __init__(self, robot: Robot, ts: float, params: list[AllocatorParams]) -> None:
        super().__init__(robot, ts, params)
        self._k = 0

    def _arrays(self) -> None:
        ps: list[SRDitherParams] = self.params  # type: ignore[assignment]
        self._lambda0 = np.array([p.lambda0 for p in ps])
        self._mu = np.array([p.mu for p in ps])
        self._eps0 = np.array([p.eps0 for p in ps])
        self._omega = np.array([p.omega for p in ps])
        p_count = self.robot.m * (self.robot.m - 1) // 2
        self._phases = np.array([p.phases for p in ps], dtype=float).reshape(len(ps), p_count)

    def _reset(self, Q0: FloatArray) -> None:
        self._k = 0

    def step(self, Q: FloatArray, Ydot_d: FloatArray, kin: Kinematics) -> FloatArray:
        """Compute one sample for every row (see :meth:`BatchAllocator.step`)."""
        t = self._k * self.ts
        self._k += 1
        if self.backend == "numba":
            from ..kernels.classical import sr_dither_batch

            return sr_dither_batch(np.ascontiguousarray(kin[1]), Ydot_d, t, self._lambda0,
                                   self._mu, self._eps0, self._omega, self._phases)
        return sr_dither_rates(kin[1], Ydot_d, t, lambda0=self._lambda0, mu=self._mu,
                               eps0=self._eps0, omega=self._omega, phases=self._phases)



__all__ = [
    "BatchSRDither",
    "SRDither",
    "SRDitherParams",
    "default_phases",
    "dither_matrix",
    "offdiagonal_pairs",
    "sr_dither_rates",
]
