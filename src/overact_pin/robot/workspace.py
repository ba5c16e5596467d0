"""Start configurations, reach estimates and the output envelope of a robot.

The manoeuvre suite needs to know where a manoeuvre from ``q0`` along a direction ``d`` meets
the edge of what the output can reach (its *envelope*; :mod:`overact_pin.open_loop.saturation`):

- :func:`envelope_is_ball` tells the robots whose envelope is, by construction, the ball of
  radius :func:`workspace_radius` about :attr:`~overact_pin.robot.Robot.base_output` (a planar
  chain of revolute joints that each turn a full turn: the paper's arm);
- :func:`envelope_distances` estimates, for any robot, the largest ``s`` with ``y(q0) + s d``
  reachable within the joint limits, by a multi-start constrained optimisation over q.

Example
-------
>>> from overact_pin.robot import Robot, workspace_radius
>>> round(workspace_radius(Robot.planar_3r()), 6)
1.2
"""

from __future__ import annotations

import math
import warnings
import weakref

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array
from ..exceptions import InvalidInput
from .model import Robot

#: Multi-start of :func:`envelope_distances`: configurations sampled within the joint limits
#: (±π where unbounded), and the number of them (besides q0) that start a local optimisation.
ENVELOPE_SAMPLES = 512
ENVELOPE_STARTS = 11

#: A local optimum of :func:`envelope_distances` counts only if its point ``y(q)`` lies on the
#: ray to within this fraction of :attr:`Robot.reach` (output units), with q within the limits.
ENVELOPE_FEASIBILITY = 1e-9

#: A local optimum off the ray by at most this fraction of the reach is polished onto it
#: (:func:`_polish`, at most ``POLISH_STEPS`` Gauss–Newton steps) before it is judged.
POLISH_WITHIN = 1e-4
POLISH_STEPS = 20


#: :func:`default_q0` keeps every joint with finite limits at least this fraction of its range
#: away from both limits (a start next to a limit ends the manoeuvres towards it at once).
Q0_LIMIT_MARGIN = 0.1


def default_q0(robot: Robot, *, samples: int = 2000, rng: int = 0) -> FloatArray:
    """Choose a start configuration for a robot without a paper q0.

    Among ``samples`` configurations drawn uniformly within the joint limits (±π where
    unbounded) and at least :data:`Q0_LIMIT_MARGIN` of each limited joint's range away from its
    limits (all of them if none is), the one whose output is closest to half the reach from the
    base with the largest manipulability, so that the manoeuvres in every direction have room
    before saturation. Deterministic for ``rng``.
    """
    gen = np.random.default_rng(rng)
    limits = robot.q_limits
    lim = np.clip(limits, -np.pi, np.pi)
    Q = gen.uniform(lim[:, 0], lim[:, 1], size=(samples, robot.n))
    Y, J, _ = robot.kinematics_batch(Q)
    dist = np.linalg.norm(Y - robot.base_output, axis=1) / robot.reach
    manip = np.sqrt(np.maximum(np.linalg.det(J @ np.swapaxes(J, 1, 2)), 0.0))
    score = manip / (manip.max() + 1e-300) - 4.0 * np.abs(dist - 0.5)
    bounded = np.isfinite(limits).all(axis=1)
    if bounded.any():
        lo, hi = limits[bounded, 0], limits[bounded, 1]
        room = np.minimum(Q[:, bounded] - lo, hi - Q[:, bounded]) / (hi - lo)
        clear = room.min(axis=1) >= Q0_LIMIT_MARGIN
        if clear.any():
            score = np.where(clear, score, -np.inf)
    return Q[int(np.argmax(score))]


def _bounds(robot: Robot) -> list[tuple[float | None, float | None]]:
    """Return the joint limits as scipy bounds (``None`` where unbounded)."""
    return [(float(lo) if np.isfinite(lo) else None, float(hi) if np.isfinite(hi) else None)
            for lo, hi in robot.q_limits]


def workspace_radius(robot: Robot, *, starts: int = 64, rng: int = 0) -> float:
    """Estimate the largest distance [m] the output can reach from :attr:`Robot.base_output`.

    :attr:`Robot.reach` sums the chain's link lengths: an upper bound that a chain with lateral
    offsets (the Panda's) never attains. This maximises ``|y(q) − y_base|`` over q within the
    joint limits (L-BFGS-B, from the ``max(4, starts // 8)`` farthest of ``starts``
    configurations drawn within the limits, ±π where unbounded) and returns the best value; a
    chain that stretches collinear (the planar arm) gets its chain length exactly.
    Deterministic for ``rng``; computed once per robot object and settings, then kept.

    Example
    -------
    >>> from overact_pin.robot import Robot
    >>> round(workspace_radius(Robot.planar_3r()), 6)
    1.2
    """
    key = (int(starts), int(rng))
    per_robot = _RADII.setdefault(robot, {})
    if key not in per_robot:
        per_robot[key] = _radius(robot, starts=starts, rng=rng)
    return per_robot[key]


#: robot -> {(starts, rng): workspace radius}
_RADII: weakref.WeakKeyDictionary[Robot, dict[tuple[int, int], float]] = (
    weakref.WeakKeyDictionary())


def _radius(robot: Robot, *, starts: int, rng: int) -> float:
    from scipy.optimize import minimize

    gen = np.random.default_rng(rng)
    base = robot.base_output
    box = np.clip(robot.q_limits, -np.pi, np.pi)
    Q = gen.uniform(box[:, 0], box[:, 1], size=(starts, robot.n))
    Y, _ = robot.jacobian_batch(Q)
    order = np.argsort(-np.linalg.norm(Y - base, axis=1))[: max(4, starts // 8)]
    bounds = _bounds(robot)

    def cost(q: FloatArray) -> tuple[float, FloatArray]:
        y, J, _ = robot.kinematics(q)
        d = y - base
        return -float(d @ d), -2.0 * (J.T @ d)

    best = 0.0
    for q in Q[order]:
        res = minimize(cost, q, jac=True, method="L-BFGS-B", bounds=bounds)
        best = max(best, float(np.sqrt(-res.fun)))
    # a chain that can stretch collinear (the planar arm) reaches its length: return it exactly
    return robot.reach if best >= robot.reach * (1.0 - 1e-9) else best


def envelope_is_ball(robot: Robot) -> bool:
    """Tell whether the output's envelope is the ball of :func:`workspace_radius` about the base.

    True for a planar arm: revolute joints about parallel z axes, every placement in the
    plane, output ``"xy"``, and every joint free to turn at least a full turn (continuous, or
    position limits at least 2π apart). Its reachable set is then an annulus about the first
    joint whose outer circle has the chain's length as radius (stretch the chain, turn joint 1),
    so the edge along any direction is where ``|y − base_output|`` reaches that radius. Any
    other robot is not declared a ball (its envelope is estimated by
    :func:`envelope_distances`).

    Example
    -------
    >>> envelope_is_ball(Robot.planar_3r()), envelope_is_ball(Robot.cmg_pyramid())
    (True, False)
    """
    model = robot.model
    if getattr(robot, "rows", None) != (0, 1) or model.nq != robot.n:
        return False
    if any(model.joints[i].shortname() != "JointModelRZ" for i in range(1, model.njoints)):
        return False
    placements = [model.jointPlacements[i] for i in range(1, model.njoints)]
    placements.append(model.frames[robot.frame_id].placement)
    if any(abs(float(np.asarray(p.rotation)[2, 2]) - 1.0) > 1e-15 for p in placements):
        return False
    lim = robot.q_limits
    return bool(np.all(lim[:, 1] - lim[:, 0] >= 2.0 * math.pi))


#: (robot, q0 bytes, directions bytes, starts, samples, rng) -> envelope distances, per robot
_ENVELOPES: weakref.WeakKeyDictionary[Robot, dict[tuple[bytes, bytes, int, int, int],
                                                  FloatArray]] = weakref.WeakKeyDictionary()


def envelope_distances(robot: Robot, q0: ArrayLike, directions: ArrayLike, *,
                       starts: int = ENVELOPE_STARTS, samples: int = ENVELOPE_SAMPLES,
                       rng: int = 0) -> FloatArray:
    """Estimate the distance [output units] from ``y(q0)`` to the envelope along each direction.

    For each unit direction ``d`` the largest ``s ≥ 0`` such that ``y(q) = y(q0) + s d`` for
    some q within the joint limits, found by SLSQP on the variables ``(q, s)``: maximise ``s``
    subject to the m equality constraints ``y(q) − y(q0) − s d = 0`` (Jacobian ``[J(q), −d]``
    from :meth:`Robot.kinematics`) and the joint limits as bounds. Starts: ``(q0, 0)`` and the
    ``starts`` configurations of ``samples`` drawn within the limits (±π where unbounded) that
    lie farthest along the ray (largest ``(y − y0)·d − |perpendicular offset|``). A local
    optimum counts only if it lies on the ray to within ``ENVELOPE_FEASIBILITY × reach`` with q
    within the limits, so every value returned is attained: the estimate is a lower bound of
    the envelope distance, exact where one of the starts reaches the global maximum (the CMG
    pyramid's closed-form envelope along ±x, ±y, ±z is matched to ~1e-12, see the tests).

    Computed once per robot object, q0, directions and settings, then kept (a fresh copy is
    returned). Deterministic for ``rng``.

    Parameters
    ----------
    robot
        The robot.
    q0
        Start configuration (n,) [rad or m].
    directions
        Unit directions (N, m).
    starts, samples, rng
        The multi-start (see above).

    Returns
    -------
    numpy.ndarray
        ``(N,)`` distances ≥ 0.

    Example
    -------
    >>> import numpy as np
    >>> s = envelope_distances(Robot.cmg_pyramid(), np.zeros(4), [[0.0, 0.0, 1.0]])
    >>> round(float(s[0]), 6)     # 4 h0 sin β
    3.26576
    """
    q = as_array(q0, "q0", (robot.n,))
    D = as_array(directions, "directions", (None, robot.m))
    norms = np.linalg.norm(D, axis=1)
    if D.shape[0] == 0 or not np.allclose(norms, 1.0, rtol=0, atol=1e-9):
        raise InvalidInput(f"directions must be unit vectors (N >= 1, m = {robot.m}); norms "
                           f"{norms.tolist()}", name="directions", value=D)
    key = (q.tobytes(), D.tobytes(), int(starts), int(samples), int(rng))
    per_robot = _ENVELOPES.setdefault(robot, {})
    if key not in per_robot:
        per_robot[key] = _estimate(robot, q, D, starts=starts, samples=samples, rng=rng)
    return per_robot[key].copy()


def _estimate(robot: Robot, q0: FloatArray, D: FloatArray, *, starts: int, samples: int,
              rng: int) -> FloatArray:
    from scipy.optimize import minimize

    n = robot.n
    lim = robot.q_limits
    box = np.clip(lim, -np.pi, np.pi)
    Q = np.random.default_rng(rng).uniform(box[:, 0], box[:, 1], size=(samples, n))
    Y = robot.output_batch(Q)
    y0 = np.array(robot.output(q0), dtype=np.float64)
    bounds = [*_bounds(robot), (0.0, None)]
    tol = ENVELOPE_FEASIBILITY * robot.reach
    grad = np.zeros(n + 1)
    grad[-1] = -1.0
    memo: dict[bytes, tuple[FloatArray, FloatArray]] = {}

    def kin(x: FloatArray) -> tuple[FloatArray, FloatArray]:
        key = x.tobytes()
        if key not in memo:
            memo.clear()
            y, J, _ = robot.kinematics(x[:n])
            memo[key] = (np.array(y), np.array(J))
        return memo[key]

    out = np.zeros(len(D))
    for i, d in enumerate(D):
        rel = Y - y0
        along = rel @ d
        perp = np.linalg.norm(rel - along[:, None] * d, axis=1)
        order = np.argsort(-(along - perp), kind="stable")[:starts]
        x0s = [np.r_[q0, 0.0], *(np.r_[Q[j], max(float(along[j]), 0.0)] for j in order)]
        cons = {"type": "eq", "fun": lambda x, d=d: kin(x)[0] - y0 - x[-1] * d,
                "jac": lambda x, d=d: np.hstack([kin(x)[1], -d[:, None]])}
        best = 0.0
        for x0 in x0s:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # SLSQP's own warnings: the result is checked
                res = minimize(lambda x: -x[-1], x0, jac=lambda x: grad, bounds=bounds,
                               constraints=[cons], method="SLSQP",
                               options={"maxiter": 200, "ftol": 1e-12})
            x = np.asarray(res.x, dtype=np.float64)
            qx, s = np.clip(x[:n], lim[:, 0], lim[:, 1]), float(x[-1])
            if not (np.all(np.isfinite(x)) and s > best):
                continue
            err = float(np.max(np.abs(np.asarray(robot.output(qx)) - y0 - s * d)))
            if err <= tol or (err <= POLISH_WITHIN * robot.reach
                              and _polish(robot, qx, y0 + s * d, lim, tol)):
                best = s
        out[i] = best
    return out


def _polish(robot: Robot, q: FloatArray, target: FloatArray, lim: FloatArray,
            tol: float) -> bool:
    """Whether Gauss–Newton on y(q) = target, within the limits, reaches ``tol`` from ``q``.

    SLSQP can stop at its iteration limit a few micrometres off the ray (the Baxter's arm along
    one of 12 directions: 2e-6 m, and the estimate was 0); the joints at a limit stay there and
    the others solve the least-squares step (:data:`POLISH_STEPS` at most). A True answer
    certifies the point as attained, like an optimum that met ``tol`` itself.
    """
    q = q.copy()
    free = (q > lim[:, 0]) & (q < lim[:, 1])
    for _ in range(POLISH_STEPS):
        y, J, _ = robot.kinematics(q)
        r = target - np.asarray(y)
        if float(np.max(np.abs(r))) <= tol:
            return True
        if not free.any():
            return False
        q[free] += np.linalg.lstsq(J[:, free], r, rcond=None)[0]
        q = np.clip(q, lim[:, 0], lim[:, 1])
    y = np.asarray(robot.output(q))
    return bool(np.max(np.abs(target - y)) <= tol)


__all__ = ["ENVELOPE_FEASIBILITY", "ENVELOPE_SAMPLES", "ENVELOPE_STARTS", "Q0_LIMIT_MARGIN",
           "default_q0",
           "envelope_distances", "envelope_is_ball", "workspace_radius"]
