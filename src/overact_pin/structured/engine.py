"""Requirement values and subgradients for a parameter vector: the tuner's hot loop.

Everything that does not depend on the parameters is computed once per problem
(:class:`Engine`): for every model j and every frequency of the grid, the fixed part of each
frequency-domain requirement with its weights folded in, Z_w = W_out R Q_w W_in,
Z_u = W_out R Q_u, Y_w = E_w W_in, and the loop part E_u. For a parameter vector x, one
evaluation is then

    K(jw) = blocks at x,   T_j(jw) = Z_w + Z_u K (I - E_u K)^-1 Y_w,

batched over (models x frequencies) with numpy (no python-control object), the largest peaks
refined by a vectorised two-round section search in log omega with a final parabolic step,
and the closed-loop poles of every model (stability, :class:`~.requirements.Poles`).

The sampling and the peak search are :class:`~.sampling.Sampler`'s (inherited), the grid
and the weights' responses :mod:`.grid`'s.

Subgradients (Apkarian & Noll 2006): at the peak omega_0 of sigma_max(T) with singular vectors
u, v, d sigma / d x_k = Re(a^H dK_k b) with a = (I - K E_u)^-H Z_u^H u and
b = (I - E_u K)^-1 Y_w v, and dK_k(jw) from the blocks' matrix derivatives
dC X + Y dA X + Y dB + dD (X = (jw - A)^-1 B, Y = C (jw - A)^-1). Pole requirements use
central differences (their value is a few small eigenvalue problems).

Example
-------
>>> import control, numpy as np
>>> from overact_pin.structured.blocks import PI
>>> from overact_pin.structured.interconnect import Interconnection
>>> from overact_pin.structured.requirements import Sensitivity
>>> G = control.tf([10.0], [1.0, 10.0, 0.0], inputs="u", outputs="y")
>>> net = Interconnection([G, control.summing_junction(["r", "-y"], "e")],
...                       [PI("K", "e", "u")], inputs=["r"], points=["y"])
>>> eng = Engine(net, [Sensitivity("y").compile(net)])
>>> ev = eng.evaluate(np.array([5.0, 6.0]))
>>> ev.stable, round(float(ev.values[0, 0]), 3)
(True, 1.393)
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from typing import Any, NamedTuple, cast

import numpy as np
from numpy.typing import NDArray

from ..exceptions import InvalidInput
from .delay_requirement import DelaySpec, sampled_delay_values
from .grid import POINTS_PER_DECADE, Spec, default_omega, weight_frequency
from .interconnect import Interconnection
from .lft import SpecData, _reshape, _take, inv_small, lft
from .requirements import GainSpec, PoleSpec, pole_values
from .sampling import _FINE, Sampler, _flat, _kernels, _numba_backend, _smax

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


class Evaluation(NamedTuple):
    """Values of every requirement on every model at one parameter vector.

    Attributes
    ----------
    values
        (R, M) normalised values (``inf`` when unstable).
    alpha
        (M,) spectral abscissa of each closed loop [rad/s].
    stable
        Every model's spectral abscissa <= -eps.
    peaks
        (R, M) peak frequency of each frequency-domain value [rad/s] (nan for poles).
    """

    values: FloatArray
    alpha: FloatArray
    stable: bool
    peaks: FloatArray


class Engine(Sampler):
    """Precomputed evaluation of the requirements over the models and a frequency grid.

    Parameters
    ----------
    net
        The interconnection.
    specs
        Compiled requirements.
    omega
        (F,) frequency grid [rad/s] (default :func:`default_omega`).
    eps
        Stability margin: a closed loop counts as stable when its spectral abscissa is
        <= -eps [rad/s].
    models
        Indices of the models of ``net`` to use (default all).
    """

    def __init__(self, net: Interconnection, specs: Sequence[Spec],
                 omega: FloatArray | None = None, *, eps: float = 1e-7,
                 models: Sequence[int] | NDArray[np.intp] | None = None) -> None:
        self.net = net
        self.models: NDArray[np.intp] = (np.arange(net.n_models) if models is None
                                         else np.asarray(models, dtype=np.intp))
        self.specs = list(specs)
        self.eps = float(eps)
        self.omega = default_omega(net, specs) if omega is None else np.sort(
            np.asarray(omega, dtype=float))
        self.logw = np.log(self.omega)
        self.gain_idx = [i for i, s in enumerate(self.specs) if isinstance(s, GainSpec)]
        # outputs that are exact combinations of the blocks' inputs (see _lft)
        self._lam = [net.as_block_inputs(cast(GainSpec, self.specs[i]).rows)
                     for i in self.gain_idx]
        self.pole_idx = [i for i, s in enumerate(self.specs) if isinstance(s, PoleSpec)]
        # delay margins: a sub-engine holding the sensitivity at the point
        self._delay = {i: Engine(net, [cast(DelaySpec, s).sensitivity], self.omega, eps=eps,
                                 models=self.models)
                       for i, s in enumerate(self.specs) if isinstance(s, DelaySpec)}
        # where evaluate() found each (spec, model) value, for gradient(): the grid index
        # per gain spec (row of _gridj) unless _src holds a refined (kind, ...) entry
        self._src_key: bytes = b""
        self._src: dict[tuple[int, int], tuple[object, ...]] = {}
        self._gridj: dict[int, NDArray[np.intp]] = {}
        # the last evaluation (the solver and the bundle ask for the same point twice)
        self._last: tuple[object, ...] | None = None
        # (spec, local model, value, omega) of every refined peak of the last evaluate()
        self.pieces: tuple[NDArray[np.intp], NDArray[np.intp], FloatArray, FloatArray] = (
            np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp), np.zeros(0), np.zeros(0))
        M, F = self.models.size, self.omega.size
        models = np.repeat(np.arange(M), F)
        om = np.tile(self.omega, M)
        data = self._data(models, om)
        self._grid = [_reshape(d, M, F) for d in data[0]]
        self._Eu = data[1].reshape(M, F, *data[1].shape[1:])
        # a grid _FINE times denser (log-uniform inside each interval) for the peak search:
        # coarse index k is fine index _FINE k
        sub = np.linspace(0.0, 1.0, _FINE + 1)[:-1]
        lw = self.logw
        self.fine = np.exp(np.r_[(lw[:-1, None] + np.diff(lw)[:, None] * sub).ravel(), lw[-1]])
        Ff = self.fine.size
        fdata = self._data(np.repeat(np.arange(M), Ff), np.tile(self.fine, M))
        self._fgrid = [_reshape(d, M, Ff) for d in fdata[0]]
        self._fEu = fdata[1].reshape(M, Ff, *fdata[1].shape[1:])
        self._logfine = np.log(self.fine)
        self._eye_e = np.eye(self._Eu.shape[-2])
        # scalar loops with the numba backend: the compiled closed loop of .siso
        self._siso = bool(self.gain_idx) and self._Eu.shape[-2:] == (1, 1) and all(
            g[0].shape[-2:] == (1, 1) for g in self._grid) and _numba_backend()
        self._kscalar = self._siso and net.scalar_first_order(net.initial) is not None
        self._kkey: tuple[bytes, tuple[float, float, float] | None] = (b"", None)
        if self._siso:  # the fixed data as (M, F) arrays, once
            self._grid2 = [_flat(g, (M, F)) for g in self._grid]
            self._fgrid2 = [_flat(g, (M, Ff)) for g in self._fgrid]

    def subset(self, models: Sequence[int] | NDArray[np.intp]) -> Engine:
        """Return the engine of some of this engine's models (global indices), sharing its data.

        The fixed data of every (model, frequency) pair is computed pair by pair, so rows
        taken from this engine are the numbers a new :class:`Engine` would compute.
        """
        idx = np.asarray(models, dtype=np.intp)
        pos = np.searchsorted(self.models, idx)
        if not np.array_equal(self.models[np.minimum(pos, self.models.size - 1)], idx):
            raise InvalidInput(f"models {idx.tolist()} are not all models of this engine",
                               name="models", value=idx.tolist())
        out = copy.copy(self)
        out.models = idx
        out._grid = [_take(d, pos) for d in self._grid]
        out._fgrid = [_take(d, pos) for d in self._fgrid]
        out._Eu, out._fEu = self._Eu[pos], self._fEu[pos]
        out._delay = {i: e.subset(idx) for i, e in self._delay.items()}
        if self._siso:
            out._grid2 = [(tuple(a[pos] for a in d), h) for d, h in self._grid2]
            out._fgrid2 = [(tuple(a[pos] for a in d), h) for d, h in self._fgrid2]
        out._src_key, out._src, out._gridj, out._last = b"", {}, {}, None
        e = np.zeros(0)
        out.pieces = (np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp), e, e)
        out._kkey = (b"", None)
        return out

    # ------------------------------------------------------------------ evaluation
    def poles(self, x: FloatArray) -> NDArray[np.complex128]:
        """Closed-loop poles (M, n) at ``x``."""
        A = None
        if self._kscalar:  # compiled, bit for bit (numpy's path raises if not well posed)
            k = [float(m[0, 0]) for m in self.net.k_matrices(x)]
            A = _kernels().loop_matrix(*self.net.loop_parts(self.models), *k)
            if not np.all(np.isfinite(A)):
                A = None
        if A is None:
            A = self.net.closed_loop(x, models=self.models)[0]
        return np.asarray(np.linalg.eigvals(A), dtype=complex)

    def evaluate(self, x: FloatArray, *, refine: bool = True,
                 force_values: bool = False) -> Evaluation:
        """Values of every requirement on every model at ``x``.

        Unstable closed loops get ``inf`` values unless ``force_values`` (then the
        frequency-domain values are the L-infinity values on the grid). The same point asked
        for again (the line search and the bundle do) is answered from the last evaluation.
        """
        key = (x.tobytes(), refine, force_values)
        if self._last is not None and self._last[0] == key:
            ev = cast(Evaluation, self._last[1])
            self._src_key, self._src, self._gridj, self.pieces = cast(Any, self._last[2:])
            return Evaluation(ev.values.copy(), ev.alpha.copy(), ev.stable, ev.peaks.copy())
        ev = self._evaluate(x, refine, force_values)
        self._last = (key, ev, self._src_key, self._src, self._gridj, self.pieces)
        return Evaluation(ev.values.copy(), ev.alpha.copy(), ev.stable, ev.peaks.copy())

    def _evaluate(self, x: FloatArray, refine: bool, force_values: bool) -> Evaluation:
        R, M = len(self.specs), self.models.size
        self._src_key, self._src, self._gridj = x.tobytes(), {}, {}
        e = np.zeros(0)
        self.pieces = (np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp), e, e)
        ev = self.poles(x)
        alpha = ev.real.max(axis=1) if ev.shape[1] else np.full(M, -math.inf)
        stable = bool(np.all(alpha <= -self.eps))
        values = np.full((R, M), np.inf)
        peaks = np.full((R, M), np.nan)
        if not stable and not force_values:
            return Evaluation(values, alpha, False, peaks)
        for i in self.pole_idx:
            s = cast(PoleSpec, self.specs[i])
            values[i] = pole_values(ev, s)
        for i, sub in self._delay.items():
            values[i], peaks[i] = sampled_delay_values(
                sub, x, cast(DelaySpec, self.specs[i]).min_delay)
        if not self.gain_idx:
            return Evaluation(values, alpha, stable, peaks)
        K = self._kfreq(x, self.omega)  # (F, nu, ne)
        cands = []
        rows = np.arange(M)
        with np.errstate(all="ignore"):
            if self._siso:
                siso = _kernels()
                Kv = K.reshape(-1)
                Eu2 = self._Eu.reshape(M, -1)
            else:
                Minv = inv_small(self._eye_e - self._Eu @ K)  # (M, F, ne, ne)
            for k, i in enumerate(self.gain_idx):
                if self._siso:
                    d2, has_l = self._grid2[k]
                    sv = np.abs(siso.lft_grid(Kv, Eu2, *d2, has_l))
                else:
                    sv = _smax(lft(self._grid[k], K, Minv))  # (M, F)
                sv = np.where(np.isfinite(sv), sv, np.inf)
                j = np.argmax(sv, axis=1)
                values[i] = sv[rows, j]
                peaks[i] = self.omega[j]
                self._gridj[i] = j
                if refine:
                    cands.append(self._candidates(k, sv, values[i]))
            if refine:
                self._refine(x, cands, values, peaks)
        return Evaluation(values, alpha, stable, peaks)

    def transfer(self, x: FloatArray, k: int) -> ComplexArray:
        """Weighted closed loop T(jw) (M, F, nz, nw) of gain spec number ``k`` on the grid."""
        K = self.net.k_frequency(x, self.omega)
        Eu = self._Eu
        with np.errstate(all="ignore"):
            return lft(self._grid[k], K, inv_small(self._eye_e - Eu @ K))

    def spec_at(self, x: FloatArray, k: int, models: NDArray[np.intp],
                omega: FloatArray) -> tuple[ComplexArray, ...]:
        """T, Zu, Yw, Eu, K of gain spec number ``k`` at (model, frequency) pairs."""
        datas, Eu = self._data(models, omega, [k])
        data = datas[0]
        K = self.net.k_frequency(x, omega)
        ne = Eu.shape[-2]
        with np.errstate(all="ignore"):
            T = lft(data, K, inv_small(np.eye(ne) - Eu @ K))
        return T, data[1], data[2], Eu, K

    # ------------------------------------------------------------------ subgradients
    def state(self) -> tuple[bytes, dict[tuple[int, int], tuple[object, ...]],
                             dict[int, NDArray[np.intp]]]:
        """Where the last :meth:`evaluate` found every peak, for :meth:`gradient` ``(state=)``."""
        return self._src_key, self._src, self._gridj

    def gradient(self, x: FloatArray, i: int, j: int, omega0: float, *,
                 cached: bool = True, state: tuple[Any, ...] | None = None) -> FloatArray:
        """D value / dx (p,) of spec ``i`` on (local) model ``j`` at its peak ``omega0``.

        With ``cached`` the fixed data where :meth:`evaluate` found the largest peak of
        (i, j) is reused (``omega0`` must be that peak); else it is recomputed at ``omega0``.
        ``state`` (from :meth:`state`) is the evaluation at ``x`` to use, if not the last.
        """
        spec = self.specs[i]
        if isinstance(spec, PoleSpec):
            return self._fd(lambda z: float(pole_values(self.poles(z)[j:j + 1], spec)[0]), x)
        if isinstance(spec, DelaySpec):
            sub = self._delay[i]
            return self._fd(lambda z: float(sampled_delay_values(sub, z, spec.min_delay)[0][j]),
                            x)
        k = self.gain_idx.index(i)
        src: tuple[object, ...] | None = None
        key, srcs, gridj = self.state() if state is None else state
        if cached and key == x.tobytes():
            src = srcs.get((i, j))
            if src is None and i in gridj:
                src = ("grid", k, j, int(gridj[i][j]))
        if src is None:
            T, Zu, Yw, Eu, K = (a[0] for a in self.spec_at(x, k, np.array([j]),
                                                           np.array([omega0])))
        else:  # the fixed data where evaluate() found this peak
            if src[0] == "pair":
                batch, Eus, n = cast(tuple[SpecData, ComplexArray, int], src[1:])
                d = _take(batch, n)
                Eu = Eus[n]
            else:
                kk, mm, ii = cast(tuple[int, int, int], src[1:])
                grid, gEu = ((self._grid, self._Eu) if src[0] == "grid" else
                             (self._fgrid, self._fEu))
                d = _take(grid[kk], mm, ii)
                Eu = gEu[mm, ii]
            Zu, Yw = d[1], d[2]
            K = self._kfreq(x, np.array([omega0]))[0]
            with np.errstate(all="ignore"):
                T = lft(d, K, inv_small(self._eye_e - Eu @ K))
        U, _, Vh = np.linalg.svd(T)
        uu, vv = U[:, 0], Vh[0].conj()
        nu = K.shape[0]
        a = np.linalg.solve((np.eye(nu) - K @ Eu).conj().T, Zu.conj().T @ uu)
        b = np.linalg.solve(np.eye(Eu.shape[0]) - Eu @ K, Yw @ vv)
        dK = self.net.k_gradient(x, omega0)  # (p, nu, ne)
        return np.real(np.einsum("i,pij,j->p", a.conj(), dK, b))

    def _fd(self, fn: object, x: FloatArray) -> FloatArray:
        f = fn  # a callable of x
        lo, hi = self.net.lower, self.net.upper
        g = np.zeros(x.size)
        for k in range(x.size):
            h = 1e-6 * max(1.0, abs(float(x[k])))
            xp, xm = x.copy(), x.copy()
            xp[k] += h
            xm[k] -= h
            # one-sided next to a bound (e.g. a filter time constant at its lower bound 1e-6,
            # where x - h = 0 is no filter at all)
            clipped = xp[k] > hi[k] or xm[k] < lo[k]
            xp[k], xm[k] = min(xp[k], hi[k]), max(xm[k], lo[k])
            step = (xp[k] - xm[k]) if clipped else 2 * h
            g[k] = (f(xp) - f(xm)) / step  # type: ignore[operator]
        return g

    def alpha_gradient(self, x: FloatArray) -> tuple[float, FloatArray]:
        """Worst spectral abscissa max_j alpha_j(x) and its central-difference gradient."""

        def worst(z: FloatArray) -> float:
            ev = self.poles(z)
            return float(ev.real.max()) if ev.size else -math.inf

        return worst(x), self._fd(worst, x)


__all__ = ["Engine", "Evaluation", "POINTS_PER_DECADE", "default_omega", "weight_frequency"]
