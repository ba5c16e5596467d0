"""CMG steering laws: gimbal angles δ (4,), desired ḣ_d (3,), time t → gimbal rates δ̇_d (4,).

A steering law is any callable ``law(delta, hdot_d, t) -> delta_dot`` (:class:`SteeringLaw`);
:func:`as_steering_law` also accepts any object with a ``step(q, ydot_d)`` method whose q is the
gimbal angles and ẏ_d the momentum rate (an overact_pin allocator on the cluster's momentum
output, once ``Robot.cmg_pyramid`` exists), wrapped in :class:`AllocatorSteering`.

Laws (spec/cmg.md; A = ∂h/∂δ (3, 4) of :func:`overact_pin.systems.cmg.momentum_jacobian`):

- :class:`PseudoInverse`: δ̇ = Aᵀ(AAᵀ)⁻¹ ḣ_d. Near a singularity (AAᵀ nearly singular) the
  rates blow up; if AAᵀ is singular to working precision (LAPACK reports it), the minimum-norm
  least-squares solution is returned instead, which gives no motion along the lost direction.
- :class:`SRDitherSteering`: Wie, Bailey & Heiberg's singularity-robust inverse with dither, by
  :func:`overact_pin.allocators.sr_dither.sr_dither_rates` on the momentum normalised by h0
  (A/h0, ḣ_d/h0: the defaults λ0 = 0.01, μ = 10, ε0 = 0.01, ω = π/2 rad/s, φ = (0, π/2, π)
  were tuned for it; see that module).

Example
-------
>>> import numpy as np
>>> law = PseudoInverse()
>>> d = np.array([0.1, 0.2, 0.3, 0.4])
>>> from overact_pin.systems.cmg import momentum_jacobian
>>> np.allclose(momentum_jacobian(d) @ law(d, np.array([0.1, 0.0, 0.2]), 0.0), [0.1, 0, 0.2])
True
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
from scipy.linalg import lapack

from .._validation import FloatArray, positive
from ..allocators.sr_dither import SRDitherParams, default_phases, sr_dither_rates
from ..exceptions import InvalidInput
from ..systems import cmg
from .cluster import momentum_and_jacobian


@runtime_checkable
class SteeringLaw(Protocol):
    """``law(delta (4,) [rad], hdot_d (3,) [N·m], t [s]) -> delta_dot (4,) [rad/s]``."""

    def __call__(self, delta: FloatArray, hdot_d: FloatArray, t: float) -> FloatArray:
        """Return the gimbal-rate command."""


class PseudoInverse:
    """δ̇ = Aᵀ(AAᵀ)⁻¹ ḣ_d (the Moore–Penrose inverse of the full-rank A).

    Parameters
    ----------
    beta
        Skew angle [rad]; ``h0`` [N·m·s] the rotor momentum (A scales with it).
    """

    name = "pinv"

    def __init__(self, beta: float = cmg.DEFAULT_BETA, h0: float = 1.0) -> None:
        self.beta = float(beta)
        self.h0 = positive(h0, "h0")

    def __call__(self, delta: FloatArray, hdot_d: FloatArray, t: float) -> FloatArray:
        """Return δ̇_d (4,) [rad/s]."""
        A = momentum_and_jacobian(delta, beta=self.beta, h0=self.h0)[1]
        _, _, x, info = lapack.dgesv(A @ A.T, hdot_d)
        if info != 0:  # exactly singular to working precision: minimum-norm solution
            return np.asarray(np.linalg.lstsq(A, hdot_d, rcond=None)[0])
        return np.asarray(A.T @ x)


class SRDitherSteering:
    """Singularity-robust inverse with dither on the h0-normalised momentum.

    Parameters
    ----------
    beta, h0
        Skew angle [rad] and rotor momentum [N·m·s].
    params
        :class:`~overact_pin.allocators.sr_dither.SRDitherParams` (default: Wie, Bailey &
        Heiberg 2001's values); ``phases=None`` means (0, π/2, π).
    """

    name = "sr_dither"

    def __init__(self, beta: float = cmg.DEFAULT_BETA, h0: float = 1.0,
                 params: SRDitherParams | None = None) -> None:
        p = SRDitherParams() if params is None else params
        if not p.eps0 < 0.5:
            raise InvalidInput(f"eps0 = {p.eps0!r}, expected < 1/(m - 1) = 0.5 for the 3-D "
                               "momentum (E must stay positive definite)", name="eps0",
                               value=p.eps0)
        phases = default_phases(3) if p.phases is None else p.phases
        if len(phases) != 3:
            raise InvalidInput(f"phases has {len(phases)} entries, expected 3 for the 3-D "
                               "momentum", name="phases", value=phases)
        self.beta = float(beta)
        self.h0 = positive(h0, "h0")
        self.params = p
        self._args: dict[str, Any] = {"lambda0": p.lambda0, "mu": p.mu, "eps0": p.eps0,
                                      "omega": p.omega, "phases": np.array(phases, dtype=float)}
        self._phases = tuple(float(x) for x in phases)

    def __call__(self, delta: FloatArray, hdot_d: FloatArray, t: float) -> FloatArray:
        """Return δ̇_d (4,) [rad/s] (the dither's clock is ``t``).

        :func:`~overact_pin.allocators.sr_dither.sr_dither_rates` (the package's one
        implementation of the law) on the h0-normalised momentum Jacobian A / h0 and rate.
        """
        J = momentum_and_jacobian(delta, beta=self.beta, h0=1.0)[1]   # A / h0
        return sr_dither_rates(J, hdot_d / self.h0, t, **self._args)


class AllocatorSteering:
    """Adapter: an object with ``step(q, ydot_d)`` (q = δ, ẏ_d = ḣ_d) as a steering law.

    Its ``reset(q0)``, if any, is called by :meth:`reset` (the simulator calls it with δ(0)).
    """

    def __init__(self, allocator: Any) -> None:
        if not callable(getattr(allocator, "step", None)):
            raise InvalidInput(f"{type(allocator).__name__} has no step(q, ydot_d) method, "
                               "expected a steering law law(delta, hdot_d, t) or an allocator",
                               name="allocator", value=type(allocator).__name__)
        self.allocator = allocator
        self.name = str(getattr(allocator, "name", "") or type(allocator).__name__)

    def reset(self, delta0: FloatArray) -> None:
        """Reset the allocator's state at the initial gimbal angles (if it has a reset)."""
        reset = getattr(self.allocator, "reset", None)
        if callable(reset):
            reset(delta0)

    def __call__(self, delta: FloatArray, hdot_d: FloatArray, t: float) -> FloatArray:
        """Return ``allocator.step(delta, hdot_d)`` (the allocator keeps its own clock)."""
        return np.asarray(self.allocator.step(delta, hdot_d), dtype=float)


def as_steering_law(law: Any) -> Any:
    """Return ``law`` as a steering law: an allocator-like object is wrapped, a callable kept.

    Raises
    ------
    InvalidInput
        Neither a ``step(q, ydot_d)`` object nor a callable.
    """
    if callable(getattr(law, "step", None)):
        return law if isinstance(law, AllocatorSteering) else AllocatorSteering(law)
    if callable(law):
        return law
    raise InvalidInput(f"steering law {law!r} is neither callable law(delta, hdot_d, t) nor an "
                       "object with step(q, ydot_d)", name="law", value=repr(law))


def law_name(law: Any) -> str:
    """Return a short name for a steering law (its ``name`` attribute or its type's name)."""
    return str(getattr(law, "name", "") or type(law).__name__)


__all__ = [
    "AllocatorSteering",
    "PseudoInverse",
    "SRDitherSteering",
    "SteeringLaw",
    "as_steering_law",
    "law_name",
]
