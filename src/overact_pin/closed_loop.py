"""Closed-loop simulation on the full rigid-body dynamics (paper §5, Fig 12; spec §1, §7).

The loop of paper Fig 3/10, with the true dynamics of paper §2 in place of the kinematic model::

    y_d ──(+)── K(z) ── u_d = ẏ_d ── allocator ── q̇_d ──[delay]── low-level ── τ ── robot ──┬── q, q̇
          (−)│         (outer loop,     (Ts, ZOH)              controller             │
             └── y_m = h(q_m) ◄──── q_m = q + noise ◄─────────────────────────────────┘

- **True dynamics** (paper eq 4): ``M(q) q̈ + C(q, q̇) q̇ + g(q) = τ``, from the :class:`Robot`
  (Pinocchio's ABA: :meth:`Robot.forward_dynamics`).
- **Low-level controller** (paper §2, spec §1), in continuous time inside the ODE right-hand
  side: ``τ = k_w M̂(q_m)(q̇_d − q̇_m) + Ĉ(q_m, q̇_m)``. Both the gain's inertia matrix M̂ (the
  paper's ``K = k_w A(q_m)``) and the nonlinear effects Ĉ come from the controller's *model*
  robot: the true robot, or ``robot.with_inertia_scale(1 + model_error)`` for a parametric
  error. A controller can only evaluate its model, so the model error enters both terms. τ is
  computed in one call as the model's inverse dynamics ``τ = RNEA_model(q_m, q̇_m, k_w(q̇_d − q̇_m))
  = M̂ k_w(q̇_d − q̇_m) + Ĉ q̇_m + ĝ`` (Ĉ includes the model's gravity torques, zero for the
  horizontal planar arm). With an exact model, ``q̈ = k_w(q̇_d − q̇)``: a first-order lag.
- **Allocator and outer loop**, both sampled at the allocator's ``Ts`` with zero-order hold: at
  ``t_k = k Ts`` the joints are measured, the outer loop computes ``u_d`` from
  ``y_d(t_k) − h(q_m)``, the allocator turns it into ``q̇_d``, and ``q̇_d`` is held over
  ``[t_k, t_{k+1})`` (after an optional pure delay of a whole number of samples).
- **Outer-loop law**: ``u_d = K(y_d − y)``, the PI alone as in paper Fig 3/10
  (``feedforward=False``, the default); ``feedforward=True`` adds the reference rate:
  ``u_d = ẏ_ref + K(y_d − y)``. ``controller=None`` runs the *open loop*: ``u_d = ẏ_ref`` (so the
  same function gives the open-loop run of paper Fig 12's comparison).
- **Discretisation of K**: a continuous-time python-control ``TransferFunction`` or
  ``StateSpace`` is discretised at Ts with :func:`control.c2d`, Tustin by default (for the PI
  ``kp + ki/s`` this is the trapezoidal integral, the sampled controller closest to the
  continuous design of paper §5); ``discretization="zoh"`` gives ``kp + ki Ts/(z − 1)``. A
  discrete controller is used as is (its ``dt`` must be Ts). A SISO controller is applied to
  every axis (paper §5: "a single controller K(s) applied to both degrees of freedom"); a MIMO
  one must be m × m.

Three models of the joint motion (``dynamics``):

- ``"rigid"`` (default): the true rigid-body dynamics under the low-level controller, integrated
  with a Dormand–Prince 5(4) pair over each sampling interval: the right-hand
  side jumps at every sample, where ``q̇_d`` changes, so each interval is its own initial-value
  problem (an integrator stepping across samples would smear the jump). The default is this
  package's own Dormand–Prince integrator (:func:`overact_pin.dopri.dopri5`), because building a
  ``solve_ivp`` solver for each of the 100 intervals per simulated second costs more than the
  dynamics; it is the method and step-size control of ``solve_ivp(method="RK45")`` and takes the
  same steps (tested), and ``integrator="solve_ivp:RK45"`` (or any other ``solve_ivp`` method)
  goes through ``solve_ivp`` itself;
- ``"lag"``: the exact zero-order-hold solution of ``q̈ = k_w(q̇_d − q̇)`` (the closed form of the
  low-level loop with an exact model): ``q̇(t_k + s) = q̇_d + (q̇_k − q̇_d) e^{−k_w s}``;
- ``"kinematic"``: the allocator's design model ``q_{k+1} = q_k + Ts q̇_d`` (spec §1).

Joint limits hold in all three: the rate sent to the low-level loop is saturated by the
position limits over one Ts (and by the URDF velocity limits with ``rate_limits=True``;
:func:`overact_pin.robot.limits.rate_bounds`), and a joint that still passes a position limit
stops there (its rate set to 0, an inelastic end stop). ``qdot_d`` records the allocator's
command before the saturation. The rate limits are off by default: the paper's loop has none,
and the planar arm's 10 rad/s (a setting of its URDF for the ``"qp"`` allocator) is exceeded
in the paper's closed-loop validation.

Example
-------
>>> import control
>>> from overact_pin import Robot
>>> from overact_pin.allocators import make_allocator
>>> from overact_pin.references import Ramp
>>> robot = Robot.planar_3r()
>>> pi = control.tf([6.56, 13.74], [1, 0])          # paper §5: K = 6.56 + 13.74/s
>>> ramp = Ramp.from_angle(0.3, slope=1.0)          # from the initial output, 1 m/s
>>> res = simulate_closed_loop(robot, make_allocator("ekf", robot), pi, ramp, duration=0.5)
>>> res.q.shape, res.ydot_d.shape, bool(res.max_path_deviation < 0.01)    # [m]
((51, 3), (50, 2), True)
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import control
import numpy as np
from numpy.typing import ArrayLike
from scipy.integrate import solve_ivp

from ._io import load_dataclass, save_dataclass
from ._validation import FloatArray, as_array, positive
from .allocators.resolve import resolve_allocator
from .dopri import dopri5
from .exceptions import InvalidInput, OveractError, SolverError, UnknownName
from .open_loop import MOTION_THRESHOLD
from .references import Reference, as_reference
from .robot import Robot
from .robot.limits import check_within_limits, rate_bounds

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .allocators.base import Allocator, AllocatorParams

#: The joint-motion models of :func:`simulate_closed_loop`.
DYNAMICS: tuple[str, ...] = ("rigid", "lag", "kinematic")
#: Integrators accepted for ``dynamics="rigid"``: ``"RK45"`` (Dormand–Prince 5(4) by
#: :func:`overact_pin.dopri.dopri5`; ``"dopri5"`` is the same), ``"solve_ivp:RK45"`` and the
#: other ``solve_ivp`` methods (through ``solve_ivp``).
INTEGRATORS: tuple[str, ...] = ("RK45", "dopri5", "solve_ivp:RK45", "DOP853", "RK23", "Radau",
                                "BDF", "LSODA")
#: :func:`control.c2d` methods accepted to discretise a continuous-time outer-loop controller.
DISCRETIZATIONS: tuple[str, ...] = ("tustin", "zoh", "foh", "euler", "backward_diff")

#: Low-level joint-rate gain [rad/s] (spec §1 [resolved]: the paper gives none).
DEFAULT_KW = 100.0
#: Integration tolerances of ``dynamics="rigid"`` (state q [rad], q̇ [rad/s]). On the paper's
#: planar arm (EKF, 3 s ramp along its worst direction, exact or 20 % model error) they keep the
#: output within 3e-7 m of a DOP853 run at rtol 1e-12, with 7 right-hand-side evaluations per
#: sample (one accepted step of Ts) once the allocator's transient has passed, 19 during it.
DEFAULT_RTOL = 1e-4
DEFAULT_ATOL = 1e-7


@dataclasses.dataclass(frozen=True)
class MeasurementNoise:
    """Gaussian measurement noise of the joints (the paper's announced next step, §6).

    A new draw is taken at every sample ``t_k`` and held over ``[t_k, t_{k+1})``: the allocator
    and the outer loop see ``q_m = q(t_k) + n_q``; the low-level controller sees
    ``q_m = q(t) + n_q`` and ``q̇_m = q̇(t) + n_q̇`` (zero-order-hold sensor samples).

    Parameters
    ----------
    q_std
        Standard deviation [rad] on q, a scalar or one value per joint (n,), ≥ 0.
    qdot_std
        Standard deviation [rad/s] on q̇, a scalar or one value per joint (n,), ≥ 0 (unused by
        ``dynamics="kinematic"``, which has no rate measurement).

    Example
    -------
    >>> MeasurementNoise(q_std=1e-4).qdot_std
    0.0
    """

    q_std: float | tuple[float, ...] = 0.0
    qdot_std: float | tuple[float, ...] = 0.0

    def __post_init__(self) -> None:
        for name in ("q_std", "qdot_std"):
            val = getattr(self, name)
            arr = as_array(val, name)
            if arr.ndim > 1 or np.any(arr < 0):
                raise InvalidInput(
                    f"{name} = {val!r}, expected a standard deviation >= 0 (scalar or one per "
                    "joint)", name=name, value=val,
                )
            object.__setattr__(self, name, float(arr) if arr.ndim == 0 else
                               tuple(float(x) for x in arr))

    def expanded(self, n: int) -> tuple[FloatArray, FloatArray]:
        """Return ``(q_std (n,), qdot_std (n,))``, checking per-joint values have length ``n``."""
        out = []
        for name in ("q_std", "qdot_std"):
            arr = np.asarray(getattr(self, name), dtype=np.float64)
            if arr.ndim == 1 and arr.shape != (n,):
                raise InvalidInput(f"noise {name} has {arr.size} entries, expected 1 or n = {n}",
                                   name=name, value=getattr(self, name))
            out.append(np.broadcast_to(arr, (n,)).copy())
        return out[0], out[1]


@dataclasses.dataclass(frozen=True)
class ClosedLoopResult:
    """One closed-loop (or open-loop) run: samples at ``t_k = k Ts``, k = 0..K.

    Commands are held over ``[t_k, t_{k+1})`` and have K rows; states have K + 1.

    Attributes
    ----------
    t
        Sample times (K+1,) [s].
    q, qdot
        True joint angles and rates at the samples (K+1, n) [rad], [rad/s]
        (``"kinematic"``: ``qdot[k+1]`` is the rate held over the interval ending at ``t_{k+1}``).
    y
        True output ``h(q)`` (K+1, m) [m].
    y_d, ydot_ref
        Reference position (K+1, m) [m] and its rate (K+1, m) [m/s].
    ydot_d
        What the outer loop asked the allocator, ``u_d`` (K, m) [m/s].
    qdot_d
        The allocator's output at each sample (K, n) [rad/s]; the low-level controller receives
        ``qdot_d[k - delay_steps]`` over interval k (zero before).
    tau
        Low-level torque at the start of each interval ``t_k⁺`` (K, n) [N m]; NaN unless
        ``dynamics == "rigid"``.
    path_deviation
        Distance from ``y`` to the reference path (K+1,) [m] (for a :class:`Ramp`: the
        perpendicular distance to its line).
    direction_deviation_deg
        Angle between each output step ``y_{k+1} − y_k`` and the path's direction (K,) [deg];
        NaN where the output moved less than 1e-9 m (spec §3).
    max_path_deviation
        ``max(path_deviation)`` [m].
    max_direction_deviation_deg
        Largest defined ``direction_deviation_deg`` [deg] (NaN if the output never moved).
    ts, kw, delay
        Sampling period [s], low-level gain [rad/s], pure delay on q̇_d [s].
    dynamics, integrator, discretization
        How the run was simulated (see :func:`simulate_closed_loop`).
    closed_loop, feedforward
        Whether the outer loop was closed, and whether ``ẏ_ref`` was added to its output.
    allocator, controller, reference
        Descriptions of the allocator, the outer-loop controller (``"open loop"`` if none) and
        the reference.
    model_error
        Relative inertia errors (n,) of the low-level controller's model, or ``None`` (exact).
    noise
        ``(q_std, qdot_std)`` of the measurement noise (scalars or per-joint), or ``None``.
    rhs_evaluations
        Number of ODE right-hand-side evaluations (0 unless ``dynamics == "rigid"``).
    """

    t: FloatArray
    q: FloatArray
    qdot: FloatArray
    y: FloatArray
    y_d: FloatArray
    ydot_ref: FloatArray
    ydot_d: FloatArray
    qdot_d: FloatArray
    tau: FloatArray
    path_deviation: FloatArray
    direction_deviation_deg: FloatArray
    max_path_deviation: float
    max_direction_deviation_deg: float
    ts: float
    kw: float
    delay: float
    dynamics: str
    integrator: str
    discretization: str
    closed_loop: bool
    feedforward: bool
    allocator: str
    controller: str
    reference: str
    model_error: tuple[float, ...] | None = None
    noise: tuple[Any, Any] | None = None
    rhs_evaluations: int = 0

    def __post_init__(self) -> None:
        # JSON round trip: lists back to tuples, null back to NaN
        for name in ("model_error", "noise"):
            val = getattr(self, name)
            if isinstance(val, list):
                object.__setattr__(self, name, tuple(
                    tuple(v) if isinstance(v, list) else v for v in val))
        for name in ("max_path_deviation", "max_direction_deviation_deg"):
            val = getattr(self, name)
            object.__setattr__(self, name, math.nan if val is None else float(val))

    @property
    def n_steps(self) -> int:
        """Number of sampling intervals K."""
        return len(self.t) - 1

    @property
    def delay_steps(self) -> int:
        """The pure delay on q̇_d in samples."""
        return int(round(self.delay / self.ts))

    @property
    def error(self) -> FloatArray:
        """Tracking error ``y_d − y`` (K+1, m) [m]."""
        return self.y_d - self.y

    def plot(self, open_loop: ClosedLoopResult | None = None, fig: Figure | None = None) -> Figure:
        """Draw paper Fig 12: paths in the plane and deviations over time (vs ``open_loop``).

        Parameters
        ----------
        open_loop
            The open-loop run on the same reference (``simulate_closed_loop(...,
            controller=None)``), drawn alongside; ``None`` draws this run alone.
        fig
            A figure to draw into (new one if ``None``).
        """
        from .plots import plot_closed_loop

        return plot_closed_loop(self, open_loop=open_loop, fig=fig)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Save as ``path.json`` + ``path.npz`` (atomic); return the JSON path."""
        return save_dataclass(self, path, kind="ClosedLoopResult")

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> ClosedLoopResult:
        """Load what :meth:`save` wrote.

        Raises
        ------
        CheckpointError
            The files are missing, corrupted or hold another kind of result.
        """
        result: ClosedLoopResult = load_dataclass(path, {"ClosedLoopResult": cls},
                                                  kind="ClosedLoopResult")
        return result


# ---------------------------------------------------------------------- plant models
class _RigidBody:
    """ODE right-hand side ``ẋ = (q̇, q̈)`` of the true dynamics under the low-level controller.

    ``model=None`` applies no torque (free motion, used to test the integration). The held
    inputs ``qdot_d`` and the held measurement noise are set before each interval.
    """

    def __init__(self, robot: Robot, model: Robot | None, kw: float) -> None:
        self.n = robot.n
        self.kw = kw
        # the integrator's own arrays: Pinocchio directly (the robot's checked methods cost
        # more than the dynamics themselves at this size)
        self._forward = robot.unchecked_dynamics()[1]
        self._inverse = None if model is None else model.unchecked_dynamics()[0]
        self._zero = np.zeros(robot.n)
        self.qdot_d = np.zeros(robot.n)
        self.noise: tuple[FloatArray, FloatArray] | None = None  # held (n_q, n_q̇)

    def torque(self, q: FloatArray, v: FloatArray) -> FloatArray:
        """Low-level torque τ = k_w M̂(q_m)(q̇_d − q̇_m) + Ĉ(q_m, q̇_m) (n,) [N m]."""
        if self._inverse is None:
            return self._zero
        if self.noise is not None:
            q = q + self.noise[0]
            v = v + self.noise[1]
        return self._inverse(q, v, self.kw * (self.qdot_d - v))

    def __call__(self, t: float, x: FloatArray) -> FloatArray:
        n = self.n
        q, v = x[:n], x[n:]
        if self._inverse is None or self.noise is not None:
            tau = self.torque(q, v)
        else:  # the hot path, inlined
            tau = self._inverse(q, v, self.kw * (self.qdot_d - v))
        return np.concatenate((v, self._forward(q, v, tau)))


def _finite(rhs: Callable[[float, FloatArray], FloatArray]
            ) -> Callable[[float, FloatArray], FloatArray]:
    """Wrap ``rhs`` to raise :class:`SolverError` on a non-finite derivative.

    The dynamics are called without input checks; an overflowing state would otherwise make
    the step-size control shrink the step forever instead of failing.
    """
    def checked(t: float, x: FloatArray) -> FloatArray:
        dx = rhs(t, x)
        if not math.isfinite(float(dx.sum())):
            raise SolverError(f"the integration diverged at t = {t:.9g} s (non-finite "
                              "derivative)", t=t)
        return dx

    return checked


def _integrate(rhs: Callable[[float, FloatArray], FloatArray], x: FloatArray, t0: float,
               t1: float, method: str, rtol: float, atol: float) -> tuple[FloatArray, int]:
    """Integrate ``rhs`` from ``(t0, x)`` to ``t1``; return ``(x1, nfev)``.

    ``method`` is ``"RK45"``/``"dopri5"`` (:func:`~overact_pin.dopri.dopri5`), or a
    ``solve_ivp`` method, optionally prefixed ``"solve_ivp:"``. The first step tried is the
    whole interval (the step-size control shortens it as needed), which saves the initial-step
    estimate on every interval. A non-finite derivative raises :class:`SolverError`
    ("diverged") at once.
    """
    try:
        if method in ("RK45", "dopri5"):
            return dopri5(rhs, x, t0, t1, rtol=rtol, atol=atol)
        sol = solve_ivp(_finite(rhs), (t0, t1), x, method=method.removeprefix("solve_ivp:"),
                        rtol=rtol, atol=atol, first_step=t1 - t0)
    except OveractError as e:
        if isinstance(e, SolverError):
            raise
        # the robot rejected a diverged (non-finite) state
        raise SolverError(f"the {method} integration diverged in [{t0:.6g}, {t1:.6g}] s: {e}",
                          t=t0, method=method) from e
    if sol.status != 0:
        raise SolverError(
            f"scipy solve_ivp ({method.removeprefix('solve_ivp:')}) failed in "
            f"[{t0:.6g}, {t1:.6g}] s: {sol.message}",
            t=t0, method=method, message_scipy=sol.message,
        )
    return sol.y[:, -1], int(sol.nfev)


class _Outer:
    """A discrete-time linear controller ``x⁺ = A x + B e, u = C x + D e`` on m axes."""

    def __init__(self, A: FloatArray, B: FloatArray, C: FloatArray, D: FloatArray) -> None:
        self.A, self.B, self.C, self.D = A, B, C, D
        self.x = np.zeros(A.shape[0])

    def __call__(self, e: FloatArray) -> FloatArray:
        u = self.C @ self.x + self.D @ e
        self.x = self.A @ self.x + self.B @ e
        return u


def _outer_loop(controller: Any, ts: float, m: int, method: str) -> tuple[_Outer | None, str]:
    """Discretise ``controller`` at ``ts`` and spread a SISO one over the m axes."""
    if controller is None:
        return None, "open loop"
    sys = getattr(controller, "controller", controller)  # a PIDesign carries its controller
    if not isinstance(sys, (control.TransferFunction, control.StateSpace)):
        raise InvalidInput(
            f"controller = {controller!r}, expected a python-control TransferFunction or "
            "StateSpace (e.g. control.tf([kp, ki], [1, 0])), an object with such a .controller, "
            "or None for the open loop", name="controller", value=controller,
        )
    if control.isdtime(sys, strict=True):
        if sys.dt is not True and not math.isclose(float(sys.dt), ts, rel_tol=1e-9):
            raise InvalidInput(
                f"controller has sampling time dt = {sys.dt} s, expected the allocator's "
                f"ts = {ts} s (or give it in continuous time)", name="controller", value=sys.dt,
            )
        dsys = sys
    else:
        try:
            dsys = control.c2d(sys, ts, method=method)
        except (ValueError, np.linalg.LinAlgError) as e:
            raise InvalidInput(f"cannot discretise the controller with {method!r}: {e}",
                               name="controller", value=sys) from e
    try:
        ss = control.ss(dsys)
    except ValueError as e:
        raise InvalidInput(f"the controller cannot be realised in state space ({e}): it must be "
                           "proper", name="controller", value=sys) from e
    A, B, C, D = (np.atleast_2d(np.asarray(M, dtype=np.float64)) for M in
                  (ss.A, ss.B, ss.C, ss.D))
    nx = ss.nstates
    A, B, C = A.reshape(nx, nx), B.reshape(nx, ss.ninputs), C.reshape(ss.noutputs, nx)
    D = D.reshape(ss.noutputs, ss.ninputs)
    if ss.ninputs == ss.noutputs == 1 and m > 1:
        eye = np.eye(m)
        A, B, C = (np.asarray(np.kron(eye, M), dtype=np.float64) for M in (A, B, C))
        D = D[0, 0] * eye
    elif (ss.noutputs, ss.ninputs) != (m, m):
        raise InvalidInput(
            f"controller is {ss.noutputs}x{ss.ninputs}, expected SISO (applied per axis) or "
            f"{m}x{m} for the robot's m = {m} outputs", name="controller",
            value=(ss.noutputs, ss.ninputs),
        )
    if not all(np.all(np.isfinite(M)) for M in (A, B, C, D)):
        raise InvalidInput("the discretised controller has non-finite matrices",
                           name="controller", value=sys)
    return _Outer(A, B, C, D), _describe(sys)


def _describe(sys: Any) -> str:
    if isinstance(sys, control.TransferFunction) and sys.ninputs == sys.noutputs == 1:
        num = np.round(np.atleast_1d(np.squeeze(sys.num[0][0])), 6).tolist()
        den = np.round(np.atleast_1d(np.squeeze(sys.den[0][0])), 6).tolist()
        kind = "continuous" if control.isctime(sys) else f"dt={sys.dt}"
        return f"tf({num}, {den}, {kind})"
    kind = "continuous" if control.isctime(sys) else f"dt={sys.dt}"
    return f"{type(sys).__name__} {sys.noutputs}x{sys.ninputs} ({kind})"


def _model_error(model_error: Any, n: int) -> tuple[float, ...] | None:
    if model_error is None:
        return None
    arr = as_array(model_error, "model_error")
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise InvalidInput(
            f"model_error has shape {arr.shape}, expected a scalar or ({n},) (one relative "
            "inertia error per link)", name="model_error", value=arr.shape,
        )
    if np.any(arr <= -1.0):
        raise InvalidInput(f"model_error = {arr!r}, expected every entry > -1 (the model's "
                           "inertia is (1 + error) × the true one)", name="model_error",
                           value=arr)
    return tuple(float(x) for x in arr)


def _noise(noise: Any) -> MeasurementNoise | None:
    if noise is None or isinstance(noise, MeasurementNoise):
        return noise
    try:
        q_std, qdot_std = noise
    except (TypeError, ValueError) as e:
        raise InvalidInput(f"noise = {noise!r}, expected MeasurementNoise(q_std, qdot_std), a "
                           "pair (q_std, qdot_std) or None", name="noise", value=noise) from e
    return MeasurementNoise(q_std, qdot_std)


def _choice(value: Any, name: str, valid: tuple[str, ...]) -> str:
    if value not in valid:
        raise UnknownName(f"{name} = {value!r}; expected one of {', '.join(valid)}",
                          name=value, valid=list(valid))
    return str(value)


def _default_q0(robot: Robot) -> FloatArray:
    from .robot_spec import robot_default_q0

    return robot_default_q0(robot)


# ---------------------------------------------------------------------- the simulation
def simulate_closed_loop(
    robot: Robot,
    allocator: Allocator | AllocatorParams | str,
    controller: Any,
    reference: Reference | Callable[[float], Any],
    duration: float,
    *,
    kw: float = DEFAULT_KW,
    model_error: float | ArrayLike | None = None,
    integrator: str = "RK45",
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    noise: MeasurementNoise | tuple[Any, Any] | None = None,
    delay: float = 0.0,
    rng: int | np.random.Generator | None = None,
    q0: ArrayLike | None = None,
    feedforward: bool = False,
    dynamics: Literal["rigid", "lag", "kinematic"] = "rigid",
    discretization: str = "tustin",
    rate_limits: bool = False,
) -> ClosedLoopResult:
    """Simulate the sampled outer loop + allocator on the robot's dynamics (paper §5, Fig 12).

    See the module docstring for the loop, the low-level controller and the three joint-motion
    models.

    Parameters
    ----------
    robot
        The true robot (its masses and inertias are the truth).
    allocator
        An :class:`~overact_pin.allocators.base.Allocator` (reset to ``q0`` here; its ``ts`` is
        the sampling period of the whole loop), a registry name (``"ekf"``, ``"pinv"``...) or a
        parameter dataclass (``EKFParams``...; built with Ts = 0.01 s), or any object with
        ``reset``, ``step`` and ``ts``: :func:`overact_pin.allocators.resolve_allocator`.
    controller
        The outer loop ``K``: a python-control ``TransferFunction``/``StateSpace`` (SISO applied
        per axis, or m × m), continuous (discretised with ``discretization``) or discrete with
        ``dt = ts``; an object with such a ``.controller`` (Stage 4's ``PIDesign``); or ``None``
        for the open loop (``u_d = ẏ_ref``).
    reference
        A :class:`~overact_pin.references.Ramp`, ``Step``, ``Trajectory`` or any callable
        ``t -> (y_d (m,), ẏ_d (m,))``; a reference without origin starts at ``h(q0)``.
    duration
        Simulated time [s] > 0, rounded up to a whole number K of samples.
    kw
        Low-level joint-rate gain k_w [rad/s] > 0 (spec §1: 100 rad/s).
    model_error
        Relative errors of the low-level controller's model inertias, one per link (n,) or one
        for all: the model is ``robot.with_inertia_scale(1 + model_error)``. ``None`` = exact.
        Only with ``dynamics="rigid"``.
    integrator
        How ``dynamics="rigid"`` integrates each interval: ``"RK45"`` (default): this
        package's Dormand–Prince 5(4) (:func:`overact_pin.dopri.dopri5`, the method and
        step-size control of scipy's RK45) stepped without building a ``solve_ivp`` solver per
        interval — the same steps as ``solve_ivp(method="RK45")`` (tested), ~25 % less time
        (``"dopri5"`` is an alias); ``"solve_ivp:RK45"``: the same through ``solve_ivp``; or
        another ``solve_ivp`` method: ``"DOP853"``, ``"RK23"``, ``"Radau"``, ``"BDF"``,
        ``"LSODA"``. The first step tried is the whole interval; failures raise
        :class:`SolverError` (with scipy's message when from ``solve_ivp``).
    rtol, atol
        Integration tolerances (state: q [rad] and q̇ [rad/s]); the defaults keep the output
        within ~3e-7 m of a tight reference on the planar arm.
    noise
        Measurement noise: :class:`MeasurementNoise` or ``(q_std, qdot_std)``; ``None`` = none.
    delay
        Pure delay [s] on q̇_d between the allocator and the low-level controller, a whole number
        of samples ≥ 0 (the paper's announced next step, §6).
    rng
        Seed or generator of the noise draws (same seed, same run).
    q0
        Initial joint angles (n,) [rad], at rest, within the joint limits; default the robot's
        (:func:`~overact_pin.robot_spec.robot_default_q0`: the paper's q0 on the planar arm).
    feedforward
        Add the reference rate to the controller's output (default ``False``: the paper's
        ``u_d = K(y_d − y)``, Fig 3/10).
    dynamics
        ``"rigid"`` (true dynamics), ``"lag"`` (exact ZOH closed form of the ideal low-level
        loop) or ``"kinematic"`` (``q_{k+1} = q_k + Ts q̇_d``).
    discretization
        :func:`control.c2d` method for a continuous controller: ``"tustin"`` (default),
        ``"zoh"``, ``"foh"``, ``"euler"``, ``"backward_diff"``.
    rate_limits
        Also saturate the rate sent to the low-level loop by the URDF velocity limits
        (default ``False``; the position limits always hold).

    Returns
    -------
    ClosedLoopResult

    Raises
    ------
    InvalidInput
        Wrong shapes, negative or zero ``kw``/``duration``, a non-finite reference, a delay that
        is not a multiple of Ts, a ``model_error`` of the wrong length or without
        ``dynamics="rigid"``, a controller that is not m × m or SISO.
    UnknownName
        ``dynamics``, ``integrator`` or ``discretization`` is not one of the valid names.
    SolverError
        ``solve_ivp`` failed (scipy's message is included), the state diverged, or the
        allocator returned a non-finite rate.
    RobotModelError
        ``dynamics="rigid"`` on a robot whose M(q0) is not positive definite.

    Example
    -------
    >>> import control
    >>> from overact_pin import Robot
    >>> from overact_pin.allocators import make_allocator
    >>> from overact_pin.references import Ramp
    >>> robot = Robot.planar_3r()
    >>> ramp = Ramp.from_angle(1.0)
    >>> closed = simulate_closed_loop(robot, make_allocator("pinv", robot),
    ...                               control.tf([6.56, 13.74], [1, 0]), ramp, 0.3, model_error=0.2)
    >>> opened = simulate_closed_loop(robot, make_allocator("pinv", robot), None, ramp, 0.3)
    >>> closed.closed_loop, opened.controller
    (True, 'open loop')
    """
    if not isinstance(robot, Robot):
        raise InvalidInput(f"robot = {robot!r}, expected an overact_pin Robot", name="robot",
                           value=robot)
    n, m = robot.n, robot.m
    dynamics = _choice(dynamics, "dynamics", DYNAMICS)  # type: ignore[assignment]
    integrator = _choice(integrator, "integrator", INTEGRATORS)
    discretization = _choice(discretization, "discretization", DISCRETIZATIONS)
    alloc = resolve_allocator(robot, allocator, protocol=True)
    ts = positive(alloc.ts, "allocator.ts")
    kw = positive(kw, "kw")
    duration = positive(duration, "duration")
    rtol, atol = positive(rtol, "rtol"), positive(atol, "atol")
    delay = positive(delay, "delay", strict=False)
    d_steps = int(round(delay / ts))
    if abs(delay / ts - d_steps) > 1e-9 * max(1.0, delay / ts):
        raise InvalidInput(f"delay = {delay!r} s is not a multiple of ts = {ts} s",
                           name="delay", value=delay)
    errors = _model_error(model_error, n)
    if errors is not None and dynamics != "rigid":
        raise InvalidInput(f"model_error needs dynamics='rigid' (got {dynamics!r}: the "
                           "'lag' and 'kinematic' models assume an exact low-level loop)",
                           name="model_error", value=errors)
    noise_model = _noise(noise)
    outer, controller_desc = _outer_loop(controller, ts, m, discretization)
    feedforward = bool(feedforward)
    q_init = _default_q0(robot) if q0 is None else as_array(q0, "q0", (n,))
    q_lim = robot.q_limits
    v_lim = robot.velocity_limits if rate_limits else np.full(n, np.inf)
    check_within_limits(q_lim, q_init, "q0")
    limited = bool(np.isfinite(q_lim).any())

    K = max(1, math.ceil(duration / ts - 1e-9))
    t: FloatArray = np.arange(K + 1, dtype=np.float64) * ts
    ref = as_reference(reference)
    ref_m = getattr(ref, "m", m)
    if ref_m != m:
        raise InvalidInput(f"reference has {ref_m} outputs, expected m = {m} (robot "
                           f"{robot.name!r})", name="reference", value=ref_m)
    ref = ref.anchored(robot.output(q_init))
    Yd, Vd = ref.sample(t)
    if Yd.shape[1] != m:
        raise InvalidInput(f"reference y_d has {Yd.shape[1]} entries, expected m = {m}",
                           name="reference", value=Yd.shape[1])

    gen = np.random.default_rng(rng)
    if noise_model is not None:
        q_std, v_std = noise_model.expanded(n)
        draws = gen.standard_normal((K, 2, n))
        noise_q, noise_v = draws[:, 0] * q_std, draws[:, 1] * v_std
        noise_desc: tuple[Any, Any] | None = (noise_model.q_std, noise_model.qdot_std)
    else:
        noise_q = noise_v = np.zeros((K, n))
        noise_desc = None

    plant = None
    if dynamics == "rigid":
        robot.check_mass_matrix(q_init)  # once: the integrator's dynamics are unchecked
        model = robot if errors is None else robot.with_inertia_scale(1.0 + np.asarray(errors))
        plant = _RigidBody(robot, model, kw)
    decay = math.exp(-kw * ts)
    gain = (1.0 - decay) / kw

    Q = np.empty((K + 1, n))
    V = np.empty((K + 1, n))
    U = np.empty((K, m))
    QD = np.empty((K, n))
    TAU = np.full((K, n), np.nan)
    q, v = q_init.copy(), np.zeros(n)
    Q[0], V[0] = q, v
    pending: deque[FloatArray] = deque(np.zeros(n) for _ in range(d_steps))
    alloc.reset(q_init)
    output = robot.output
    nfev = 0
    for k in range(K):
        qm = q + noise_q[k]
        if outer is None:
            u = Vd[k]
        else:
            u = outer(Yd[k] - output(qm))
            if feedforward:
                u = u + Vd[k]
        qd = np.asarray(alloc.step(qm, u), dtype=np.float64)
        if qd.shape != (n,) or not np.all(np.isfinite(qd)):
            raise SolverError(
                f"the allocator returned qdot_d = {qd!r} at t = {t[k]:.6g} s, expected a finite "
                f"({n},) vector", t=t[k], value=qd,
            )
        U[k], QD[k] = u, qd
        if d_steps:
            pending.append(qd)
            qd = pending.popleft()
        lo, hi = rate_bounds(q_lim, v_lim, q, ts)  # the actuators' rate and stroke limits
        qd = np.minimum(np.maximum(qd, lo), hi)
        if plant is not None:
            plant.qdot_d = qd
            if noise_model is not None:
                plant.noise = (noise_q[k], noise_v[k])
            TAU[k] = plant.torque(q, v)
            x, calls = _integrate(plant, np.concatenate((q, v)), t[k], t[k + 1], integrator,
                                  rtol, atol)
            nfev += calls
            q, v = x[:n].copy(), x[n:].copy()
        elif dynamics == "lag":
            target = qd - noise_v[k]
            q = q + ts * target + (v - target) * gain
            v = target + (v - target) * decay
        else:
            q = q + ts * qd
            v = qd
        if limited:  # a joint at a position limit stops there (inelastic end stop)
            stop = (q < q_lim[:, 0]) | (q > q_lim[:, 1])
            if stop.any():
                q = np.minimum(np.maximum(q, q_lim[:, 0]), q_lim[:, 1])
                v = np.where(stop, 0.0, v)
        Q[k + 1], V[k + 1] = q, v

    Y = robot.kinematics_batch(Q)[0]
    path_dev = ref.path_distance(Y, t)
    direction_dev = _direction_deviation(np.diff(Y, axis=0), ref.path_direction(t[:-1]))
    finite = direction_dev[np.isfinite(direction_dev)]
    return ClosedLoopResult(
        t=t, q=Q, qdot=V, y=Y, y_d=Yd, ydot_ref=Vd, ydot_d=U, qdot_d=QD, tau=TAU,
        path_deviation=path_dev, direction_deviation_deg=direction_dev,
        max_path_deviation=float(path_dev.max()),
        max_direction_deviation_deg=float(finite.max()) if finite.size else math.nan,
        ts=ts, kw=kw, delay=delay, dynamics=dynamics,
        integrator=integrator if dynamics == "rigid" else "none",
        discretization=discretization if outer is not None else "none",
        closed_loop=outer is not None, feedforward=feedforward,
        allocator=str(getattr(alloc, "name", "") or type(alloc).__name__),
        controller=controller_desc, reference=repr(ref), model_error=errors, noise=noise_desc,
        rhs_evaluations=nfev,
    )


def _direction_deviation(dY: FloatArray, D: FloatArray) -> FloatArray:
    """Angle [deg] between each output step ``dY`` (K, m) and the unit directions ``D`` (K, m).

    NaN where the step is not longer than Stage 3's motion threshold (1e-9 m, spec §3) or the
    direction is undefined.
    """
    norm = np.linalg.norm(dY, axis=1)
    ok = (norm > MOTION_THRESHOLD) & np.all(np.isfinite(D), axis=1)
    cos = np.einsum("km,km->k", dY, np.where(np.isfinite(D), D, 0.0)) / np.where(ok, norm, 1.0)
    return np.where(ok, np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))), np.nan)


__all__ = [
    "DEFAULT_ATOL",
    "DEFAULT_KW",
    "DEFAULT_RTOL",
    "DISCRETIZATIONS",
    "DYNAMICS",
    "INTEGRATORS",
    "ClosedLoopResult",
    "MeasurementNoise",
    "simulate_closed_loop",
]
