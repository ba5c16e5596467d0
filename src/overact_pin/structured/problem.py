"""A structured H-infinity problem: the compiled interconnection, its objective and certification.

:class:`StructuredProblem` separates the systems into fixed components and tunable blocks,
builds the optimisation interconnection (the models of every :class:`~.models.ModelSet`) and
the certification interconnection (their denser grids), compiles the requirements, and gives

- :meth:`StructuredProblem.objective`: the exact-penalty value and gradient the solver
  minimises (see :mod:`.solver`);
- :meth:`StructuredProblem.run_start`: one complete local search (stabilise, BFGS, polish,
  penalty continuation), a pure function of its start point so that parallel starts are
  reproducible for any worker count;
- :meth:`StructuredProblem.certify`: every value recomputed exactly on the certification
  models: the Bruinsma–Steinbuch H-infinity norm of the closed-loop state space (cross-checked
  against slycot), or, with delays in the loop, the frequency-exact peak (e^{-j w tau}) on a
  grid twice as dense with peak refinement, next to the Hamiltonian norm of the Padé loop.

Example
-------
>>> import control
>>> from overact_pin.structured.blocks import PI
>>> from overact_pin.structured.requirements import Sensitivity
>>> G = control.tf([10.0], [1.0, 10.0, 0.0], inputs="u", outputs="y")
>>> prob = StructuredProblem([G, control.summing_junction(["r", "-y"], "e"),
...                          PI("K", "e", "u", kp=5.0, ki=6.0)], [Sensitivity("y")],
...                         inputs=["r"], points=["y"])
>>> prob.param_names, round(float(prob.certify(prob.initial).values[0, 0]), 4)
(('K.kp', 'K.ki'), 1.3935)
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple, cast

import control
import numpy as np
from numpy.typing import NDArray

from .._validation import positive_int
from ..exceptions import InvalidInput, SolverError
from .blocks import TunableBlock
from .bundle import bundle_polish
from .delay_margin import loop_delay_margin
from .delay_requirement import DelaySpec
from .engine import POINTS_PER_DECADE, Engine, Spec, default_omega
from .interconnect import Interconnection
from .models import ModelSet
from .norms import certified_norm, hinf_norm
from .requirements import GainSpec, PoleSpec, Requirement, pole_values
from .solver import Gradient, LocalResult, StartResult, bfgs
from .solver import polish as bfgs_polish

FloatArray = NDArray[np.float64]

# Penalty weight of the hard requirements: start, growth and ceiling.
_MU0 = 100.0
_MU_MAX = 1e6
# Oracle calls per line search: polish and screening of starts (at the kinks of a screening
# run the weak Wolfe bisection would spend most of the evaluations for digits the polish
# recomputes anyway).
_LINE_ITER = 40
_SCREEN_LINE_ITER = 10
# Relative progress over 5 iterations below which a screening run stops.
_SCREEN_FTOL = 1e-6
# Proximal bundle iterations of the final polish per mode of run_start(polish=...): after the
# BFGS restarts ("full"), or instead of them ("bundle": on the 10-parameter MIMO benchmark the
# restarts cost 2/3 of the run for a 1.7e-5 relative lower soft value).
_POLISH = {"full": 40, "bundle": 80}


class Certified(NamedTuple):
    """Exact values of every requirement on every certification model.

    Attributes
    ----------
    values
        (R, Mc) normalised values (``inf`` for an unstable model).
    peaks
        (R, Mc) peak frequencies [rad/s] (nan for pole requirements).
    cross
        (R, Mc) independent cross-check: slycot ``ab13dd`` (scaled like the value), or the
        Padé-loop Hamiltonian norm with delays; nan where none applies.
    alpha
        (Mc,) spectral abscissa of every certification closed loop [rad/s].
    """

    values: FloatArray
    peaks: FloatArray
    cross: FloatArray
    alpha: FloatArray


def _series(a: tuple[FloatArray, ...], b: tuple[FloatArray, ...]) -> tuple[FloatArray, ...]:
    """State space of b(a(.)): a first, then b."""
    A1, B1, C1, D1 = a
    A2, B2, C2, D2 = b
    n1, n2 = A1.shape[0], A2.shape[0]
    A = np.block([[A1, np.zeros((n1, n2))], [B2 @ C1, A2]])
    B = np.vstack([B1, B2 @ D1])
    C = np.hstack([D2 @ C1, C2])
    return A, B, C, D2 @ D1


class StructuredProblem:
    """Compiled structured H-infinity problem (see the module docstring).

    Parameters
    ----------
    systems
        Fixed components (python-control systems, :class:`~.models.ModelSet`,
        :class:`~.models.Delay`) and tunable blocks, connected by signal name.
    requirements
        :class:`~.requirements.Requirement` s (soft or hard).
    inputs
        External input names.
    points
        Analysis points (signal names).
    omega
        Frequency grid [rad/s] of the optimisation (default: ``points_per_decade`` over three
        decades beyond the fixed dynamics, searched 4 times denser around the peaks).
    eps
        Stability margin: spectral abscissa <= -eps [rad/s].
    margin
        The optimiser aims at hard values <= 1 - margin.
    points_per_decade
        Density of the default grid (:func:`~.engine.default_omega`).
    """

    def __init__(self, systems: Sequence[Any], requirements: Sequence[Requirement], *,
                 inputs: Sequence[str] = (), points: Sequence[str] = (),
                 omega: Any = None, eps: float = 1e-7, margin: float = 1e-4,
                 points_per_decade: int = POINTS_PER_DECADE) -> None:
        systems = list(systems)
        blocks = [s for s in systems if isinstance(s, TunableBlock)]
        fixed = [s for s in systems if not isinstance(s, TunableBlock)]
        reqs = list(requirements)
        if not reqs:
            raise InvalidInput("no requirement given", name="requirements", value=reqs)
        for i, r in enumerate(reqs):
            if not isinstance(r, Requirement):
                raise InvalidInput(f"requirements[{i}] = {r!r} is not a Requirement",
                                   name=f"requirements[{i}]", value=r)
        labels = [r.label for r in reqs]
        if len(set(labels)) != len(labels):
            raise InvalidInput(f"requirement labels {labels} repeat; give distinct name=...",
                               name="requirements", value=labels)
        self.net = Interconnection(fixed, blocks, inputs=inputs, points=points)
        has_dense = any(isinstance(s, ModelSet) and s.certify is not s for s in fixed)
        self.cert_net = (Interconnection(fixed, blocks, inputs=inputs, points=points,
                                         certify=True)
                         if has_dense else self.net)
        # only plain data is kept (python-control systems do not pickle: spawned workers)
        self.hard_flags = tuple(bool(r.hard) for r in reqs)
        self.cert_labels = self._labels(fixed)
        self.specs: list[Spec] = [r.compile(self.net) for r in reqs]
        self.hard_idx = [i for i, h in enumerate(self.hard_flags) if h]
        self.soft_idx = [i for i, h in enumerate(self.hard_flags) if not h]
        if not (math.isfinite(eps) and eps >= 0.0):
            raise InvalidInput(f"eps = {eps!r}, expected >= 0", name="eps", value=eps)
        if not 0.0 <= margin < 0.5:
            raise InvalidInput(f"margin = {margin!r}, expected 0 <= margin < 0.5", name="margin",
                               value=margin)
        self.eps, self.target = float(eps), 1.0 - float(margin)
        if omega is None:
            self.omega = default_omega(self.net, self.specs,
                                       points_per_decade=positive_int(points_per_decade,
                                                                      "points_per_decade"))
        else:
            w = np.asarray(omega, dtype=float)
            if w.ndim != 1 or w.size < 2 or not np.all(np.isfinite(w)) or np.any(w <= 0):
                raise InvalidInput("omega must be a 1-D array of >= 2 finite frequencies > 0 "
                                   "[rad/s]", name="omega", value=w)
            self.omega = np.unique(w)
        self.engines = [Engine(self.net, self.specs, self.omega, eps=self.eps)]
        self._full: Engine | None = self.engines[0]
        self.mu = _MU0
        # best point with every hard value <= target seen by objective() in this run
        self._feasible: tuple[float, FloatArray] | None = None
        self.has_delay = any(c.tau > 0 for c in self.net.components)

    @property
    def full_engine(self) -> Engine:
        """The engine of every optimisation model on ``omega`` (active sets are its subsets)."""
        if self._full is None:
            self._full = Engine(self.net, self.specs, self.omega, eps=self.eps)
        return self._full

    def _labels(self, fixed: Sequence[Any]) -> tuple[dict[str, float], ...]:
        Mc = self.cert_net.n_models
        labs: list[dict[str, float]] = [{} for _ in range(Mc)]
        for s in fixed:
            if isinstance(s, ModelSet) and len(s.certify) == Mc:
                for j in range(Mc):
                    labs[j].update(s.certify.labels[j])
        return tuple(labs)

    # ------------------------------------------------------------------ parameters
    @property
    def param_names(self) -> tuple[str, ...]:
        """(p,) parameter names."""
        return self.net.param_names

    @property
    def initial(self) -> FloatArray:
        """(p,) initial values of the blocks."""
        return self.net.initial.copy()

    @property
    def lower(self) -> FloatArray:
        """(p,) lower bounds."""
        return self.net.lower

    @property
    def upper(self) -> FloatArray:
        """(p,) upper bounds."""
        return self.net.upper

    def random_start(self, gen: np.random.Generator) -> FloatArray:
        """Draw a random start: uniform in finite boxes, else a decade around the initial value."""
        x0, lo, hi = self.initial, self.lower, self.upper
        x = np.empty_like(x0)
        for k in range(x0.size):
            if np.isfinite(lo[k]) and np.isfinite(hi[k]):
                x[k] = gen.uniform(lo[k], hi[k])
            elif x0[k] > 0 and lo[k] >= 0:
                x[k] = x0[k] * 10.0 ** gen.uniform(-1.0, 1.0)
            else:
                x[k] = x0[k] + gen.uniform(-1.0, 1.0) * max(1.0, abs(x0[k]))
        return np.clip(x, lo, hi)

    # ------------------------------------------------------------------ objective
    def evaluate(self, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, bool]:
        """Values (R, M), peaks (R, M), spectral abscissae (M,) over every engine; stable."""
        evs = [e.evaluate(x) for e in self.engines]
        vals = np.concatenate([e.values for e in evs], axis=1)
        peaks = np.concatenate([e.peaks for e in evs], axis=1)
        alpha = np.concatenate([e.alpha for e in evs])
        return vals, peaks, alpha, all(e.stable for e in evs)

    def measures(self, x: FloatArray) -> tuple[float, float, bool, float]:
        """(worst soft, worst hard, stable, worst spectral abscissa) at ``x``."""
        vals, _, alpha, stable = self.evaluate(x)
        soft = float(vals[self.soft_idx].max()) if self.soft_idx else 0.0
        hard = float(vals[self.hard_idx].max()) if self.hard_idx else -math.inf
        return soft, hard, stable, float(alpha.max()) if alpha.size else -math.inf

    def _grad(self, x: FloatArray, vals: FloatArray, peaks: FloatArray,
              idx: list[int]) -> tuple[float, Callable[[], FloatArray]]:
        """Worst value of the requirements ``idx`` and a function giving its gradient.

        The function holds what the engine's evaluation at ``x`` found (the peak's fixed
        data), so it gives the same gradient when called after other evaluations.
        """
        sub = vals[idx]
        r, j = np.unravel_index(int(np.argmax(sub)), sub.shape)
        i = idx[int(r)]
        # map the global model index to (engine, local model)
        value, jj, off = float(sub[r, j]), int(j), 0
        for e in self.engines:
            m = e.models.size
            if jj < m:
                return value, functools.partial(e.gradient, x, i, jj, float(peaks[i, off + jj]),
                                                state=e.state())
            jj, off = jj - m, off + m
        raise SolverError("internal: model index out of range")  # pragma: no cover

    def objective(self, x: FloatArray) -> tuple[float, Gradient | None]:
        """Exact-penalty value and gradient at ``x`` (``(inf, None)`` if unstable).

        The gradient is a function of no argument (:data:`~.solver.Gradient`): the line
        search computes it only at the points it keeps.
        """
        vals, peaks, _, stable = self.evaluate(x)
        if not stable or not np.all(np.isfinite(vals)):
            return math.inf, None
        phi = 0.0
        soft: Callable[[], FloatArray] | None = None
        hard: Callable[[], FloatArray] | None = None
        if self.soft_idx:
            phi, soft = self._grad(x, vals, peaks, self.soft_idx)
        if self.hard_idx:
            h = float(vals[self.hard_idx].max())
            if not self.soft_idx:
                return self._grad(x, vals, peaks, self.hard_idx)
            if h <= self.target and (self._feasible is None or phi < self._feasible[0]):
                self._feasible = (phi, x.copy())
            if h > self.target:  # the hard gradient only where the penalty is active
                phi += self.mu * (h - self.target)
                hard = self._grad(x, vals, peaks, self.hard_idx)[1]
        mu = self.mu

        def grad() -> FloatArray:
            g = np.zeros(x.size) if soft is None else soft()
            return g if hard is None else g + mu * hard()

        return phi, grad

    def value(self, x: FloatArray) -> float:
        """Exact-penalty value at ``x`` without the gradient (``inf`` if unstable)."""
        vals, _, _, stable = self.evaluate(x)
        if not stable or not np.all(np.isfinite(vals)):
            return math.inf
        phi = float(vals[self.soft_idx].max()) if self.soft_idx else 0.0
        if self.hard_idx:
            h = float(vals[self.hard_idx].max())
            if not self.soft_idx:
                return h
            if h <= self.target and (self._feasible is None or phi < self._feasible[0]):
                self._feasible = (phi, x.copy())
            if h > self.target:
                phi += self.mu * (h - self.target)
        return phi

    def _alpha(self, x: FloatArray) -> tuple[float, FloatArray | None]:
        vals = [e.alpha_gradient(x) for e in self.engines]
        k = int(np.argmax([v[0] for v in vals]))
        return vals[k]

    # ------------------------------------------------------------------ one start
    def run_start(self, index: int, x0: FloatArray, max_iter: int = 200, *,
                  final: bool = True, polish: str = "full") -> StartResult:
        """Stabilise, minimise and continue the penalty from ``x0``.

        With ``final`` the local search is polished to full accuracy; without, it stops at a
        relative progress of 1e-6 (the screening of starts). ``polish`` (with ``final``):
        ``"full"`` restarts BFGS with a fresh Hessian while it improves
        (:func:`~.solver.polish`), then ends with the proximal bundle
        (:func:`~.bundle.bundle_polish`); ``"bundle"`` goes to the bundle directly, with
        twice its iterations.
        """
        if polish not in _POLISH:
            raise InvalidInput(f"polish = {polish!r}, expected one of {list(_POLISH)}",
                               name="polish", value=polish)
        lo, hi = self.lower, self.upper
        hist: list[float] = []
        calls = 0
        a0, _ = self._alpha(x0)
        stab_goal = -10.0 * max(self.eps, 1e-12)
        if a0 > -self.eps:
            r = bfgs(self._alpha, x0, lo, hi, max_iter=max_iter, stop=stab_goal)
            calls += r.evaluations
            x0 = r.x
            if r.f > -self.eps:
                return StartResult(index, x0, False, math.inf, math.inf, math.inf, float(r.f),
                                   hist, calls)
        self.mu = _MU0
        self._feasible = None
        x = x0
        while True:
            res = bfgs(self.objective, x, lo, hi, max_iter=max_iter,
                       ftol=1e-8 if final else _SCREEN_FTOL,
                       line_iter=_LINE_ITER if final else _SCREEN_LINE_ITER)
            if final:
                if polish == "full":
                    res = bfgs_polish(self.objective, res, lo, hi, max_iter=max_iter)
                xb, fb, nb = bundle_polish(self, res.x, res.f, iterations=_POLISH[polish])
                res = LocalResult(xb, fb, [*res.history, fb], res.evaluations + nb)
            hist.extend(res.history)
            calls += res.evaluations
            x = res.x
            soft, hard, stable, alpha = self.measures(x)
            if not self.soft_idx or hard <= self.target or self.mu >= _MU_MAX:
                break
            self.mu *= 10.0
        if self.soft_idx and hard > self.target and self._feasible is not None:
            # never end infeasible after visiting a feasible point (it is the best one seen)
            x = self._feasible[1]
            soft, hard, stable, alpha = self.measures(x)
        return StartResult(index, x, stable, soft, hard, float(res.f), alpha, hist, calls)

    # ------------------------------------------------------------------ certification
    def closed_loop(self, x: FloatArray, i: int, *, certify: bool = True
                    ) -> list[tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None]:
        """Weighted closed-loop state space of requirement ``i`` per model (None: unstable)."""
        spec = self.specs[i]
        net = self.cert_net if certify else self.net
        if isinstance(spec, DelaySpec):
            spec = spec.sensitivity
        if not isinstance(spec, GainSpec):
            raise InvalidInput(f"requirement {spec.label!r} is not a frequency-domain one",
                               name=spec.label, value=i)
        A, B, C, D = net.closed_loop(x, spec.w_cols, spec.rows)
        out: list[tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None] = []
        for j in range(A.shape[0]):
            if A.shape[1] and np.max(np.linalg.eigvals(A[j]).real) > -self.eps:
                out.append(None)
                continue
            sys = (A[j], B[j], C[j] * spec.scale, D[j] * spec.scale)
            if spec.w_in is not None:
                sys = cast(tuple[FloatArray, FloatArray, FloatArray, FloatArray],
                           _series(spec.w_in, sys))
            if spec.w_out is not None:
                sys = cast(tuple[FloatArray, FloatArray, FloatArray, FloatArray],
                           _series(sys, spec.w_out))
            if sys[0].shape[0] and np.max(np.linalg.eigvals(sys[0]).real) > -self.eps:
                # weight poles on the axis (e.g. 1/S_des ~ 1/s^2) cancelled by zeros of T:
                # remove the uncontrollable / unobservable modes before the exact norm
                red = control.minreal(control.ss(*sys), tol=1e-9, verbose=False)
                sys = (np.asarray(red.A, float), np.asarray(red.B, float),
                       np.asarray(red.C, float), np.asarray(red.D, float))
                if sys[0].shape[0] and np.max(np.linalg.eigvals(sys[0]).real) > -self.eps:
                    raise SolverError(f"{spec.label}: the weighted closed loop keeps a weight "
                                      "pole on or right of the imaginary axis that the loop "
                                      "does not cancel; the requirement is unbounded",
                                      requirement=spec.label)
            out.append(sys)
        return out

    def certify(self, x: FloatArray) -> Certified:
        """Exact values of every requirement on the certification models (module docstring)."""
        net = self.cert_net
        x = np.asarray(x, dtype=float)
        R, Mc = len(self.specs), net.n_models
        values = np.full((R, Mc), np.inf)
        peaks = np.full((R, Mc), np.nan)
        cross = np.full((R, Mc), np.nan)
        Acl = net.closed_loop(x)[0]
        ev = np.asarray(np.linalg.eigvals(Acl), dtype=complex)
        alpha = ev.real.max(axis=1) if ev.shape[1] else np.full(Mc, -math.inf)
        dense = None
        if self.has_delay:
            w = self.omega
            dense_w = np.geomspace(w[0], w[-1], 2 * w.size)
            dense = Engine(net, self.specs, dense_w, eps=self.eps).evaluate(x,
                                                                           force_values=True)
        for i, spec in enumerate(self.specs):
            if isinstance(spec, PoleSpec):
                values[i] = pole_values(ev, spec)
                continue
            if isinstance(spec, DelaySpec):
                values[i], peaks[i], cross[i] = self._certify_delay(x, i, dense)
                continue
            loops = self.closed_loop(x, i)
            for j, sysj in enumerate(loops):
                if sysj is None:
                    continue
                if dense is not None:
                    values[i, j], peaks[i, j] = dense.values[i, j], dense.peaks[i, j]
                    cross[i, j] = hinf_norm(*sysj).value
                else:
                    c = certified_norm(*sysj)
                    values[i, j], peaks[i, j], cross[i, j] = c.value, c.omega_peak, c.slycot
        return Certified(values, peaks, cross, alpha)

    def _certify_delay(self, x: FloatArray, i: int, dense: Any
                       ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Delay-margin values, crossovers and the sampled cross-check on the certification."""
        spec = cast(DelaySpec, self.specs[i])
        S = spec.sensitivity
        A, B, C, D = self.cert_net.closed_loop(x, S.w_cols, S.rows)
        w = np.geomspace(self.omega[0], self.omega[-1], 4 * self.omega.size)
        Mc = A.shape[0]
        vals, wc = np.full(Mc, np.inf), np.full(Mc, np.nan)
        for j in range(Mc):
            if A.shape[1] and np.max(np.linalg.eigvals(A[j]).real) > -self.eps:
                continue
            dm, wc[j], _ = loop_delay_margin(A[j], B[j], C[j], D[j], w)
            vals[j] = 0.0 if math.isinf(dm) else (spec.min_delay / dm if dm > 0 else np.inf)
        if dense is None:
            dense = Engine(self.cert_net, [spec], self.omega, eps=self.eps).evaluate(
                x, force_values=True)
            return vals, wc, dense.values[0]
        return vals, wc, dense.values[i]

    def restrict(self, models: Sequence[int]) -> None:
        """Optimise on these models of the optimisation set only (an active set)."""
        self.engines = [self.full_engine.subset(models)]

    def add_models(self, models: Sequence[int], omega_extra: Sequence[float] = ()) -> None:
        """Optimise also on these certification models (and frequencies) from now on."""
        if len(omega_extra):
            self.omega = np.unique(np.r_[self.omega, np.asarray(omega_extra, dtype=float)])
            self.engines = [Engine(e.net, self.specs, self.omega, eps=self.eps, models=e.models)
                            for e in self.engines]
            self._full = None
        if len(models):
            self.engines.append(Engine(self.cert_net, self.specs, self.omega, eps=self.eps,
                                       models=list(models)))


__all__ = ["Certified", "StructuredProblem"]
