"""The closed-loop simulation: outer loop, allocator, low-level loop and plant, sample by sample.

See :mod:`overact_pin.closed_loop` for the loop and the three models of the joint motion.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, positive
from ..allocators.resolve import resolve_allocator
from ..exceptions import InvalidInput, SolverError
from ..kernels.backend import resolve_backend
from ..references import Reference, as_reference
from ..robot import Robot
from ..robot.limits import check_within_limits, rate_bounds
from .compiled import CompiledPlant, compiled_plant
from .noise import MeasurementNoise, as_noise
from .options import (
    DEFAULT_ATOL,
    DEFAULT_KW,
    DEFAULT_RTOL,
    DISCRETIZATIONS,
    DYNAMICS,
    INTEGRATORS,
    choice,
    default_q0,
    model_errors,
)
from .outer import outer_loop
from .plant import RigidBody, integrate
from .result import ClosedLoopResult, direction_deviation

if TYPE_CHECKING:
    from ..allocators.base import Allocator, AllocatorParams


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
    backend: str | None = None,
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
    backend
        ``"numba"``, ``"numpy"`` or ``None`` (numba where it imports,
        :func:`overact_pin.kernels.backend.resolve_backend`): the backend of an allocator built
        here and of the plant. With numba, ``dynamics="rigid"`` on a planar arm with the
        ``"RK45"``/``"dopri5"`` integrator runs compiled (:mod:`.compiled`): the whole loop in
        one kernel for a compiled EKF, the plant's intervals otherwise. Trajectories agree
        with the numpy backend to round-off (1e-12 relative on the paper's run, tested).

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
        ``dynamics``, ``integrator``, ``discretization`` or ``backend`` is not one of the
        valid names.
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
    dynamics = choice(dynamics, "dynamics", DYNAMICS)  # type: ignore[assignment]
    integrator = choice(integrator, "integrator", INTEGRATORS)
    discretization = choice(discretization, "discretization", DISCRETIZATIONS)
    backend = resolve_backend(backend)
    alloc = resolve_allocator(robot, allocator, protocol=True, backend=backend)
    ts = positive(alloc.ts, "allocator.ts")
    kw = positive(kw, "kw")
    duration = positive(duration, "duration")
    rtol, atol = positive(rtol, "rtol"), positive(atol, "atol")
    delay = positive(delay, "delay", strict=False)
    d_steps = int(round(delay / ts))
    if abs(delay / ts - d_steps) > 1e-9 * max(1.0, delay / ts):
        raise InvalidInput(f"delay = {delay!r} s is not a multiple of ts = {ts} s",
                           name="delay", value=delay)
    errors = model_errors(model_error, n)
    if errors is not None and dynamics != "rigid":
        raise InvalidInput(f"model_error needs dynamics='rigid' (got {dynamics!r}: the "
                           "'lag' and 'kinematic' models assume an exact low-level loop)",
                           name="model_error", value=errors)
    noise_model = as_noise(noise)
    outer, controller_desc = outer_loop(controller, ts, m, discretization)
    feedforward = bool(feedforward)
    q_init = default_q0(robot) if q0 is None else as_array(q0, "q0", (n,))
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

    plant: RigidBody | CompiledPlant | None = None
    if dynamics == "rigid":
        robot.check_mass_matrix(q_init)  # once: the integrator's dynamics are unchecked
        model = robot if errors is None else robot.with_inertia_scale(1.0 + np.asarray(errors))
        if backend == "numba" and integrator in ("RK45", "dopri5"):
            plant = compiled_plant(robot, model, kw, rtol=rtol, atol=atol)
        if plant is None:
            plant = RigidBody(robot, model, kw)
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
    fused = isinstance(plant, CompiledPlant) and plant.fuses(alloc)
    if fused:  # the whole loop in one kernel (the compiled EKF on a planar arm)
        assert isinstance(plant, CompiledPlant)
        nfev = plant.run_loop(alloc, q_init, ts, Yd, Vd, outer, feedforward, noise_q, noise_v,
                              noise_model is not None, d_steps, q_lim, v_lim, limited,
                              Q, V, U, QD, TAU)
    for k in range(0 if fused else K):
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
        if isinstance(plant, CompiledPlant):
            TAU[k] = plant.torque(q, v, qd, noise_q[k], noise_v[k])
            x, calls = plant.interval(q, v, t[k], t[k + 1], qd, noise_q[k], noise_v[k],
                                      noise_model is not None)
            nfev += calls
            q, v = x[:n].copy(), x[n:].copy()
        elif plant is not None:
            plant.qdot_d = qd
            if noise_model is not None:
                plant.noise = (noise_q[k], noise_v[k])
            TAU[k] = plant.torque(q, v)
            x, calls = integrate(plant, np.concatenate((q, v)), t[k], t[k + 1], integrator,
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
    direction_dev = direction_deviation(np.diff(Y, axis=0), ref.path_direction(t[:-1]))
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


__all__ = ["simulate_closed_loop"]
