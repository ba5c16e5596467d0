"""Sampling the requirements' closed loops on the frequency grid and refining their peaks.

:class:`Sampler` is the part of :class:`~.engine.Engine` that computes sampled values: the
fixed data of every gain requirement at (model, frequency) pairs (the parts of the closed loop
that do not depend on the parameters, weights folded in), K(j omega), and the peak search of
:meth:`Sampler._refine`: every near-worst local maximum of the grid searched on a grid
``_FINE`` times denser, then one parabolic step in log omega evaluated exactly. For scalar
loops with the numba backend the elementwise steps run in the compiled kernels of
:mod:`.siso` (the numpy path's numbers, bit for bit).

Example
-------
See :class:`~.engine.Engine` (this class has no constructor of its own).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from .grid import Spec, weight_frequency
from .interconnect import Interconnection
from .lft import SpecData, _take, inv_small, lft
from .requirements import GainSpec

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]
#: A candidate peak list of one gain spec: (spec number, models, grid indices, values).
Candidates = tuple[int, NDArray[np.intp], NDArray[np.intp], FloatArray]

# Peaks refined per requirement (models whose grid value is within _REFINE_REL of the max).
_REFINE_MAX = 12
_REFINE_REL = 0.05
_FINE = 4  # the peak search grid is _FINE times denser than the grid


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


class Sampler:
    """Sampled closed loops and the peak search of :class:`~.engine.Engine` (module doc)."""

    net: Interconnection
    specs: list[Spec]
    models: NDArray[np.intp]
    omega: FloatArray
    logw: FloatArray
    fine: FloatArray
    gain_idx: list[int]
    pieces: tuple[NDArray[np.intp], NDArray[np.intp], FloatArray, FloatArray]
    _lam: list[tuple[FloatArray, FloatArray] | None]
    _siso: bool
    _kscalar: bool
    _kkey: tuple[bytes, tuple[float, float, float] | None]
    _fgrid: list[SpecData]
    _fEu: ComplexArray
    _fgrid2: list[tuple[tuple[ComplexArray, ...], bool]]
    _logfine: FloatArray
    _eye_e: FloatArray
    _src: dict[tuple[int, int], tuple[object, ...]]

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

    def _candidates(self, k: int, sv: FloatArray, vals: FloatArray
                    ) -> tuple[int, NDArray[np.intp], NDArray[np.intp], FloatArray]:
        """Near-active local maxima of gain spec ``k``: (k, models, grid indices, values).

        Every local maximum of the grid (any model) within ``_REFINE_REL`` of the largest
        value is a candidate (at most ``_REFINE_MAX``): at a nonsmooth optimum two peaks are
        often equal (e.g. a low-frequency plateau and a resonance), and refining only the grid
        maximum would let the optimiser hide the other one between samples.
        """
        if self._siso:
            return (k, *_kernels().candidates(sv, _REFINE_REL, _REFINE_MAX))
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


__all__ = ["Candidates", "Sampler"]
