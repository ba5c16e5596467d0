"""Open-loop manoeuvres of an allocator on the kinematic model, and the two tuning criteria.

Paper §3.1, spec §1 and §3: from the suite's q0 (``suite.initial_configuration(robot)``) the
allocator receives the constant command ``ẏ_d = V·d_i`` and the kinematic model
``q_{k+1} = q_k + Ts q̇_d`` is stepped until the position saturation or ``t_max``. Per direction:

- **deviation** [deg]: at every step with ``|Δy_k| > 1e-9`` m, the angle between
  ``Δy_k = y_{k+1} − y_k`` and ``d_i``; the manoeuvre's deviation is the largest of these
  (arccos of the smallest cosine, clipped to [−1, 1]); a manoeuvre that never moves has 0.
- **time to saturation** [s]: the first sample time ``t_k`` with
  ``|y_k − base_output| ≥ saturation_fraction × reach`` (resolution Ts); ``penalty_time`` if it
  is never reached within ``t_max``.

A manoeuvre ends at saturation, at ``t_max``, or when it **fails**: the allocator returns a
non-finite rate, or its stability monitor (the EKF's covariance P, spec §2) reports a loss of
positive definiteness (condition number above :data:`P_COND_LIMIT`) or unbounded growth
(:data:`P_GROWTH_LIMIT`). The failing step is not applied; a failed manoeuvre
keeps the deviation of the steps before, gets the penalty time, and makes the result
infeasible.

Two implementations compute the same numbers:

- ``method="batched"`` (default): every direction (and in :func:`evaluate_batch`, every
  individual of a genetic-algorithm generation: P·N rows) advances in lock-step as stacked
  numpy arrays through :meth:`Robot.kinematics_batch` and a
  :class:`~overact_pin.allocators.base.BatchAllocator`; finished rows are dropped with
  ``keep``. Each row's numbers depend on that row only, so they do not change with the batch
  composition (tested bit for bit).
- ``method="reference"``: one simulation at a time with the single
  :class:`~overact_pin.allocators.base.Allocator` and Pinocchio's :meth:`Robot.output`; slow,
  what the batched path is tested against.

Example
-------
>>> from overact_pin import Robot
>>> from overact_pin.maneuvers import ManeuverSuite
>>> from overact_pin.open_loop import evaluate_open_loop
>>> robot = Robot.planar_3r()
>>> res = evaluate_open_loop(robot, "ekf", ManeuverSuite(n_directions=4))
>>> res.deviation_deg.shape, bool(res.reached.all()), res.feasible
((4,), True, True)
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from ._validation import FloatArray
from .allocators.base import Allocator, AllocatorParams, BatchAllocator
from .allocators.health import BoolArray, Health
from .allocators.resolve import resolve_allocator as resolve
from .exceptions import InvalidInput, SolverError, UnknownName
from .kernels.backend import resolve_backend
from .maneuvers import ManeuverSuite
from .robot import Robot

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Steps with ``|Δy| ≤`` this [m] carry no direction and are skipped by the deviation (spec §3).
MOTION_THRESHOLD = 1e-9

#: Stability monitor (spec §2, "P_k staying bounded"): a row fails when λ_max(P_k) exceeds this
#: factor times its covariance scale ``max(Qd ∪ P0)``. In exact arithmetic the update keeps
#: ``P_k ≤ A^k P0 A^kᵀ + Σ_j A^j Q A^jᵀ``, i.e. λ_max(P_k) ≤ 2.8·max(Qd ∪ P0) (A is a contraction
#: of spectral radius 2/3), so exceeding 1000 times the scale means the covariance has diverged.
P_GROWTH_LIMIT = 1e3

#: Stability monitor (spec §2, "P loses positive definiteness"): a row fails when
#: ``λ_min(P_k) ≤ λ_max(P_k) / P_COND_LIMIT``. An eigenvalue below ε·λ_max (ε = 2.2e-16) is
#: round-off, its sign is noise (two correct implementations disagree on it), so "λ_min > 0" is
#: tested as "P is numerically positive definite": condition number below 1e12, far above the
#: worst condition number met inside the default search space (≈ 5e8) and far below 1/ε.
P_COND_LIMIT = 1e12

Method = Literal["batched", "reference"]


# ---------------------------------------------------------------------- results
@dataclasses.dataclass(frozen=True)
class OpenLoopResult:
    """The open-loop manoeuvres of one allocator setting (paper §3.1, Fig 6).

    Trajectory arrays are padded with NaN after each manoeuvre's end: row ``i`` holds valid
    samples ``0 … n_steps[i]`` only.

    Attributes
    ----------
    directions
        Commanded unit directions ``d_i`` (N, m).
    t
        Sample times ``k·Ts`` (K + 1,) [s], K = ``suite.n_steps_max``.
    q
        Joint angles (N, K + 1, n) [rad].
    y
        Outputs (N, K + 1, m) [m].
    ydot
        Output rates ``(y_k − y_{k−1}) / Ts`` (N, K + 1, m) [m/s]; ``ydot[:, 0] = 0`` (the arm
        starts at rest), so ``ydot[:, k]`` is the response at ``t_k`` to the command applied
        since ``t_0`` (a zero-order-hold step response).
    n_steps
        Number of steps taken per manoeuvre (N,) (int).
    reached
        Whether the saturation radius was reached (N,) (bool).
    deviation_deg
        Largest instantaneous direction deviation per manoeuvre (N,) [deg].
    time_to_saturation
        Time to the saturation radius (N,) [s]; ``suite.penalty_time`` where not reached.
    p_eig_min, p_eig_max
        Smallest / largest eigenvalue of the allocator's covariance P along each manoeuvre
        (N,) (NaN for allocators without a monitor).
    finite
        Whether every value stayed finite along each manoeuvre (N,) (bool).
    stable
        Whether the stability monitor passed along each manoeuvre (N,) (bool).
    suite
        The :class:`~overact_pin.maneuvers.ManeuverSuite` that was run.
    allocator
        Registry name of the allocator (e.g. ``"ekf"``).
    params
        The allocator's parameters as plain data (``AllocatorParams.to_dict()``).
    robot
        The robot's name.
    saturation_radius
        ``saturation_fraction × reach`` [m].
    base_output
        The robot's base position in output space (m,) [m].
    method
        ``"batched"`` or ``"reference"``.
    """

    directions: FloatArray
    t: FloatArray
    q: FloatArray
    y: FloatArray
    ydot: FloatArray
    n_steps: np.ndarray
    reached: np.ndarray
    deviation_deg: FloatArray
    time_to_saturation: FloatArray
    p_eig_min: FloatArray
    p_eig_max: FloatArray
    finite: np.ndarray
    stable: np.ndarray
    suite: ManeuverSuite
    allocator: str
    params: dict[str, Any]
    robot: str
    saturation_radius: float
    base_output: FloatArray
    method: str = "batched"

    @property
    def ydot_d(self) -> FloatArray:
        """Commanded output rate per manoeuvre ``V·d_i`` (N, m) [m/s]."""
        return self.suite.speed * self.directions

    @property
    def max_deviation_deg(self) -> float:
        """Criterion 1: the largest deviation over the directions [deg]."""
        return float(np.max(self.deviation_deg))

    @property
    def mean_time_to_saturation(self) -> float:
        """Criterion 2: the mean time to saturation over the directions [s]."""
        return float(np.mean(self.time_to_saturation))

    @property
    def criteria(self) -> FloatArray:
        """``(max_deviation_deg, mean_time_to_saturation)`` (2,), the two tuning objectives."""
        return np.array([self.max_deviation_deg, self.mean_time_to_saturation])

    @property
    def feasible(self) -> bool:
        """True if every manoeuvre stayed finite and passed the stability monitor (spec §2)."""
        return bool(np.all(self.finite) and np.all(self.stable))

    @property
    def worst_direction(self) -> int:
        """Index of the manoeuvre with the largest deviation (paper Fig 9)."""
        return int(np.argmax(self.deviation_deg))

    def plot(self, fig: Figure | None = None) -> Figure:
        """Paper Fig 6: deviation and time to saturation per direction, end-effector paths."""
        from .plots import plot_open_loop

        return plot_open_loop(self, fig=fig)

    def save(self, path: str | os.PathLike[str]) -> os.PathLike[str]:
        """Save as ``path.json`` + ``path.npz``; return the JSON path."""
        from ._io import save_dataclass

        return save_dataclass(self, path, kind="OpenLoopResult")

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> OpenLoopResult:
        """Load what :meth:`save` wrote (raises CheckpointError if missing or corrupted)."""
        from ._io import load_dataclass

        res = load_dataclass(path, {"OpenLoopResult": cls, "ManeuverSuite": ManeuverSuite},
                             kind="OpenLoopResult")
        return dataclasses.replace(
            res,
            saturation_radius=float(res.saturation_radius),
            base_output=np.asarray(res.base_output, dtype=np.float64),
        )


@dataclasses.dataclass(frozen=True)
class BatchEvaluation:
    """The criteria of P allocator settings on one manoeuvre suite (:func:`evaluate_batch`).

    Attributes
    ----------
    criteria
        ``(max deviation [deg], mean time to saturation [s])`` per setting (P, 2).
    feasible
        Stability monitor passed and all values finite, per setting (P,) (bool).
    deviation_deg
        Deviation per setting and direction (P, N) [deg].
    time_to_saturation
        Time to saturation per setting and direction (P, N) [s].
    reached
        Saturation reached, per setting and direction (P, N) (bool).
    """

    criteria: FloatArray
    feasible: np.ndarray
    deviation_deg: FloatArray
    time_to_saturation: FloatArray
    reached: np.ndarray


# ---------------------------------------------------------------------- public entry points
def evaluate_open_loop(
    robot: Robot,
    allocator_or_params: Allocator | AllocatorParams | str = "ekf",
    suite: ManeuverSuite | None = None,
    *,
    method: Method = "batched",
    backend: str | None = None,
) -> OpenLoopResult:
    """Run every manoeuvre of ``suite`` with an allocator on the kinematic model (spec §1, §3).

    Parameters
    ----------
    robot
        The robot.
    allocator_or_params
        An :class:`~overact_pin.allocators.base.Allocator` (its parameters are used; its ``ts``
        must equal ``suite.ts``), a registry name (``"ekf"``, ``"pinv"``, ...; default
        parameters), or a parameter dataclass (``EKFParams`` → the EKF allocator).
    suite
        The manoeuvres; ``None`` = ``ManeuverSuite.for_robot(robot)``.
    method
        ``"batched"`` (all directions in lock-step, the fast path) or ``"reference"`` (one
        simulation at a time, for tests).
    backend
        Backend of an allocator built here from a name or parameters (``"numba"``,
        ``"numpy"``, ``None``: numba where it imports); an allocator instance keeps its own.

    Returns
    -------
    OpenLoopResult
        Trajectories, the two criteria per direction, their aggregates and the monitor.

    Example
    -------
    >>> from overact_pin import Robot
    >>> from overact_pin.maneuvers import ManeuverSuite
    >>> res = evaluate_open_loop(Robot.planar_3r(), "pinv", ManeuverSuite(n_directions=6))
    >>> res.t.shape, res.q.shape
    ((501,), (6, 501, 3))
    """
    suite = ManeuverSuite.for_robot(robot) if suite is None else suite
    q0 = suite.check_robot(robot)
    alloc = resolve(robot, allocator_or_params, ts=suite.ts, name="allocator_or_params",
                    backend=backend)
    directions = suite.directions(robot.m)
    if method == "batched":
        runs = _planar_runs(robot, alloc, directions, suite)
        if runs is None:
            batch = alloc.batched(len(directions), params=[alloc.params] * len(directions))
            runs = _simulate_batch(robot, batch, q0, directions, suite, record=True)
    elif method == "reference":
        runs = _simulate_reference(robot, alloc, q0, directions, suite)
    else:
        raise UnknownName(f"unknown method {method!r}; valid: 'batched', 'reference'",
                          name=method, valid=["batched", "reference"])
    K = suite.n_steps_max
    ydot = np.full_like(runs.y, np.nan)
    ydot[:, 0] = 0.0
    ydot[:, 1:] = np.diff(runs.y, axis=1) / suite.ts
    return OpenLoopResult(
        directions=directions,
        t=np.arange(K + 1, dtype=np.float64) * suite.ts,
        q=runs.q,
        y=runs.y,
        ydot=ydot,
        n_steps=runs.n_steps,
        reached=runs.reached,
        deviation_deg=runs.deviation_deg,
        time_to_saturation=runs.time,
        p_eig_min=runs.p_eig_min,
        p_eig_max=runs.p_eig_max,
        finite=runs.finite,
        stable=runs.stable,
        suite=suite,
        allocator=alloc.name,
        params=alloc.params.to_dict(),
        robot=robot.name,
        saturation_radius=suite.saturation_radius(robot),
        base_output=np.asarray(robot.base_output, dtype=np.float64),
        method=method,
    )


def evaluate_batch(
    robot: Robot,
    params_list: Sequence[AllocatorParams],
    suite: ManeuverSuite,
    *,
    allocator: str = "ekf",
    backend: str | None = None,
    workers: int | None = None,
) -> BatchEvaluation:
    """Criteria of P parameter settings: P·N manoeuvres in one lock-step batch.

    The genetic tuner's evaluation: individual ``p``'s N manoeuvres are rows
    ``p·N … p·N + N − 1``; rows are dropped as their manoeuvres end. A row's numbers do not
    depend on the other rows, so any split of ``params_list`` into chunks gives the same
    result, bit for bit.

    Parameters
    ----------
    robot
        The robot.
    params_list
        P parameter dataclasses of the ``allocator``'s type.
    suite
        The manoeuvres.
    allocator
        Registry name of the allocator the parameters belong to (default ``"ekf"``).
    backend
        ``"numba"``, ``"numpy"`` or ``None`` (numba where it imports). With numba, the EKF on
        a planar arm runs as one compiled kernel per call
        (:func:`overact_pin.kernels.maneuver.evaluate_planar_batch`, rows in parallel);
        otherwise this driver runs with the allocator's compiled batch step.
    workers
        Threads of the compiled manoeuvre kernel (default: numba's current setting); ignored
        by the numpy backend.

    Returns
    -------
    BatchEvaluation
        ``criteria`` (P, 2), ``feasible`` (P,) and the per-direction values (P, N).

    Example
    -------
    >>> from overact_pin import Robot
    >>> from overact_pin.allocators import EKFParams
    >>> from overact_pin.maneuvers import ManeuverSuite
    >>> ev = evaluate_batch(Robot.planar_3r(), [EKFParams()] * 2, ManeuverSuite(n_directions=4))
    >>> ev.criteria.shape, ev.feasible.tolist()
    ((2, 2), [True, True])
    """
    params_list = list(params_list)
    if not params_list:
        raise InvalidInput("params_list is empty, expected at least one parameter setting",
                           name="params_list", value=params_list)
    q0 = suite.check_robot(robot)
    backend = resolve_backend(backend)
    proto = resolve(robot, allocator, ts=suite.ts, name="allocator", backend=backend)
    ptype = type(proto).Params
    for i, p in enumerate(params_list):
        if not isinstance(p, ptype):
            raise InvalidInput(
                f"params_list[{i}] is a {type(p).__name__}, expected {ptype.__name__} for the "
                f"{allocator!r} allocator", name="params_list", value=p,
            )
    if backend == "numba" and proto.name == "ekf":
        from .kernels.planar import planar_geometry_or_none

        geom = planar_geometry_or_none(robot)
        if geom is not None:
            from .kernels.maneuver import evaluate_planar_batch

            return evaluate_planar_batch(robot, params_list, suite,  # type: ignore[arg-type]
                                         geometry=geom, workers=workers)
    dirs = suite.directions(robot.m)
    N, P = len(dirs), len(params_list)
    rows = [p for p in params_list for _ in range(N)]
    # only the verdict of the monitor is needed: no eigenvalues at every step (EKF)
    options = ({"eigenvalues_every_step": False}
               if "eigenvalues_every_step" in proto.batch_options else {})
    batch = proto.batched(P * N, params=rows, **options)
    runs = _simulate_batch(robot, batch, q0, np.tile(dirs, (P, 1)), suite, record=False)
    dev = runs.deviation_deg.reshape(P, N)
    time = runs.time.reshape(P, N)
    ok = (runs.finite & runs.stable).reshape(P, N).all(axis=1)
    criteria = np.stack([dev.max(axis=1), time.mean(axis=1)], axis=1)
    return BatchEvaluation(criteria=criteria, feasible=ok, deviation_deg=dev,
                           time_to_saturation=time, reached=runs.reached.reshape(P, N))


def resolve_allocator(
    robot: Robot, allocator_or_params: Allocator | AllocatorParams | str, ts: float
) -> Allocator:
    """Return an :class:`Allocator` from an instance, a registry name or a parameter dataclass.

    Kept for compatibility: the rules are those of
    :func:`overact_pin.allocators.resolve_allocator` (the one resolver of every simulation
    entry point), with the suite's ``ts``.

    Raises
    ------
    InvalidInput
        An allocator instance whose robot dimensions or ``ts`` differ from the suite's.
    UnknownName
        An unknown allocator name or parameter type.
    """
    return resolve(robot, allocator_or_params, ts=ts, name="allocator_or_params")


# ---------------------------------------------------------------------- simulation core
@dataclasses.dataclass
class _Runs:
    """Per-row outcome of a set of manoeuvres (internal)."""

    n_steps: np.ndarray
    reached: np.ndarray
    deviation_deg: FloatArray
    time: FloatArray
    p_eig_min: FloatArray
    p_eig_max: FloatArray
    finite: np.ndarray
    stable: np.ndarray
    q: FloatArray  # (R, K + 1, n), or (R, 0, n) when trajectories are not recorded
    y: FloatArray  # (R, K + 1, m), or (R, 0, m)

    @classmethod
    def empty(cls, rows: int, suite: ManeuverSuite, n: int, m: int, record: bool) -> _Runs:
        K = suite.n_steps_max
        return cls(
            n_steps=np.zeros(rows, dtype=np.int64),
            reached=np.zeros(rows, dtype=bool),
            deviation_deg=np.zeros(rows),
            time=np.full(rows, suite.penalty_time),
            p_eig_min=np.full(rows, np.nan),
            p_eig_max=np.full(rows, np.nan),
            finite=np.ones(rows, dtype=bool),
            stable=np.ones(rows, dtype=bool),
            q=np.full((rows, K + 1 if record else 0, n), np.nan),
            y=np.full((rows, K + 1 if record else 0, m), np.nan),
        )


def _planar_runs(robot: Robot, alloc: Allocator, directions: FloatArray,
                 suite: ManeuverSuite) -> _Runs | None:
    """Run the compiled EKF of a planar arm: the tuning's manoeuvre kernel, with trajectories.

    ``None`` unless ``alloc`` is the EKF with the numba backend on a planar arm. The kernel
    steps as the compiled single filter does (:mod:`overact_pin.kernels.maneuver`): a replay
    of a tuned point gives the tuning's numbers bit for bit.
    """
    if alloc.name != "ekf" or getattr(alloc, "backend", "numpy") != "numba":
        return None
    from .kernels.planar import planar_geometry_or_none

    geom = planar_geometry_or_none(robot)
    if geom is None:
        return None
    from .kernels.maneuver import planar_maneuvers

    R = len(directions)
    k = planar_maneuvers(robot, [alloc.params] * R, directions,  # type: ignore[list-item]
                         suite, geometry=geom, workers=1, record=True)
    return _Runs(n_steps=k.n_steps, reached=k.reached,
                 deviation_deg=np.degrees(np.arccos(np.clip(k.min_cos, -1.0, 1.0))),
                 time=k.time, p_eig_min=k.p_eig_min, p_eig_max=k.p_eig_max, finite=k.finite,
                 stable=k.stable, q=k.q, y=k.y)


def _covariance_scale(params: Sequence[AllocatorParams]) -> FloatArray:
    """Per-row scale of the covariance growth bound (NaN: no bound; ``covariance_scale``)."""
    return np.array([p.covariance_scale() for p in params], dtype=np.float64)


def _verdict(health: Health, scale: FloatArray) -> BoolArray | None:
    """Return the stability verdict of one step (spec §2) at this module's limits.

    :meth:`Health.verdict` with λ_max ≤ ``P_GROWTH_LIMIT × scale``, condition ≤ ``P_COND_LIMIT``.
    """
    return health.verdict(P_GROWTH_LIMIT * scale, P_COND_LIMIT)


def _simulate_batch(
    robot: Robot,
    batch: BatchAllocator,
    q0: FloatArray,
    directions: FloatArray,
    suite: ManeuverSuite,
    *,
    record: bool,
) -> _Runs:
    """Lock-step simulation of ``len(directions)`` manoeuvres from ``q0`` (the hot loop).

    Without ``record`` only the monitor's verdict is needed: the batch's
    :meth:`~overact_pin.allocators.base.BatchAllocator.health` is asked with the bound, so a
    batch that can certify rows (the EKF) computes eigenvalues of P only for the others (same
    verdict), and ``p_eig_min``/``p_eig_max`` stay NaN.
    """
    R, n, m = len(directions), robot.n, robot.m
    K, ts = suite.n_steps_max, suite.ts
    radius = suite.saturation_radius(robot)
    base = np.asarray(robot.base_output, dtype=np.float64)
    out = _Runs.empty(R, suite, n, m, record)
    cmd_all = suite.speed * directions  # (R, m) [m/s]
    Q = np.repeat(q0[None, :], R, axis=0)
    batch.reset(Q)
    scale = _covariance_scale(batch.params)
    kin = robot.kinematics_batch(Q)
    Y = kin[0]
    if record:
        out.q[:, 0] = Q
        out.y[:, 0] = Y
    min_cos = np.ones(R)
    p_lo = np.full(R, np.inf)
    p_hi = np.full(R, -np.inf)
    have_monitor = False
    idx = np.arange(R)
    dirs, cmd = directions, cmd_all
    # already saturated at t = 0
    sat0 = np.linalg.norm(Y - base, axis=1) >= radius
    if sat0.any():
        out.reached[sat0], out.time[sat0] = True, 0.0
        keep = ~sat0
        batch.keep(keep)
        idx, Q, Y, dirs, cmd = idx[keep], Q[keep], Y[keep], dirs[keep], cmd[keep]
        scale = scale[keep]
        kin = tuple(a[keep] for a in kin)
    for k in range(K):
        if idx.size == 0:
            break
        with np.errstate(all="ignore"):
            Qn = Q + ts * batch.step(Q, cmd, kin)
        health = (batch.health() if record
                  else batch.health(bound=P_GROWTH_LIMIT * scale, cond_limit=P_COND_LIMIT))
        mon_ok = _verdict(health, scale)
        lo, hi = health.p_eig_min, health.p_eig_max
        if health.certified is not None:  # screened: eigenvalues not recorded
            lo = hi = None
        if lo is not None and hi is not None:
            have_monitor = True
            p_lo[idx] = np.fmin(p_lo[idx], lo)
            p_hi[idx] = np.fmax(p_hi[idx], hi)
        finite = np.isfinite(Qn).all(axis=1)
        ok = finite if mon_ok is None else finite & mon_ok
        if not ok.all():
            out.finite[idx[~finite]] = False
            if mon_ok is not None:
                out.stable[idx[~mon_ok]] = False
            batch.keep(ok)
            idx, Q, Qn, Y, dirs, cmd = idx[ok], Q[ok], Qn[ok], Y[ok], dirs[ok], cmd[ok]
            scale = scale[ok]
            if idx.size == 0:
                break
        kin = robot.kinematics_batch(Qn)
        Yn = kin[0]
        dY = Yn - Y
        norm = np.sqrt(np.einsum("ij,ij->i", dY, dY))
        moving = norm > MOTION_THRESHOLD
        if moving.any():
            cos = np.einsum("ij,ij->i", dY[moving], dirs[moving]) / norm[moving]
            rows = idx[moving]
            min_cos[rows] = np.minimum(min_cos[rows], cos)
        out.n_steps[idx] = k + 1
        if record:
            out.q[idx, k + 1] = Qn
            out.y[idx, k + 1] = Yn
        sat = np.linalg.norm(Yn - base, axis=1) >= radius
        Q, Y = Qn, Yn
        if sat.any():
            out.reached[idx[sat]] = True
            out.time[idx[sat]] = (k + 1) * ts
            keep = ~sat
            batch.keep(keep)
            idx, Q, Y, dirs, cmd = idx[keep], Q[keep], Y[keep], dirs[keep], cmd[keep]
            scale = scale[keep]
            kin = tuple(a[keep] for a in kin)
    out.deviation_deg = np.degrees(np.arccos(np.clip(min_cos, -1.0, 1.0)))
    if have_monitor:  # rows that never stepped (saturated at t = 0) have no record: NaN
        out.p_eig_min = np.where(np.isinf(p_lo), np.nan, p_lo)
        out.p_eig_max = np.where(np.isinf(p_hi), np.nan, p_hi)
    return out


def _simulate_reference(
    robot: Robot,
    alloc: Allocator,
    q0: FloatArray,
    directions: FloatArray,
    suite: ManeuverSuite,
) -> _Runs:
    """One manoeuvre at a time with the single allocator and Pinocchio (the test reference)."""
    R, n, m = len(directions), robot.n, robot.m
    K, ts = suite.n_steps_max, suite.ts
    radius = suite.saturation_radius(robot)
    base = np.asarray(robot.base_output, dtype=np.float64)
    out = _Runs.empty(R, suite, n, m, record=True)
    have_monitor = False
    scale = _covariance_scale([alloc.params])
    for i, d in enumerate(directions):
        alloc.reset(q0)
        q = q0.copy()
        y = robot.output(q).copy()
        out.q[i, 0], out.y[i, 0] = q, y
        if np.linalg.norm(y - base) >= radius:
            out.reached[i], out.time[i] = True, 0.0
            continue
        cmd = suite.speed * d
        min_cos, p_lo, p_hi = 1.0, np.inf, -np.inf
        for k in range(K):
            try:
                with np.errstate(all="ignore"):
                    qn = q + ts * alloc.step(q, cmd)
            except SolverError:  # the single filter raises where the batch returns NaN
                qn = np.full(n, np.nan)
            health = alloc.health()
            mon_ok = _verdict(health, scale)
            lo, hi = health.p_eig_min, health.p_eig_max
            if lo is not None and hi is not None:
                have_monitor = True
                p_lo, p_hi = np.fmin(p_lo, float(lo[0])), np.fmax(p_hi, float(hi[0]))
            finite = bool(np.all(np.isfinite(qn)))
            if not finite or (mon_ok is not None and not bool(mon_ok[0])):
                out.finite[i] = finite
                out.stable[i] = mon_ok is None or bool(mon_ok[0])
                break
            yn = robot.output(qn).copy()
            dy = yn - y
            norm = float(np.sqrt(dy @ dy))
            if norm > MOTION_THRESHOLD:
                min_cos = min(min_cos, float(dy @ d) / norm)
            out.n_steps[i] = k + 1
            out.q[i, k + 1], out.y[i, k + 1] = qn, yn
            q, y = qn, yn
            if np.linalg.norm(y - base) >= radius:
                out.reached[i], out.time[i] = True, (k + 1) * ts
                break
        out.deviation_deg[i] = np.degrees(np.arccos(np.clip(min_cos, -1.0, 1.0)))
        out.p_eig_min[i], out.p_eig_max[i] = p_lo, p_hi
    if not have_monitor:
        out.p_eig_min[:] = np.nan
        out.p_eig_max[:] = np.nan
    return out


__all__ = [
    "MOTION_THRESHOLD",
    "P_COND_LIMIT",
    "P_GROWTH_LIMIT",
    "BatchEvaluation",
    "OpenLoopResult",
    "evaluate_batch",
    "evaluate_open_loop",
    "resolve_allocator",
]
