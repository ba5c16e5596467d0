"""Identification of the block "steering law + gimbal rate loops" on the full multibody model.

The attitude loop sees the cluster as a block from the momentum-rate demand ḣ_d (3,) [N·m] to
the realised rate ḣ of the rotor momentum h(δ) (closed form,
:func:`~overact_pin.spacecraft.cluster.momentum_and_jacobian`). That block is what the package's
identification (:func:`overact_pin.identification.identify`, paper §4) models as the coupled
first-order system ẏ = (1/s) C_c (t1 ẏ_d − t2 ẏ) with m = 3 and
C_c = I + c (11ᵀ − I)/(m − 1): the method applies as it is, with y = h [N·m·s] and ẏ_d = ḣ_d.

:func:`steering_step_responses` records the open-loop responses it needs: from rest at each
initial gimbal configuration δ0, a step ḣ_d = V d_i held for ``duration`` seconds along each of
the N directions d_i of :func:`overact_pin.directions.unit_directions`, every sample passing
through the steering law and the gimbal-rate limit, the gimbal and rotor rate loops and
Pinocchio's ``aba`` of bus + gimbals + rotors (the simulator of :mod:`.slew`, attitude loop
open). The result is duck-typed like an :class:`~overact_pin.open_loop.OpenLoopResult`
(``directions``, ``t``, ``y``, ``n_steps``, ``deviation_deg``, ``suite.speed``, ``suite.ts``).

Measured (default spacecraft, SR-dither inverse, V = 0.2 N·m, the two :data:`DEFAULT_DELTA0S`,
14 directions each): t2 ≈ k_w = 100/s (the gimbal loops' lag; the sampled
steering adds the half-sample lead the identification's interval averaging accounts for),
t1/t2 ≈ 1, c below 0.01 — the cluster delivers the demand to within a 10 ms lag.

Example
-------
>>> from overact_pin.spacecraft import build_spacecraft, SRDitherSteering
>>> sc = build_spacecraft()
>>> res = steering_step_responses(sc, SRDitherSteering(h0=sc.h0), n_directions=2,
...                               duration=0.1)
>>> res.y.shape   # 2 directions x the 2 default starts, 11 samples, h (3,)
(4, 11, 3)
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, positive, positive_int
from ..directions import unit_directions
from ..exceptions import SolverError
from ..identification import Identification, identify
from ..systems import cmg
from .cluster import momentum_and_jacobian
from .dynamics import JointRateLoops
from .integrators import DEFAULT_ATOL, DEFAULT_INTEGRATOR, DEFAULT_RTOL, check_integrator
from .model import Spacecraft
from .slew import DEFAULT_KR, DEFAULT_KW, DEFAULT_TS
from .steering import as_steering_law, law_name

#: Step amplitude V of ḣ_d [N·m] (a quarter of the nominal slews' 0.83 N·m peak demand: the
#: small-signal regime the attitude design linearises).
DEFAULT_AMPLITUDE = 0.2
#: Length of each step [s] (30 samples: the 10 ms transient and a cruise).
DEFAULT_DURATION = 0.3
#: Initial gimbal configurations [rad]: the zero-momentum start of the slews (det AAᵀ = 1.19
#: h0⁶) and a generic interior configuration (h = 0.5 h0, det AAᵀ = 0.92 h0⁶); the small-signal
#: box of the attitude design (near-singular starts are the steering laws' business, not the
#: linear model's: at δ0 = (0.5, −0.5, 0.5, −0.5), det AAᵀ = 0.006 h0⁶, the SR inverse's
#: torque error makes c ≈ 0.9).
DEFAULT_DELTA0S: tuple[tuple[float, float, float, float], ...] = (
    (0.0, 0.0, 0.0, 0.0), (0.4, -0.2, 0.3, 0.1))


@dataclasses.dataclass(frozen=True)
class StepSuite:
    """The manoeuvre settings :func:`~overact_pin.identification.identify` reads.

    Attributes
    ----------
    speed
        Step amplitude V of ḣ_d [N·m].
    ts
        Sampling period [s].
    """

    speed: float
    ts: float


@dataclasses.dataclass(frozen=True)
class SteeringStepResponses:
    """Open-loop step responses of steering law + gimbal loops (one row per manoeuvre).

    Attributes
    ----------
    directions
        (N, 3) unit step directions d_i (repeated per initial configuration).
    t
        (K+1,) sample times [s].
    y
        (N, K+1, 3) cluster momentum h(δ_k) − h(δ0) [N·m·s], bus axes.
    n_steps
        (N,) valid steps (K each).
    deviation_deg
        (N,) angle between the final h − h(δ0) and d_i [deg].
    delta0
        (N, 4) initial gimbal angles [rad].
    suite
        :class:`StepSuite` (V, Ts).
    allocator
        The steering law's name.
    """

    directions: FloatArray
    t: FloatArray
    y: FloatArray
    n_steps: np.ndarray
    deviation_deg: FloatArray
    delta0: FloatArray
    suite: StepSuite
    allocator: str


def steering_step_responses(spacecraft: Spacecraft, law: Any, *,
                            n_directions: int = 14, amplitude: float = DEFAULT_AMPLITUDE,
                            duration: float = DEFAULT_DURATION,
                            delta0s: Sequence[ArrayLike] = DEFAULT_DELTA0S,
                            ts: float = DEFAULT_TS, kw: float = DEFAULT_KW,
                            kr: float = DEFAULT_KR,
                            rate_limit: float = cmg.GIMBAL_RATE_LIMIT,
                            integrator: str = DEFAULT_INTEGRATOR, rtol: float = DEFAULT_RTOL,
                            atol: float = DEFAULT_ATOL) -> SteeringStepResponses:
    """Simulate ḣ_d = V d_i steps through the steering law and the gimbal loops (module doc).

    Parameters
    ----------
    spacecraft
        :func:`~overact_pin.spacecraft.model.build_spacecraft`'s model.
    law
        Steering law or allocator-like object (:func:`~.steering.as_steering_law`).
    n_directions
        Directions per initial configuration (:func:`~overact_pin.directions.unit_directions`).
    amplitude
        V [N·m] (> 0).
    duration
        Length of each step [s] (> 0).
    delta0s
        Initial gimbal configurations, each (4,) [rad].
    ts, kw, kr, rate_limit, integrator, rtol, atol
        As in :func:`~overact_pin.spacecraft.slew.simulate_slew`.

    Returns
    -------
    SteeringStepResponses

    Raises
    ------
    InvalidInput
        A parameter out of range or of the wrong shape.
    SolverError
        The steering law returned a non-finite rate.
    """
    V = positive(amplitude, "amplitude")
    h = positive(ts, "ts")
    limit = positive(rate_limit, "rate_limit")
    K = int(round(positive(duration, "duration") / h))
    check_integrator(integrator)
    dirs = unit_directions(3, positive_int(n_directions, "n_directions"))
    starts = [as_array(d, "delta0", (4,)) for d in delta0s]
    steer = as_steering_law(law)
    sc = spacecraft
    dyn = JointRateLoops(sc.model, sc.actuated_v, np.r_[np.full(4, positive(kw, "kw")),
                                                       np.full(4, positive(kr, "kr"))])
    rotor_cmd = np.full(4, sc.rotor_speed)
    rows_d, rows_y, rows_dev, rows_d0 = [], [], [], []
    for d0 in starts:
        h_start = momentum_and_jacobian(d0, beta=sc.beta, h0=sc.h0)[0]
        for d in dirs:
            reset = getattr(steer, "reset", None)
            if callable(reset):
                reset(d0.copy())
            q, v = sc.configuration(delta=d0), sc.velocity()
            y = np.empty((K + 1, 3))
            hd = V * d
            for k in range(K + 1):
                delta = q[sc.gimbal_q]
                y[k] = momentum_and_jacobian(delta, beta=sc.beta, h0=sc.h0)[0] - h_start
                if k == K:
                    break
                rates = np.asarray(steer(delta.copy(), hd, k * h), dtype=float)
                if rates.shape != (4,) or not np.all(np.isfinite(rates)):
                    raise SolverError(f"steering law {law_name(steer)} returned {rates!r}, "
                                      "expected 4 finite gimbal rates", value=rates)
                peak = float(np.max(np.abs(rates)))
                if peak > limit:
                    rates = rates * (limit / peak)
                q, v, _ = dyn.step(q, v, np.concatenate([rates, rotor_cmd]), h,
                                   method=integrator, rtol=rtol, atol=atol)
            moved = y[-1] / max(float(np.linalg.norm(y[-1])), 1e-300)
            rows_dev.append(float(np.degrees(np.arccos(np.clip(moved @ d, -1.0, 1.0)))))
            rows_d.append(d)
            rows_y.append(y)
            rows_d0.append(d0)
    n = len(rows_d)
    return SteeringStepResponses(
        directions=np.array(rows_d), t=np.arange(K + 1, dtype=np.float64) * h,
        y=np.array(rows_y), n_steps=np.full(n, K, dtype=np.int64),
        deviation_deg=np.array(rows_dev), delta0=np.array(rows_d0), suite=StepSuite(V, h),
        allocator=law_name(steer))


def identify_steering(spacecraft: Spacecraft, law: Any, **options: Any) -> Identification:
    """Identify (t1, t2, c) of steering law + gimbal loops with the package's method.

    ``options`` go to :func:`steering_step_responses`; the fit is
    :func:`overact_pin.identification.identify` (m = 3) on its result, fit window the default.

    Example
    -------
    >>> from overact_pin.spacecraft import build_spacecraft, SRDitherSteering
    >>> sc = build_spacecraft()
    >>> ident = identify_steering(sc, SRDitherSteering(h0=sc.h0), n_directions=2,
    ...                           delta0s=[(0, 0, 0, 0)], duration=0.1)
    >>> bool(80.0 < ident.t2_nominal < 130.0)
    True
    """
    return identify(steering_step_responses(spacecraft, law, **options))


__all__ = [
    "DEFAULT_AMPLITUDE",
    "DEFAULT_DELTA0S",
    "DEFAULT_DURATION",
    "StepSuite",
    "SteeringStepResponses",
    "identify_steering",
    "steering_step_responses",
]
