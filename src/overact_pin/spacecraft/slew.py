"""Rest-to-rest slews of the CMG spacecraft, simulated on the full multibody dynamics.

The loop, sampled at Ts with zero-order hold (issue 14 §2)::

    q_d ─► attitude law ─ τ_d ─► ḣ_d = −τ_d − ω × h ─► steering law ─ δ̇ ─► rate limit ─ δ̇_d ──┐
            (quaternion PD,          (gyroscopic term     (pinv, SR dither,  (2 rad/s,         │
             attitude.py)             compensated)         allocator)         direction kept)  │
       ▲                                                                                        ▼
       └── q, ω, δ measured at t_k ◄── Pinocchio aba of bus + gimbals + rotors ◄── rate loops ◄┘

At t_k = k Ts: the attitude error and τ_d (:class:`~overact_pin.spacecraft.attitude.AttitudePD`),
the rotor momentum h = h0 h(δ) of the closed form (:func:`overact_pin.systems.cmg.momentum`),
ḣ_d = −τ_d − ω × h, the steering law's δ̇, then the **gimbal-rate limit**: if the largest
‖δ̇_i‖ exceeds the limit (2 rad/s) the whole vector is scaled down to it (the torque keeps its
direction and loses magnitude); every such sample is reported (``saturated``,
``raw_rate_max``). δ̇_d is held over [t_k, t_{k+1}) by the gimbal rate loops
(:mod:`overact_pin.spacecraft.dynamics`), the rotor loops hold Ω.

Measured, reported per sample: pointing error [deg], τ_d, the **torque error**
‖A(δ_k) δ̇_d,k − ḣ_d,k‖ [N·m] (what the steering law and the rate limit fail to deliver of the
demand, at the sample), det(AAᵀ)/h0⁶, the gimbal rates, and the total angular momentum of the
spacecraft (Pinocchio's centroidal momentum, inertial frame) — conserved: no external torque.

Example
-------
>>> import numpy as np
>>> from overact_pin.spacecraft import build_spacecraft, Slew, PseudoInverse
>>> sc = build_spacecraft()
>>> res = simulate_slew(sc, PseudoInverse(h0=sc.h0), Slew([1, 0, 0], np.deg2rad(30)), duration=1.0)
>>> res.t.shape, res.delta.shape, bool(res.pointing_error_deg[-1] < 30.0)
((101,), (101, 4), True)
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from .._io import load_dataclass, save_dataclass
from .._validation import FloatArray, as_array, positive
from ..exceptions import InvalidInput, SolverError
from ..systems import cmg
from .attitude import (
    AttitudePD,
    axis_angle_quaternion,
    error_angle,
    quaternion_error,
    quaternion_multiply,
)
from .cluster import det3, momentum_and_jacobian
from .dynamics import JointRateLoops
from .integrators import (
    DEFAULT_ATOL,
    DEFAULT_INTEGRATOR,
    DEFAULT_RTOL,
    DEFAULT_SUBSTEPS,
    check_integrator,
)
from .model import Spacecraft
from .steering import as_steering_law, law_name

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Sampling period of the attitude loop and steering law [s] (the paper's allocator Ts, §3.1).
DEFAULT_TS = 0.01
#: Gimbal and rotor rate-loop gains [1/s] (the closed-loop simulator's k_w, spec §1).
DEFAULT_KW = 100.0
DEFAULT_KR = 100.0
#: A slew is complete once the pointing error stays below this [deg] to the end of the run.
DEFAULT_POINTING_TOLERANCE_DEG = 0.1


@dataclasses.dataclass(frozen=True)
class Slew:
    """A rest-to-rest slew: rotate by ``angle`` about the body ``axis``, from rest.

    Parameters
    ----------
    axis
        (3,) rotation axis in the bus frame at the start (normalised; non-zero).
    angle
        [rad] in [0, π] (reverse the axis for the other way round).
    delta0
        (4,) initial gimbal angles [rad] (default zeros: h = 0).
    attitude0
        (4,) initial attitude quaternion (x, y, z, w) (default identity; normalised).

    Raises
    ------
    InvalidInput
        Zero-length axis, angle outside [0, π], a zero quaternion or wrong shapes.

    Example
    -------
    >>> Slew([0, 0, 2], np.pi / 6).axis
    (0.0, 0.0, 1.0)
    """

    axis: tuple[float, float, float]
    angle: float
    delta0: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    attitude0: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)

    def __post_init__(self) -> None:
        ax = as_array(self.axis, "axis", (3,))
        n = float(np.linalg.norm(ax))
        if n == 0.0:
            raise InvalidInput("slew axis = (0, 0, 0) has zero length, expected a non-zero "
                               "rotation axis", name="axis", value=ax.tolist())
        try:
            angle = float(self.angle)
        except (TypeError, ValueError) as e:
            raise InvalidInput(f"slew angle = {self.angle!r} is not a number", name="angle",
                               value=self.angle) from e
        if not (math.isfinite(angle) and 0.0 <= angle <= math.pi):
            raise InvalidInput(f"slew angle = {self.angle!r} rad, expected 0 <= angle <= pi "
                               "(a larger rotation is the shorter one about the reversed axis)",
                               name="angle", value=self.angle)
        q0 = as_array(self.attitude0, "attitude0", (4,))
        nq = float(np.linalg.norm(q0))
        if nq == 0.0:
            raise InvalidInput("attitude0 = (0, 0, 0, 0), expected a non-zero quaternion",
                               name="attitude0", value=q0.tolist())
        object.__setattr__(self, "axis", tuple(float(x) for x in ax / n))
        object.__setattr__(self, "angle", angle)
        object.__setattr__(self, "delta0",
                           tuple(float(x) for x in as_array(self.delta0, "delta0", (4,))))
        object.__setattr__(self, "attitude0", tuple(float(x) for x in q0 / nq))

    @property
    def target(self) -> FloatArray:
        """Target attitude q_d = q_0 ⊗ rot(axis, angle) (x, y, z, w)."""
        return quaternion_multiply(self.attitude0, axis_angle_quaternion(self.axis, self.angle))

    def describe(self) -> str:
        """E.g. ``"30° about (1, 0, 0) from δ0 = (0, 0, 0, 0)°"``."""
        ax = ", ".join(f"{x:.3g}" for x in self.axis)
        d0 = ", ".join(f"{math.degrees(x):.4g}" for x in self.delta0)
        return f"{math.degrees(self.angle):.4g}° about ({ax}) from δ0 = ({d0})°"


@dataclasses.dataclass(frozen=True)
class SlewResult:
    """One simulated slew: samples t_k = k Ts, k = 0..K (commands: K rows, held).

    Attributes
    ----------
    t
        (K+1,) [s].
    attitude
        (K+1, 4) quaternions (x, y, z, w), bus → inertial.
    omega
        (K+1, 3) body rate [rad/s] (bus frame).
    delta, delta_dot
        (K+1, 4) gimbal angles [rad] and rates [rad/s].
    rotor_rate
        (K+1, 4) rotor rates relative to their gimbals [rad/s].
    pointing_error_deg
        (K+1,) angle of q_d* ⊗ q [deg].
    tau_d, hdot_d
        (K, 3) demanded torque and momentum rate [N·m].
    delta_dot_cmd
        (K, 4) gimbal-rate commands after the rate limit [rad/s].
    raw_rate_max
        (K,) largest ‖δ̇_i‖ the steering law asked for before the limit [rad/s].
    saturated
        (K,) bool, the rate limit was active.
    torque_error
        (K,) ‖A δ̇_cmd − ḣ_d‖ [N·m].
    det_aat
        (K+1,) det(A Aᵀ)/h0⁶ at the samples (dimensionless; 0 at a singularity).
    momentum
        (K+1, 3) total angular momentum about the centre of mass, inertial axes [N·m·s].
    slew_time
        First time [s] after which the pointing error stays below ``tolerance_deg``; NaN if
        the run ends before that.
    final_error_deg, min_det_aat, max_gimbal_rate, max_torque_error
        Error at the end [deg]; min of ``det_aat``; max ‖δ̇‖ of the true gimbals [rad/s]; max
        ``torque_error`` [N·m].
    momentum_drift
        max_k ‖H_k − H_0‖ [N·m·s]: the integrator's error (the exact flow conserves H).
    momentum_drift_relative
        ``momentum_drift`` / ‖H_0‖ (NaN if ‖H_0‖ < 1e-12 h0, e.g. a start at δ = 0, H = 0).
    steering, slew, controller
        Descriptions.
    ts, kw, kr, rate_limit, tolerance_deg, integrator, substeps, rhs_evaluations
        Settings of the run, and the right-hand-side evaluations it took.
    """

    t: FloatArray
    attitude: FloatArray
    omega: FloatArray
    delta: FloatArray
    delta_dot: FloatArray
    rotor_rate: FloatArray
    pointing_error_deg: FloatArray
    tau_d: FloatArray
    hdot_d: FloatArray
    delta_dot_cmd: FloatArray
    raw_rate_max: FloatArray
    saturated: np.ndarray
    torque_error: FloatArray
    det_aat: FloatArray
    momentum: FloatArray
    slew_time: float
    final_error_deg: float
    min_det_aat: float
    max_gimbal_rate: float
    max_torque_error: float
    momentum_drift: float
    momentum_drift_relative: float
    steering: str
    slew: str
    controller: str
    ts: float
    kw: float
    kr: float
    rate_limit: float
    tolerance_deg: float
    integrator: str
    substeps: int
    rhs_evaluations: int

    def __post_init__(self) -> None:
        for name in ("slew_time", "momentum_drift_relative"):  # JSON null back to NaN
            val = getattr(self, name)
            object.__setattr__(self, name, math.nan if val is None else float(val))

    @property
    def completed(self) -> bool:
        """Whether the pointing error settled below the tolerance before the end."""
        return math.isfinite(self.slew_time)

    @property
    def saturation_fraction(self) -> float:
        """Fraction of samples at which the gimbal-rate limit was active."""
        return float(np.mean(self.saturated)) if self.saturated.size else 0.0

    def plot(self, *others: SlewResult, fig: Figure | None = None) -> Figure:
        """Draw this run (and ``others``) like paper Fig 12 (:func:`~.plotting.plot_slews`)."""
        from .plotting import plot_slews

        return plot_slews(self, *others, fig=fig)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Save as ``path.json`` + ``path.npz`` (atomic); return the JSON path."""
        return save_dataclass(self, path, kind="SlewResult")

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SlewResult:
        """Load what :meth:`save` wrote (CheckpointError if missing or of another kind)."""
        out: SlewResult = load_dataclass(path, {"SlewResult": cls}, kind="SlewResult")
        return out


def settling_time(t: FloatArray, error: FloatArray, tolerance: float) -> float:
    """First t_k after which ``error`` stays ≤ ``tolerance`` to the end; NaN if it never does."""
    above = np.nonzero(np.asarray(error) > tolerance)[0]
    if above.size == 0:
        return float(t[0])
    k = int(above[-1]) + 1
    return float(t[k]) if k < len(t) else math.nan


def simulate_slew(spacecraft: Spacecraft, law: Any, slew: Slew, *, duration: float = 60.0,
                  controller: AttitudePD | None = None, ts: float = DEFAULT_TS,
                  kw: float = DEFAULT_KW, kr: float = DEFAULT_KR,
                  rate_limit: float = cmg.GIMBAL_RATE_LIMIT,
                  tolerance_deg: float = DEFAULT_POINTING_TOLERANCE_DEG,
                  integrator: str = DEFAULT_INTEGRATOR, substeps: int = DEFAULT_SUBSTEPS,
                  rtol: float = DEFAULT_RTOL, atol: float = DEFAULT_ATOL) -> SlewResult:
    """Simulate a rest-to-rest slew on the full multibody dynamics (bus, gimbals, rotors).

    Parameters
    ----------
    spacecraft
        :func:`~overact_pin.spacecraft.model.build_spacecraft`'s model.
    law
        Steering law ``law(delta, hdot_d, t) -> delta_dot`` (:mod:`.steering`), or an object
        with ``step(q, ydot_d)`` (an allocator on the gimbal angles; reset with δ(0)).
    slew
        The manoeuvre (:class:`Slew`).
    duration
        Simulated time [s] (> 0).
    controller
        Attitude law; default :meth:`AttitudePD.from_bandwidth` on the spacecraft's total
        inertia at δ(0) (ω_n = 0.4 rad/s, ζ = 0.9).
    ts
        Sampling period [s] of the attitude loop and steering law (ZOH).
    kw, kr
        Gimbal and rotor rate-loop gains [1/s].
    rate_limit
        Gimbal-rate limit [rad/s] (> 0), applied by scaling the command vector.
    tolerance_deg
        Pointing tolerance [deg] defining ``slew_time``.
    integrator, substeps, rtol, atol
        Passed to :func:`~overact_pin.spacecraft.integrators.integrate_interval`.

    Returns
    -------
    SlewResult

    Raises
    ------
    InvalidInput
        A parameter out of range.
    UnknownName
        Unknown integrator.
    SolverError
        The steering law returned a non-finite rate, or the integrator failed.
    """
    T = positive(duration, "duration")
    h = positive(ts, "ts")
    limit = positive(rate_limit, "rate_limit")
    tol = positive(tolerance_deg, "tolerance_deg")
    check_integrator(integrator)
    steer = as_steering_law(law)
    sc = spacecraft
    model = sc.model
    data = model.createData()
    dyn = JointRateLoops(model, sc.actuated_v, np.r_[np.full(4, positive(kw, "kw")),
                                                       np.full(4, positive(kr, "kr"))])
    delta0 = np.array(slew.delta0)
    q = sc.configuration(attitude=slew.attitude0, delta=delta0)
    v = sc.velocity()
    pd = controller if controller is not None else AttitudePD.from_bandwidth(
        sc.total_inertia(q))
    q_d = slew.target
    reset = getattr(steer, "reset", None)
    if callable(reset):
        reset(delta0.copy())
    K = int(round(T / h))
    gq, gv, rv = sc.gimbal_q, sc.gimbal_v, sc.rotor_v
    beta, h0 = sc.beta, sc.h0
    rotor_cmd = np.full(4, sc.rotor_speed)

    Q = np.empty((K + 1, model.nq))
    V = np.empty((K + 1, model.nv))
    tau_d = np.empty((K, 3))
    hdot_d = np.empty((K, 3))
    cmd = np.empty((K, 4))
    raw_max = np.empty(K)
    sat = np.zeros(K, dtype=bool)
    terr = np.empty(K)
    det = np.empty(K + 1)
    nfev = 0
    integral = np.zeros(3)
    for k in range(K + 1):
        Q[k], V[k] = q, v
        delta = q[gq]
        hvec, A = momentum_and_jacobian(delta, beta=beta, h0=h0)
        det[k] = det3(A @ A.T) / h0**6
        if k == K:
            break
        omega = v[3:6]
        e = quaternion_error(q[3:7], q_d)
        integral = integral + 2.0 * e * h
        tau = pd.torque(e, omega, integral)
        w1, w2, w3 = omega.tolist()
        h1, h2, h3 = hvec.tolist()
        hd = -tau - np.array([w2 * h3 - w3 * h2, w3 * h1 - w1 * h3, w1 * h2 - w2 * h1])
        rates = np.asarray(steer(delta.copy(), hd, k * h), dtype=float)
        if rates.shape != (4,) or not np.all(np.isfinite(rates)):
            raise SolverError(f"steering law {law_name(steer)} returned {rates!r} at t = "
                              f"{k * h:.4g} s, expected 4 finite gimbal rates", value=rates)
        peak = float(np.max(np.abs(rates)))
        if peak > limit:
            rates = rates * (limit / peak)
            sat[k] = True
        raw_max[k] = peak
        tau_d[k], hdot_d[k], cmd[k] = tau, hd, rates
        terr[k] = float(np.linalg.norm(A @ rates - hd))
        q, v, n = dyn.step(q, v, np.concatenate([rates, rotor_cmd]), h, method=integrator,
                           substeps=substeps, rtol=rtol, atol=atol)
        nfev += n
    t: FloatArray = np.arange(K + 1, dtype=np.float64) * h
    att = Q[:, 3:7].copy()
    err = np.degrees([error_angle(a, q_d) for a in att])
    H = np.array([np.asarray(pin.computeCentroidalMomentum(model, data, Q[k], V[k]).angular)
                  for k in range(K + 1)])
    h_ref = float(np.linalg.norm(H[0]))
    drift = float(np.max(np.linalg.norm(H - H[0], axis=1)))
    return SlewResult(
        t=t, attitude=att, omega=V[:, 3:6].copy(), delta=Q[:, gq].copy(),
        delta_dot=V[:, gv].copy(), rotor_rate=V[:, rv].copy(), pointing_error_deg=err,
        tau_d=tau_d, hdot_d=hdot_d, delta_dot_cmd=cmd, raw_rate_max=raw_max, saturated=sat,
        torque_error=terr, det_aat=det, momentum=H,
        slew_time=settling_time(t, err, tol), final_error_deg=float(err[-1]),
        min_det_aat=float(det.min()), max_gimbal_rate=float(np.abs(V[:, gv]).max()),
        max_torque_error=float(terr.max()) if K else 0.0, momentum_drift=drift,
        momentum_drift_relative=drift / h_ref if h_ref > 1e-12 * h0 else math.nan,
        steering=law_name(steer), slew=slew.describe(), controller=pd.describe(), ts=h,
        kw=float(kw), kr=float(kr), rate_limit=limit, tolerance_deg=tol,
        integrator=integrator, substeps=int(substeps), rhs_evaluations=nfev,
    )


def singular_slew(angle: float = math.radians(30.0), *,
                  beta: float = cmg.DEFAULT_BETA) -> Slew:
    """Return the slew through the elliptic internal singularity δ = (−90°, 0, 90°, 0) (Wie's).

    At that start h = 2 cos β h0 x (inside the envelope) and x is the singular direction: no
    gimbal rate gives torque along x. The slew is about −x, so its first demand is ḣ_d ∥ +x
    (more momentum along the singular direction): along the symmetric path δ = (−a, 0, a, 0)
    h_x = 2 cos β h0 sin a is at its maximum, so only leaving that path (moving δ2, δ4, which
    the pseudo-inverse never commands here) gives it.

    Example
    -------
    >>> np.rad2deg(singular_slew().delta0).round(6).tolist()
    [-90.0, 0.0, 90.0, 0.0]
    """
    d1, d2, d3, d4 = cmg.singular_gimbal_angles([1.0, 0.0, 0.0], [1, -1, 1, 1], beta=beta)
    return Slew((-1.0, 0.0, 0.0), angle, delta0=(float(d1), float(d2), float(d3), float(d4)))


__all__ = [
    "DEFAULT_KR",
    "DEFAULT_KW",
    "DEFAULT_POINTING_TOLERANCE_DEG",
    "DEFAULT_TS",
    "Slew",
    "SlewResult",
    "settling_time",
    "simulate_slew",
    "singular_slew",
]
