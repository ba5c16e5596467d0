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
from .interconnect import Interconnection
from .lft import SpecData, _reshape, _take, inv_small, lft
from .requirements import SS, GainSpec, PoleSpec, pole_values

Spec = GainSpec | PoleSpec | DelaySpec

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

#: Points per decade of the default frequency grid.
POINTS_PER_DECADE = 20
# Peaks refined per requirement (models whose grid value is within _REFINE_REL of the max).
_REFINE_MAX = 12
_REFINE_REL = 0.05
_FINE = 4  # the peak search grid is _FINE times denser than the grid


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


def weight_frequency(w: SS | None, omega: FloatArray, size: int) -> ComplexArray:
    """W(jw) (F, size, size) of state-space weight matrices (identity if ``None``)."""
    if w is None:
        return np.broadcast_to(np.eye(size, dtype=complex), (omega.size, size, size))
    A, B, C, D = w
    g = np.broadcast_to(D, (omega.size, *D.shape)).astype(complex)
    if A.shape[0]:
        s = 1j * omega
        g = g + C @ np.linalg.solve(s[:, None, None] * np.eye(A.shape[0]) - A,
                                    np.broadcast_to(B, (omega.size, *B.shape)))
    return g


def default_omega(net: Interconnection, specs: Sequence[Spec],
                  points_per_decade: int = POINTS_PER_DECADE) -> FloatArray:
    """Log grid [rad/s] spanning three decades beyond the fixed dynamics and weights.

    ``points_per_decade`` from 1e-3 times the slowest to 1e3 times the fastest non-zero pole
    of the fixed components, weights and initial blocks, plus one point per decade for three
    more decades below.
    """
    mags: list[float] = []
    for c in net.components:
        if c.tau > 0:
            mags.append(1.0 / c.tau)
        for j in range(c.n_models):
            if c.A.shape[1]:
                mags.extend(np.abs(np.linalg.eigvals(c.A[j])).tolist())
    for s in specs:
        if isinstance(s, GainSpec):
            for w in (s.w_in, s.w_out):
                if w is not None and w[0].shape[0]:
                    mags.extend(np.abs(np.linalg.eigvals(w[0])).tolist())
    for b in net.blocks:
        a = np.asarray(b.matrices(b.initial)[0], dtype=float)
        if a.size:
            mags.extend(np.abs(np.linalg.eigvals(a)).tolist())
    # integrators (|p| ~ 0 up to rounding) set no scale
    top = max([m for m in mags if math.isfinite(m)], default=1.0)
    pos = [m for m in mags if m > 1e-6 * max(top, 1.0) and math.isfinite(m)]
    lo, hi = (min(pos), max(pos)) if pos else (1.0, 1.0)
    lo, hi = lo * 1e-3, hi * 1e3
    n = max(int(math.ceil(np.log10(hi / lo) * points_per_decade)), 16)
    # three sparse decades further down catch low-frequency plateaus (e.g. ||S/S_des|| at DC)
    return np.r_[lo * np.array([1e-3, 1e-2, 1e-1]), np.geomspace(lo, hi, n)]


def _numba_backend() -> bool:
    from ..kernels.backend import resolve_backend

    return resolve_backend(None) == "numba"


def _kernels() -> Any:
    """Return the compiled kernels of :mod:`.siso` (imported on first use: it imports numba)."""
    from . import siso

    return siso


def _flat(d: SpecData, shape: tuple[int, ...]) -> tuple[tuple[ComplexArray, ...], bool]:
    """Return a scalar spec's fixed data as arrays of ``shape`` for :mod:`.siso`, and has_l."""
    has_l = d[3] is not None and d[4] is not None
    z = np.zeros(shape, dtype=complex)
    return tuple(z if a is None else np.ascontiguousarray(a).reshape(shape)
                 for a in d), has_l


def _smax(T: ComplexArray) -> FloatArray:
    if T.shape[-1] == 1 and T.shape[-2] == 1:
        return np.asarray(np.abs(T[..., 0, 0]), dtype=float)
    if T.shape[-1] == 1 or T.shape[-2] == 1:
        return np.asarray(np.sqrt(np.sum(np.abs(T) ** 2, axis=(-2, -1))), dtype=float)
    if T.shape[-1] == 2 or T.shape[-2] == 2:  # closed form: largest eigenvalue of the 2x2 Gram
        G = T.conj().swapaxes(-1, -2) @ T if T.shape[-1] == 2 else T @ T.conj().swapaxes(-1, -2)
        a, d = G[..., 0, 0].real, G[..., 1, 1].real
        b2 = np.abs(G[..., 0, 1]) ** 2
        return np.asarray(np.sqrt(0.5 * (a + d) + np.sqrt(0.25 * (a - d) ** 2 + b2)),
                          dtype=float)
    return np.asarray(np.linalg.svd(T, compute_uv=False)[..., 0], dtype=float)


class Engine:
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
                 omega: FloatArray | None = None, eps: float = 1e-7,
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
        self._delay = {i: Engine(net, [cast(DelaySpec, s).sensitivity], self.omega, eps,
                                 self.models)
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

    # ------------------------------------------------------------------ fixed data
    def _data(self, models: NDArray[np.intp], omega: FloatArray, ks: Sequence[int] | None = None
              ) -> tuple[list[SpecData], ComplexArray]:
        """Per gain spec (all, or number ``ks``) its :data:`SpecData`, and the shared Eu.

        At (local model, frequency) pairs ``models``, ``omega``.
        """
        Qw, Qu, Ew, Eu = self.net.frequency(self.models[models], omega)
        out = []
        for k in range(len(self.gain_idx)) if ks is None else ks:
            out.append(self._spec_data(k, models, omega, Qw, Qu, Ew))
        return out, Eu

    def _spec_data(self, k: int, models: NDArray[np.intp], omega: FloatArray,
                   Qw: ComplexArray, Qu: ComplexArray, Ew: ComplexArray) -> SpecData:
        # an identity weight or a unit scale is skipped: for finite data X @ I and X * 1.0
        # are X bit for bit, so the values do not depend on how a weight-free spec is written
        s = cast(GainSpec, self.specs[self.gain_idx[k]])
        cols = list(s.w_cols)
        Wo = None if s.w_out is None else weight_frequency(s.w_out, omega, s.rows.shape[0])
        Wi = None if s.w_in is None else weight_frequency(s.w_in, omega, len(cols))

        def weigh(a: NDArray[Any], right: bool) -> ComplexArray:
            if Wo is not None:
                a = Wo @ a
            if right and Wi is not None:
                a = a @ Wi
            return cast(ComplexArray, a * s.scale if s.scale != 1.0 else a)

        Zw = weigh(s.rows @ Qw[:, :, cols], True)
        Zu = weigh(s.rows @ Qu, False)
        Yw = Ew[:, :, cols] if Wi is None else Ew[:, :, cols] @ Wi
        lam = self._lam[k]
        if lam is None:
            return Zw, Zu, Yw, None, None
        Zl = weigh(lam[0] if Wo is not None else
                   np.repeat(lam[0][None].astype(complex), omega.size, axis=0), False)
        Z0 = weigh(lam[1][self.models[models]][:, :, cols].astype(complex), True)
        return Zw, Zu, Yw, Zl, Z0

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

    def _kfreq(self, x: FloatArray, omega: FloatArray) -> ComplexArray:
        """Return K(j omega) (F, nu, ne) as :meth:`.Interconnection.k_frequency` does.

        Compiled for a scalar first-order block (:func:`.siso.k_scalar`, bit for bit).
        """
        if not self._kscalar:
            return self.net.k_frequency(x, omega)
        key = x.tobytes()
        if self._kkey[0] != key:
            self._kkey = (key, self.net.scalar_first_order(x))
        abd = cast(tuple[float, float, float], self._kkey[1])
        return cast(ComplexArray, _kernels().k_scalar(omega, *abd).reshape(-1, 1, 1))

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
                if refine and self._siso:
                    cands.append((k, *siso.candidates(sv, _REFINE_REL, _REFINE_MAX)))
                elif refine:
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

    def _pairs_sigma(self, x: FloatArray, ks: NDArray[np.intp], mods: NDArray[np.intp],
                     omega: FloatArray
                     ) -> tuple[FloatArray, list[tuple[SpecData, ComplexArray, int]]]:
        """sigma_max of gain spec ``ks[c]`` on local model ``mods[c]`` at ``omega[c]``.

        Also returns where every pair's fixed data is, reused by :meth:`gradient`: the batch
        (SpecData, Eu) of its spec and its row in it (:func:`_pair_data` takes it out).
        """
        Qw, Qu, Ew, Eu = self.net.frequency(self.models[mods], omega)
        K = self._kfreq(x, omega)
        if self._siso:
            siso = _kernels()
        else:
            Minv = inv_small(self._eye_e - Eu @ K)
        out = np.empty(omega.size)
        where: list[tuple[SpecData, ComplexArray, int]] = [None] * omega.size  # type: ignore
        for k in np.unique(ks).tolist():
            sel = ks == k
            d = self._spec_data(k, mods[sel], omega[sel], Qw[sel], Qu[sel], Ew[sel])
            Eus = Eu[sel]
            if self._siso:
                n = int(np.count_nonzero(sel))
                d1, has_l = _flat(d, (n,))
                out[sel] = np.abs(siso.lft_flat(K[sel].reshape(n), Eus.reshape(n), *d1, has_l))
            else:
                out[sel] = _smax(lft(d, K[sel], Minv[sel]))
            for n, c in enumerate(np.flatnonzero(sel).tolist()):
                where[c] = (d, Eus, n)
        return np.where(np.isfinite(out), out, -np.inf), where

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

    def _candidates(self, k: int, sv: FloatArray, vals: FloatArray
                    ) -> tuple[int, NDArray[np.intp], NDArray[np.intp], FloatArray]:
        """Near-active local maxima of gain spec ``k``: (k, models, grid indices, values).

        Every local maximum of the grid (any model) within ``_REFINE_REL`` of the largest
        value is a candidate (at most ``_REFINE_MAX``): at a nonsmooth optimum two peaks are
        often equal (e.g. a low-frequency plateau and a resonance), and refining only the grid
        maximum would let the optimiser hide the other one between samples.
        """
        top = float(np.max(vals))
        if not np.isfinite(top):
            e = np.zeros(0, dtype=np.intp)
            return k, e, e, np.zeros(0)
        left = np.concatenate([np.full((sv.shape[0], 1), -np.inf), sv[:, :-1]], axis=1)
        right = np.concatenate([sv[:, 1:], np.full((sv.shape[0], 1), -np.inf)], axis=1)
        peak = (sv >= left) & (sv >= right) & (sv >= (1.0 - _REFINE_REL) * top)
        jj, kk = np.nonzero(peak)
        order = np.argsort(-sv[jj, kk], kind="stable")[:_REFINE_MAX]
        return k, jj[order], kk[order], sv[jj[order], kk[order]]

    def _refine(self, x: FloatArray,
                cands: list[tuple[int, NDArray[np.intp], NDArray[np.intp], FloatArray]],
                values: FloatArray, peaks: FloatArray) -> None:
        """Refine the candidate peaks of every spec at once.

        Around each candidate the precomputed grid ``_FINE`` times denser is searched over the
        two neighbouring intervals, then one parabolic step in log omega through the best fine
        sample and its neighbours is evaluated exactly; the best value seen is kept (a sampled
        value is a lower bound of the norm).
        """
        sizes = [c[1].size for c in cands]
        if not sum(sizes):
            return
        ks = np.concatenate([np.full(n, c[0], dtype=np.intp) for c, n in zip(cands, sizes,
                                                                            strict=True)])
        mods = np.concatenate([c[1] for c in cands])
        kk = np.concatenate([c[2] for c in cands])
        best = np.concatenate([c[3] for c in cands])
        Ff = self.fine.size
        offs = np.arange(-_FINE, _FINE + 1)
        idx = np.clip(_FINE * kk[:, None] + offs[None, :], 0, Ff - 1)  # (c, S)
        if self._siso:
            best, bestw, fsrc, up, ok = self._fine_siso(x, cands, sizes, mods, kk, idx, best)
        else:
            best, bestw, fsrc, up, ok = self._fine(x, cands, sizes, mods, kk, idx, best)
        psrc: dict[int, tuple[SpecData, ComplexArray, int]] = {}
        if np.any(ok):
            fp = np.full(ks.size, -np.inf)
            okc = np.flatnonzero(ok)
            fp[okc], pdata = self._pairs_sigma(x, ks[okc], mods[okc], np.exp(up[okc]))
            better = fp > best
            best = np.where(better, fp, best)
            bestw = np.where(better, up, bestw)
            psrc = {c: pdata[n] for n, c in enumerate(okc.tolist()) if better[c]}
        gi = np.array(self.gain_idx)[ks]
        # every refined peak (a spec and model may have several): the pieces of the max
        self.pieces = (gi, mods.copy(), best.copy(), np.exp(bestw))
        # per (spec, model) the first candidate of the largest value above the grid's
        top: dict[tuple[int, int], tuple[float, int]] = {}
        for c, (i, j, v) in enumerate(zip(gi.tolist(), mods.tolist(), best.tolist(),
                                          strict=True)):
            t = top.get((i, j))
            if v > (float(values[i, j]) if t is None else t[0]):
                top[i, j] = (v, c)
        for (i, j), (v, c) in top.items():
            values[i, j] = v
            peaks[i, j] = float(np.exp(bestw[c]))
            self._src[i, j] = (("pair", *psrc[c]) if c in psrc else
                               ("fine", int(ks[c]), j, int(fsrc[c])))

    def _fine(self, x: FloatArray, cands: list[tuple[int, NDArray[np.intp], NDArray[np.intp],
                                                     FloatArray]],
              sizes: list[int], mods: NDArray[np.intp], kk: NDArray[np.intp],
              idx: NDArray[np.intp], best: FloatArray) -> tuple[FloatArray, ...]:
        """Fine search and parabolic vertex of :meth:`_refine` (numpy).

        Returns the best value, its log frequency, its fine index (-1: the grid), the vertex
        of the parabola and where it is a maximum, per candidate.
        """
        Ff = self.fine.size
        offs = np.arange(-_FINE, _FINE + 1)
        S = offs.size
        # K at the fine frequencies used (sorted, each once: the same values as one call each)
        mark = np.zeros(Ff, dtype=bool)
        mark[idx.ravel()] = True
        uniq = np.flatnonzero(mark)
        Kf = self.net.k_frequency(x, self.fine[uniq])[(np.cumsum(mark) - 1)[idx]]
        f = np.empty(idx.shape)
        start = 0
        for cand, n in zip(cands, sizes, strict=True):  # the candidates of one spec at a time
            if not n:
                continue
            sel = slice(start, start + n)
            start += n
            m, ii = mods[sel][:, None], idx[sel]
            Kc = Kf[sel]
            d = _take(self._fgrid[cand[0]], m, ii)
            Eu = self._fEu[m, ii]
            f[sel] = _smax(lft(d, Kc, inv_small(self._eye_e - Eu @ Kc)))
        f = np.where(np.isfinite(f), f, -np.inf)
        rows = np.arange(idx.shape[0])
        jb = np.argmax(f, axis=1)
        lf = self._logfine
        better = f[rows, jb] > best
        best = np.where(better, f[rows, jb], best)
        bestw = np.where(better, lf[idx[rows, jb]], np.log(self.omega[kk]))
        # where each best value was computed: -1 the coarse grid, else the fine index
        fsrc = np.where(better, idx[rows, jb], -1)
        jc = np.clip(jb, 1, S - 2)
        y0, y1, y2 = f[rows, jc - 1], f[rows, jc], f[rows, jc + 1]
        l0, l1, l2 = lf[idx[rows, jc - 1]], lf[idx[rows, jc]], lf[idx[rows, jc + 1]]
        # vertex of the parabola through three (possibly unevenly spaced) points
        d1, d2 = (y1 - y0) / np.where(l1 > l0, l1 - l0, 1.0), (y2 - y1) / np.where(
            l2 > l1, l2 - l1, 1.0)
        curv = (d2 - d1) / np.where(l2 > l0, l2 - l0, 1.0)
        ok = (curv < 0) & np.isfinite(curv) & (l2 > l1) & (l1 > l0)
        up = np.where(ok, 0.5 * (l0 + l1) - d1 / np.where(ok, 2 * curv, -1.0), l1)
        up = np.clip(up, l0, l2)
        return best, bestw, fsrc, up, ok

    def _fine_siso(self, x: FloatArray, cands: list[tuple[int, NDArray[np.intp],
                                                          NDArray[np.intp], FloatArray]],
                   sizes: list[int], mods: NDArray[np.intp], kk: NDArray[np.intp],
                   idx: NDArray[np.intp], best: FloatArray) -> tuple[FloatArray, ...]:
        """:meth:`_fine` with the compiled kernels of :mod:`.siso` (the same numbers)."""
        siso = _kernels()
        Kf = self._kfreq(x, self.fine).reshape(-1)[idx] if self._kscalar else None
        if Kf is None:
            mark = np.zeros(self.fine.size, dtype=bool)
            mark[idx.ravel()] = True
            Kf = self.net.k_frequency(x, self.fine[np.flatnonzero(mark)]).reshape(-1)[
                (np.cumsum(mark) - 1)[idx]]
        fEu = self._fEu.reshape(self._fEu.shape[0], -1)
        T = np.empty(idx.shape, dtype=complex)
        start = 0
        for cand, n in zip(cands, sizes, strict=True):  # the candidates of one spec at a time
            if n:
                sel = slice(start, start + n)
                start += n
                d2, has_l = self._fgrid2[cand[0]]
                T[sel] = siso.lft_gather(Kf[sel], mods[sel], idx[sel], fEu, *d2, has_l)
        out: tuple[FloatArray, ...] = siso.parabola(np.abs(T), best, idx, self._logfine,
                                                    self.logw[kk])
        return out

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
