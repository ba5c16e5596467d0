"""Closed-loop simulation on the full rigid-body dynamics (paper §5, Fig 12; spec §1, §7).

Modules: :mod:`.simulate` (:func:`simulate_closed_loop`), :mod:`.result`
(:class:`ClosedLoopResult`), :mod:`.noise` (:class:`MeasurementNoise`), :mod:`.outer` (the
discretised outer loop), :mod:`.plant` (the numpy plant: Pinocchio's dynamics integrated per
sample), :mod:`.compiled` (the numba plant of planar arms), :mod:`.options` (names, defaults
and their checks).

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

Backends: with ``backend="numba"`` (the default where numba imports) the rigid planar arm runs on
compiled kernels (:mod:`.compiled`; the whole loop in one call with the compiled EKF), within
round-off of the numpy backend (Pinocchio's RNEA/ABA), which stays the reference.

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

from .noise import MeasurementNoise
from .options import (
    DEFAULT_ATOL,
    DEFAULT_KW,
    DEFAULT_RTOL,
    DISCRETIZATIONS,
    DYNAMICS,
    INTEGRATORS,
)
from .result import ClosedLoopResult
from .simulate import simulate_closed_loop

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
