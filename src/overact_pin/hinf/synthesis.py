"""The structured H∞ synthesis of the PI / PID: the paper's problem on the general tuner.

:func:`synthesize_pi` states the problem of :mod:`overact_pin.hinf` (soft ||S/S_des||, hard
||T_c|| < 1/c_max on the (t1, t2) box) with the blocks and requirements of
:mod:`overact_pin.structured` and solves it with :func:`~overact_pin.structured.tune_structured`
(peak-singular-vector subgradients, BFGS, certification with exact norms). What stays specific
to the PI is cheap: the start points (a batch of random log-gains and the small-gain ray of
:mod:`~.reference`, screened at once with the polynomial evaluation of :mod:`~.frequency`) and
the exact check of the result on the validation grid (:func:`~.design._design_from`, slycot).

The dedicated Nelder–Mead implementation it replaces is kept as
:func:`~.reference.synthesize_pi_reference`. Both reach the same optimum: gamma within ~1e-7
relative; the gains only to ~1e-4 relative, because at this nonsmooth optimum (two equal peaks,
or a peak and the coupling bound) gamma grows only quadratically along the valley of the kink,
so a 1e-8 change of gamma moves the gains by ~1e-4.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import control
import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray
from ..exceptions import InfeasibleSpecification, SolverError
from ..paper import PI_GAINS, TEMPLATE_WD, TEMPLATE_XI
from ..structured import PI, PID, ModelSet, Sensitivity, WeightedGain, tune_structured
from ..structured.paper import axis_plant
from ..structured.requirements import Requirement
from ..structured.result import StructuredResult
from .box import (
    _model_grid,
    _pi_setup,
    _vertices,
)
from .design import PIDesign, _design_from
from .frequency import _Family
from .reference import (
    _BOUND_DECADES,
    _START_DECADES,
    _gains_text,
    _Objective,
    _search_box,
)
from .structure import ControllerStructure

#: The paper's result (paper §5, eq. after Fig 10) for c_max = 0.66.
PAPER_GAINS = PI_GAINS


def _model_set(t1b: tuple[float, float], t2b: tuple[float, float], shape: tuple[int, int],
               vshape: tuple[int, int]) -> ModelSet:
    """Return the optimisation grid of the box, certified on the validation grid joined to it."""

    def build(grid: FloatArray, name: str, certify: ModelSet | None = None) -> ModelSet:
        labels = [{"t1": float(a), "t2": float(b)} for a, b in grid]
        return ModelSet([axis_plant(**lab) for lab in labels], labels=labels, certify=certify,
                        name=name)

    opt = _model_grid(t1b, t2b, shape)
    dense = np.unique(np.vstack([_model_grid(t1b, t2b, vshape), opt]), axis=0)
    return build(opt, "box", build(dense, "box (validation)"))


def _starts(struct: ControllerStructure, models: FloatArray, xi: float, wd: float,
            omega: FloatArray, target: float, x_ref: FloatArray, gen: np.random.Generator,
            n: int) -> FloatArray:
    """Best ``n`` log-gain start points (n, p) of a batch screened at once (see module doc)."""
    p = x_ref.size
    ln10 = math.log(10.0)
    down = np.array([1.0, 2.0, 1.0])[:p]
    X = x_ref + gen.uniform(-1.0, 1.0, (max(16 * n, 32), p)) * _START_DECADES * ln10
    # the small-gain ray (kp ~ a, ki ~ a^2): feasible for any c_max < 1 (reference module)
    ray = x_ref - np.linspace(0.0, _BOUND_DECADES, 17)[:, None] * ln10 * down
    X = np.vstack([x_ref, X, ray])
    obj = _Objective(_Family(struct, models, xi, wd, omega), target)
    f = np.concatenate([obj.batch(X[i:i + 16]) for i in range(0, len(X), 16)])
    best = list(np.argsort(f, kind="stable")[:n])
    if obj.best_x is not None and not any(np.array_equal(X[i], obj.best_x) for i in best):
        # the best candidate that meets the coupling bound (the penalised ranking may hold
        # none when the bound forces tiny gains): the tuner then never ends infeasible
        return np.vstack([X[best[:-1]], obj.best_x]) if n > 1 else obj.best_x[None]
    return X[best]


def _design_of(res: StructuredResult, struct: ControllerStructure, gains: FloatArray,
               t1b: tuple[float, float], t2b: tuple[float, float], c: float, xi: float,
               wd: float, gmax: float | None, accept: float) -> PIDesign:
    """Return the :class:`PIDesign` of a certified result (its exact norms per model)."""
    models = np.array([[lab["t1"], lab["t2"]] for lab in res.model_labels])
    gam = np.asarray(res.values[0], dtype=float)
    tau = np.asarray(res.values[1], dtype=float) * accept
    maxre = np.asarray(res.spectral_abscissa, dtype=float)
    verts = _vertices(t1b, t2b)
    num = struct.numerator(gains)
    poles = []
    for t1, t2 in verts:
        r = np.roots(np.polyadd(np.polymul([1.0, t2, 0.0], struct.den), t1 * num))
        poles.append(r[np.lexsort((r.imag, r.real))])
    ip, ic = int(np.argmax(gam)), int(np.argmax(tau))
    feasible = (bool(np.all(maxre < 0.0)) and bool(tau[ic] < 1.0 / c)
                and (gmax is None or bool(gam[ip] <= gmax)))
    return PIDesign(
        structure=struct.name, kp=float(gains[0]), ki=float(gains[1]),
        kd=float(gains[2]) if struct.n_gains > 2 else 0.0, n_f=struct.n_f,
        t1_bounds=t1b, t2_bounds=t2b, c_max=c, xi=xi, wd=wd, gamma_max=gmax,
        gamma_perf=float(gam[ip]), gamma_coupling=float(tau[ic]),
        worst_perf_model=tuple(models[ip]), worst_coupling_model=tuple(models[ic]),
        feasible=feasible, models=models, gamma_perf_models=gam, gamma_coupling_models=tau,
        pole_real_max=maxre, vertices=verts, vertex_poles=np.array(poles),
    )


def synthesize_pi(
    t1_bounds: ArrayLike,
    t2_bounds: ArrayLike,
    c_max: float,
    *,
    xi: float = TEMPLATE_XI,
    wd: float = TEMPLATE_WD,
    grid: Sequence[int] = (3, 3),
    rng: int | np.random.Generator | None = 0,
    structure: str = "pi",
    n_f: float | None = None,
    gamma_max: float | None = None,
    n_freq: int = 2000,
    validation_grid: Sequence[int] = (7, 7),
    n_starts: int = 3,
    margin: float = 1e-4,
) -> PIDesign:
    """Robust structured H-infinity design of K(s) for the box of models (paper §5, spec §6).

    Minimises the worst-case gamma = ||S/S_des||_inf over the (t1, t2) box subject to the
    worst-case ||T_c||_inf < 1/c_max and closed-loop stability, with
    :func:`overact_pin.structured.tune_structured` (module docstring). The returned design is
    checked with exact norms on ``validation_grid`` and never violates the coupling constraint
    there.

    Parameters
    ----------
    t1_bounds, t2_bounds
        (lo, hi) of the box [1/s], 0 < lo <= hi (lo == hi: no uncertainty on that parameter).
    c_max
        Bound on the cross-coupling, 0 <= c_max < 1 (paper: 0.66).
    xi, wd
        Template damping [-] and bandwidth [rad/s] (paper: 0.7 and 3 rad/s).
    grid
        (n_t1, n_t2) >= 2 models per side used by the optimiser (vertices included).
    rng
        Seed or generator of the random starts; same seed, bit-identical result.
    structure
        ``"pi"`` (K = kp + ki/s) or ``"pid"`` (K = kp + ki/s + kd s / (1 + s/n_f)).
    n_f
        PID derivative filter [rad/s]; default :func:`default_n_f` (10 max(wd, t2_hi)).
    gamma_max
        Optional hard requirement gamma <= gamma_max.
    n_freq
        Points of the frequency grid of the start screening (:func:`default_frequencies`).
    validation_grid
        (n_t1, n_t2) of the exact check (joined with ``grid``).
    n_starts
        Starts of the tuner: the best of a screened batch of 16 n_starts random log-gains and
        the small-gain ray.
    margin
        Relative safety margin, 0 < margin < 0.5: the optimiser targets
        ||T_c|| <= (1 - margin) / c_max and the exact check accepts up to (1 - margin/2) / c_max.

    Returns
    -------
    PIDesign
        ``feasible`` is True; ``coupling_margin`` is the margin left on the hard constraint.

    Raises
    ------
    InvalidInput
        Bad bounds, c_max outside [0, 1), non-positive xi or wd, bad grid.
    UnknownName
        ``structure`` not in :data:`STRUCTURES`.
    InfeasibleSpecification
        ``gamma_max`` cannot be met (the message gives the best gamma reached), or no stable
        design meeting the coupling constraint was found.
    SolverError
        slycot failed, or the exact check disagrees with the tuner's certification.

    Example
    -------
    >>> d = synthesize_pi((10.0, 10.0), (10.0, 10.0), c_max=0.66)
    >>> round(d.kp, 2), round(d.ki, 2), round(d.gamma_perf, 3), d.coupling_margin > 0
    (5.1, 6.34, 1.42, True)
    """
    t1b, t2b, c, xi, wd, shape, vshape, gmax, n_starts, margin, struct, omega, gen, bound, \
        target, accept = _pi_setup(
            t1_bounds, t2_bounds, c_max, xi=xi, wd=wd, grid=grid,
            validation_grid=validation_grid, gamma_max=gamma_max, n_starts=n_starts,
            margin=margin, structure=structure, n_f=n_f, n_freq=n_freq, rng=rng)
    x_ref = _search_box(struct, t1b, t2b, wd)
    X0 = np.exp(_starts(struct, _model_grid(t1b, t2b, shape), xi, wd, omega, target, x_ref,
                        gen, n_starts))
    p = struct.n_gains
    down = np.array([1.0, 2.0, 1.0])[:p]
    lo = np.exp(x_ref - down * _BOUND_DECADES * math.log(10.0))
    hi = np.exp(x_ref + _BOUND_DECADES * math.log(10.0))
    X0 = np.clip(X0, lo, hi)
    if struct.n_f is None:
        K: PI | PID = PI("K", "e", "u", kp=X0[0, 0], ki=X0[0, 1], lower=lo, upper=hi)
    else:
        K = PID("K", "e", "u", kp=X0[0, 0], ki=X0[0, 1], kd=X0[0, 2], tf=1.0 / struct.n_f,
                lower=lo, upper=hi)
    s = control.tf("s")
    reqs: list[Requirement] = [Sensitivity("y", max_gain=s**2 / (s**2 + 2 * xi * wd * s + wd**2),
                                      name="S/S_des")]
    if c > 0.0:
        reqs.append(WeightedGain("w", "z", bound=accept, hard=True, name="coupling"))
    err = control.summing_junction(["r", "-y"], "e", name="err")
    res = tune_structured(
        [_model_set(t1b, t2b, shape, vshape), err, K], reqs,
        inputs=["r", "w"], points=["y"], n_starts=max(n_starts, len(X0)), rng=gen,
        starts=list(X0[1:]), margin=1.0 - target / accept if c > 0.0 else 1e-4,
        raise_infeasible=False, polish="full", points_per_decade=20,
        active=int(np.prod(shape)) > 8)  # the active-set rule its pinned results were made with
    if not res.feasible:
        best = res.hard_value * accept if np.isfinite(res.hard_value) else math.inf
        raise InfeasibleSpecification(
            f"coupling requirement ||T_c||_inf < 1/c_max = {bound:.6g} not met by any stable "
            f"{struct.name.upper()} found on t1 in {list(t1b)}, t2 in {list(t2b)}: the best "
            f"worst-case ||T_c||_inf reached is {best:.6g}",
            requirement="coupling", best=best, result=res,
        )
    gains = np.array([res.parameters[f"K.{n}"] for n in struct.gain_names])
    design = (_design_from(struct, gains, t1b, t2b, c, xi, wd, vshape, gmax) if c == 0.0 else
              _design_of(res, struct, gains, t1b, t2b, c, xi, wd, gmax, accept))
    if np.any(design.pole_real_max >= 0.0) or design.gamma_coupling > accept:
        raise SolverError(
            f"the exact check on the {vshape[0]}x{vshape[1]} validation grid finds "
            f"||T_c||_inf = {design.gamma_coupling:.6g} > {accept:.6g} or an unstable model "
            "where the tuner certified the design; use a finer grid",
            design=design,
        )
    if gmax is not None and design.gamma_perf > gmax:
        raise InfeasibleSpecification(
            f"performance requirement ||S/S_des||_inf <= gamma_max = {gmax:g} cannot be met "
            f"together with ||T_c||_inf < 1/c_max = {bound:.4g} on t1 in {list(t1b)}, "
            f"t2 in {list(t2b)}: the best worst-case gamma reached is {design.gamma_perf:.4g} "
            f"({_gains_text(design)}, worst model t1 = {design.worst_perf_model[0]:g}, "
            f"t2 = {design.worst_perf_model[1]:g})",
            requirement="gamma_max", best=design.gamma_perf, design=design,
        )
    return design
