"""Fitting (t1, t2, c) per direction to an open-loop evaluation: :func:`identify`.

Each manoeuvre's measured rates are projected on its direction and the cross-track axis, the
fit window is applied (:mod:`.window`), and (G, t2, c) are fitted jointly by
:func:`scipy.optimize.least_squares` to the closed-form interval averages of :mod:`.model`
(analytic Jacobian) from a first-order-recursion initial guess; the method is derived in
:mod:`overact_pin.identification`.

Example
-------
>>> from overact_pin.identification import identify
>>> identify(evaluate_open_loop(robot, allocator, suite)).summary()  # doctest: +SKIP
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from .._io import to_jsonable
from .._validation import FloatArray, as_array, positive
from ..exceptions import InvalidInput, SolverError
from .model import _averaged, _averaged_jac
from .result import Identification
from .window import DEFAULT_WINDOW, validate_window, window_mask

__all__ = ["MIN_FIT_SAMPLES", "REQUIRED_FIELDS", "identify"]

#: Fewest samples a fit window may hold (three parameters, two channels).
MIN_FIT_SAMPLES = 5

#: Bounds of the fit: t2·Ts (a time constant from 1e4 samples down to 1/50 of a sample, beyond
#: which the response is indistinguishable from an instantaneous step) and |c| (< 1 for
#: stability, spec §5).
_T2TS_BOUNDS = (1e-4, 50.0)
_C_BOUND = 0.995

#: Attributes `identify` reads from an open-loop result (duck typing).
REQUIRED_FIELDS = ("directions", "t", "y", "n_steps", "deviation_deg", "suite")



def identify(open_loop_result: Any, window: float | tuple[float, float] = DEFAULT_WINDOW
             ) -> Identification:
    """Identify (t1, t2, c) per direction from an open-loop evaluation (paper §4, spec §5).

    Parameters
    ----------
    open_loop_result
        Any object with ``directions`` (N, m) unit vectors, ``t`` (K+1,) [s], ``y`` (N, K+1, m)
        [m] (NaN beyond each manoeuvre's end), ``n_steps`` (N,), ``deviation_deg`` (N,) and
        ``suite`` with ``speed`` V [m/s] and ``ts`` [s] (an
        :class:`~overact_pin.open_loop.OpenLoopResult`). Optional: ``allocator`` (name) and
        ``params``. The rates are derived from ``y``: Δy_k/(t_{k+1} − t_k), the interval
        averages of ẏ over [t_k, t_{k+1}] (``OpenLoopResult.ydot[:, k + 1]``).
    window
        Fit window (module docstring): a fraction ρ in (0, 1] of the running peak along-track
        speed (default 0.9), or a span (t_start, t_end) [s].

    Returns
    -------
    Identification

    Raises
    ------
    InvalidInput
        Missing attributes, inconsistent shapes, a bad window, or a manoeuvre with fewer than
        ``MIN_FIT_SAMPLES`` steps in its window.
    SolverError
        The least-squares solver failed.

    Example
    -------
    See the module docstring for a synthetic example; on the planar arm::

        from overact_pin import Robot
        from overact_pin.allocators import make_allocator
        from overact_pin.maneuvers import ManeuverSuite
        from overact_pin.open_loop import evaluate_open_loop

        robot = Robot.planar_3r()
        res = evaluate_open_loop(robot, make_allocator("ekf", robot), ManeuverSuite())
        print(identify(res).summary())
    """
    window = validate_window(window)
    data = _read_result(open_loop_result)
    d, t, y, n_steps = data["directions"], data["t"], data["y"], data["n_steps"]
    speed, ts = data["speed"], data["ts"]
    n_dir, m = d.shape
    fits = []
    worst = data["worst"]
    worst_series: tuple[FloatArray, FloatArray, FloatArray] | None = None
    for i in range(n_dir):
        k_valid = int(n_steps[i])
        yi = y[i, : k_valid + 1]
        ti = t[: k_valid + 1]
        bad = ~np.all(np.isfinite(yi), axis=1)
        if bad.any():  # a non-finite position ends the usable part
            k_valid = int(np.argmax(bad)) - 1
            yi, ti = yi[: k_valid + 1], ti[: k_valid + 1]
        if k_valid < 1:
            raise InvalidInput(
                f"manoeuvre {i} (direction {np.round(d[i], 4).tolist()}) has {max(k_valid, 0)} "
                f"valid steps, expected at least {MIN_FIT_SAMPLES}",
                name="n_steps", value=int(n_steps[i]),
            )
        rates = np.diff(yi, axis=0) / np.diff(ti)[:, None]  # (K, m) interval averages
        tk = ti[:-1] - t[0]  # start of each interval, from the step at t[0]
        along = rates @ d[i]
        basis = _cross_basis(d[i])  # (m, m-1)
        cross_all = rates @ basis  # (K, m-1)
        sel = window_mask(window, along, tk, ts=ts)
        n_fit = int(sel.sum())
        if n_fit < MIN_FIT_SAMPLES:
            raise InvalidInput(
                f"manoeuvre {i} (direction {np.round(d[i], 4).tolist()}) has {n_fit} steps in "
                f"the fit window {window!r} ({k_valid} valid steps), expected at least "
                f"{MIN_FIT_SAMPLES}",
                name="window", value=window,
            )
        if not np.max(along[sel]) > 1e-9 * speed:
            raise InvalidInput(
                f"manoeuvre {i} (direction {np.round(d[i], 4).tolist()}) does not move along "
                f"its direction (peak along-track rate {np.max(along[sel]):.3g} m/s): a stuck "
                "manoeuvre cannot be identified",
                name="open_loop_result", value=i,
            )
        cross, ortho = _principal_cross(cross_all, sel)
        g, t2, c, rms, rel = _fit_one(along[sel], cross[sel] if cross is not None else None,
                                      ortho[sel] if ortho is not None else None,
                                      tk[sel], speed, ts)
        if m > 2 and c < 0 and cross is not None:  # the principal axis' sign is free: c >= 0
            c, cross = -c, -cross
        fits.append((g * t2, t2, c, rms, rel, n_fit, float(tk[sel][-1] + ts)))
        if i == worst:
            worst_series = (tk, along, cross if cross is not None else np.zeros_like(along))
    t1s, t2s, cs, rmss, rels, nfits, ends = (np.array(v) for v in zip(*fits, strict=True))
    if worst_series is None:  # pragma: no cover - worst is an index of the loop above
        raise InvalidInput(f"worst direction {worst} is out of range", name="deviation_deg")
    return Identification(
        directions=d, t1=t1s, t2=t2s, c=cs, residual=rmss, residual_rel=rels,
        n_fit=nfits.astype(np.int64), window_end=ends, window=window,
        deviation_deg=data["deviation_deg"], speed=speed, ts=ts,
        t1_nominal=float(np.mean(t1s)), t2_nominal=float(np.mean(t2s)),
        t1_bounds=(float(t1s.min()), float(t1s.max())),
        t2_bounds=(float(t2s.min()), float(t2s.max())),
        c_max=float(abs(cs[worst])), worst_direction=worst,
        worst_t=worst_series[0], worst_along=worst_series[1], worst_cross=worst_series[2],
        allocator=data["allocator"], allocator_params=data["allocator_params"],
    )


def _read_result(res: Any) -> dict[str, Any]:
    """Pull and check the fields `identify` needs from a duck-typed open-loop result."""
    missing = [f for f in REQUIRED_FIELDS if not hasattr(res, f)]
    suite = getattr(res, "suite", None)
    missing += [f"suite.{f}" for f in ("speed", "ts") if suite is not None
                and not hasattr(suite, f)]
    if missing:
        raise InvalidInput(
            f"open_loop_result ({type(res).__name__}) has no attribute(s) {', '.join(missing)}; "
            f"expected an OpenLoopResult with {', '.join(REQUIRED_FIELDS)} (suite.speed, "
            "suite.ts)", name="open_loop_result", value=missing,
        )
    d = as_array(res.directions, "directions", (None, None))
    n_dir, m = d.shape
    if n_dir < 1 or m < 1:
        raise InvalidInput(f"directions has shape {d.shape}, expected (N >= 1, m >= 1)",
                           name="directions", value=d.shape)
    norms = np.linalg.norm(d, axis=1)
    if not np.allclose(norms, 1.0, atol=1e-9):
        i = int(np.argmax(np.abs(norms - 1.0)))
        raise InvalidInput(f"directions[{i}] has norm {norms[i]!r}, expected unit vectors",
                           name="directions", value=d[i])
    t = as_array(res.t, "t", (None,))
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise InvalidInput(f"t has {t.size} samples, expected at least 2 increasing times [s]",
                           name="t", value=t)
    y = as_array(res.y, "y", (n_dir, t.size, m), finite=False)
    n_steps = np.asarray(res.n_steps)
    if n_steps.shape != (n_dir,) or not np.all(np.isfinite(n_steps)):
        raise InvalidInput(f"n_steps has shape {n_steps.shape}, expected ({n_dir},) finite",
                           name="n_steps", value=n_steps)
    n_steps = np.clip(n_steps.astype(np.int64), 0, t.size - 1)
    if not np.any(n_steps > 0):
        raise InvalidInput("the open-loop result has zero valid steps in every manoeuvre "
                           "(n_steps are all 0), nothing to identify",
                           name="n_steps", value=n_steps)
    dev = as_array(res.deviation_deg, "deviation_deg", (n_dir,), finite=False)
    if not np.any(np.isfinite(dev)):
        raise InvalidInput("deviation_deg has no finite value, cannot pick the worst manoeuvre",
                           name="deviation_deg", value=dev)
    speed = positive(res.suite.speed, "suite.speed")
    ts = positive(res.suite.ts, "suite.ts")
    if not np.allclose(np.diff(t), ts, rtol=1e-6, atol=1e-12):
        raise InvalidInput(f"t is not sampled every suite.ts = {ts} s (steps "
                           f"{np.diff(t)[:3].tolist()}...)", name="t", value=t)
    alloc = getattr(res, "allocator", "")
    params: Any = getattr(res, "params", None)
    if params is None:
        params = getattr(res, "allocator_params", None)
    if hasattr(params, "to_dict"):
        params = params.to_dict()
    return {
        "directions": d, "t": t, "y": y, "n_steps": n_steps, "deviation_deg": dev,
        "speed": speed, "ts": ts, "worst": int(np.nanargmax(dev)),
        "allocator": alloc if isinstance(alloc, str) else getattr(alloc, "name", str(alloc)),
        "allocator_params": to_jsonable(params) if isinstance(params, dict) else {},
    }


def _cross_basis(d: FloatArray) -> FloatArray:
    """Orthonormal basis (m, m−1) of the complement of d; for m = 2 the +90° rotation of d."""
    m = d.size
    if m == 1:
        return np.zeros((1, 0))
    if m == 2:
        return np.array([[-d[1]], [d[0]]])
    u, _, _ = np.linalg.svd(d[:, None], full_matrices=True)
    return u[:, 1:]


def _principal_cross(cross_all: FloatArray, sel: np.ndarray
                     ) -> tuple[FloatArray | None, FloatArray | None]:
    """Cross-track rate on one axis (K,) and the rest (K, m−2) (m ≥ 3: principal axis)."""
    k = cross_all.shape[1]
    if k == 0:
        return None, None
    if k == 1:
        return cross_all[:, 0], None
    _, _, vt = np.linalg.svd(cross_all[sel], full_matrices=True)
    axis, rest = vt[0], vt[1:]
    return cross_all @ axis, cross_all @ rest.T


def _initial_guess(along: FloatArray, tk: FloatArray, speed: float, ts: float
                   ) -> tuple[float, float]:
    """(G, t2) from the first-order recursion z_{k+1} = a z_k + b on the along-track samples."""
    lo, hi = _T2TS_BOUNDS
    contiguous = np.allclose(np.diff(tk), ts, rtol=1e-6)
    if contiguous and along.size >= 3:
        A = np.stack([along[:-1], np.ones(along.size - 1)], axis=1)
        (a, b), *_ = np.linalg.lstsq(A, along[1:], rcond=None)
        if math.exp(-hi) < a < math.exp(-lo) and b > 0:
            return float(b / (1.0 - a) / speed), float(-math.log(a) / ts)
    g = max(float(np.max(along)) / speed, 1e-6)
    t2 = min(max(3.0 / max(tk[-1] + ts, ts), lo / ts), hi / ts)
    return g, t2


def _fit_one(along: FloatArray, cross: FloatArray | None, ortho: FloatArray | None,
             tk: FloatArray, speed: float, ts: float
             ) -> tuple[float, float, float, float, float]:
    """Least-squares (G, t2, c) on one manoeuvre; returns G, t2, c, RMS [m/s], relative RMS."""
    g0, t20 = _initial_guess(along, tk, speed, ts)
    lo, hi = _T2TS_BOUNDS
    t20 = min(max(t20, lo / ts * 1.0001), hi / ts * 0.9999)
    fit_c = cross is not None

    if cross is not None:
        xc: FloatArray = cross
        # linearisation about c = 0 for the start: cross ≈ c · ∂cross/∂c|_{c=0}
        dc = _averaged_jac(g0, t20, 0.0, speed, ts, tk)[1, :, 2]
        den = float(dc @ dc)
        c0 = float(np.clip(xc @ dc / den, -0.9, 0.9)) if den > 0 else 0.0

        def fun(p: FloatArray) -> FloatArray:
            a, x = _averaged(p[0], p[1], p[2], speed, ts, tk)
            return np.concatenate([a - along, x - xc])

        def jac(p: FloatArray) -> FloatArray:
            return _averaged_jac(p[0], p[1], p[2], speed, ts, tk).reshape(2 * tk.size, 3)

        x0 = np.array([g0, t20, c0])
        bounds = ([1e-9, lo / ts, -_C_BOUND], [np.inf, hi / ts, _C_BOUND])
    else:
        def fun(p: FloatArray) -> FloatArray:
            return _averaged(p[0], p[1], 0.0, speed, ts, tk)[0] - along

        def jac(p: FloatArray) -> FloatArray:
            return _averaged_jac(p[0], p[1], 0.0, speed, ts, tk)[0, :, :2]

        x0 = np.array([g0, t20])
        bounds = ([1e-9, lo / ts], [np.inf, hi / ts])
    try:
        sol = least_squares(fun, x0, jac=jac, bounds=bounds, method="trf", x_scale="jac",
                            ftol=1e-14, xtol=1e-14, gtol=1e-14, max_nfev=2000)
    except (ValueError, np.linalg.LinAlgError) as e:
        raise SolverError(f"least-squares identification failed: {e}") from e
    if not np.all(np.isfinite(sol.x)):
        raise SolverError(f"least-squares identification diverged: {sol.message}")
    g, t2 = float(sol.x[0]), float(sol.x[1])
    c = float(sol.x[2]) if fit_c else 0.0
    r2 = float(sol.fun @ sol.fun)
    meas2 = float(along @ along)
    if cross is not None:
        meas2 += float(cross @ cross)
    if ortho is not None and ortho.size:
        r2 += float(np.sum(ortho * ortho))  # the model predicts 0 there
        meas2 += float(np.sum(ortho * ortho))
    n = tk.size
    rms = math.sqrt(r2 / n)
    rel = rms / math.sqrt(meas2 / n) if meas2 > 0 else math.inf
    return g, t2, c, rms, rel
