"""Named-signal interconnection of fixed components and tunable blocks, as an LFT.

Signals are named the python-control way (``control.interconnect``): every input of every
component is driven by the signal of the same name, which is the output of exactly one
component or an external input. The tunable blocks K = diag(K_1, ..., K_N) are pulled out, so
each model j is an LFT: the fixed part P_j maps (w, u) -> (q, e), where w are the external
inputs (and the disturbances injected at analysis points), u the blocks' outputs, e the blocks'
inputs and q every named signal (fixed outputs, block outputs, external inputs); u = K e closes
the loop. Requirements select rows of q and columns of w.

An *analysis point* on a signal p adds a disturbance d_p that every consumer of p receives on
top of p (p' = p + d_p). The transfer d_p -> p' is the sensitivity S at the point and
d_p -> -p the complementary sensitivity T = I - S (negative-feedback convention, as MATLAB's
getSensitivity / getCompSensitivity).

Everything here is plain numpy, computed once per problem: P_j as state-space matrices stacked
over models (delays as Padé), P_j(j omega) on any (model, frequency) pairs (delays exact), and
the block-diagonal K(x) from a parameter vector.

Example
-------
>>> import control
>>> from overact_pin.structured.blocks import PI
>>> G = control.tf([1.0], [1.0, 1.0], inputs="u", outputs="y")
>>> err = control.summing_junction(["r", "-y"], "e")
>>> net = Interconnection([G, err], [PI("K", "e", "u")], inputs=["r"], points=["y"])
>>> net.w_names, net.n_models
(('r', 'd:y'), 1)
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from ..exceptions import InvalidInput, UnknownName
from .blocks import TunableBlock
from .models import FixedMatrices, fixed_component

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


def _unknown(name: str, valid: Sequence[str], what: str) -> UnknownName:
    near = difflib.get_close_matches(name, list(valid), n=3)
    hint = f" (did you mean {', '.join(repr(n) for n in near)}?)" if near else ""
    return UnknownName(f"{what}: unknown signal {name!r}{hint}; the signals are "
                       f"{sorted(valid)}", name=name, valid=sorted(valid))


def _blockdiag(mats: Sequence[NDArray[Any]], rows: int, cols: int,
               dtype: Any = float) -> NDArray[Any]:
    """Block-diagonal matrix of 2-D ``mats`` (each (r_i, c_i)), shape (rows, cols)."""
    out = np.zeros((rows, cols), dtype=dtype)
    r = c = 0
    for m in mats:
        out[r:r + m.shape[0], c:c + m.shape[1]] = m
        r, c = r + m.shape[0], c + m.shape[1]
    return out


class Interconnection:
    """The LFT form of a named-signal block diagram over a set of models.

    Parameters
    ----------
    fixed
        Fixed components: python-control systems, :class:`~.models.ModelSet` s,
        :class:`~.models.Delay` s.
    blocks
        Tunable blocks.
    inputs
        Names of the external input signals (consumed but produced by no component).
    points
        Signals that are analysis points (loop-opening / injection sites).
    certify
        Use the denser certification grid of every :class:`~.models.ModelSet`.

    Attributes
    ----------
    n_models
        Number M of models (every varying component has M or 1).
    q_names, w_names, e_names, u_names
        Names of the signal vector q, of w (external inputs then ``"d:p"`` per point), of the
        blocks' inputs e and outputs u.
    param_names, lower, upper, initial
        The concatenated parameters of the blocks, (p,).
    """

    def __init__(self, fixed: Sequence[Any], blocks: Sequence[TunableBlock], *,
                 inputs: Sequence[str] = (), points: Sequence[str] = (),
                 certify: bool = False) -> None:
        comps: list[FixedMatrices] = [fixed_component(f, i, certify) for i, f in enumerate(fixed)]
        self.components = comps
        self.blocks = list(blocks)
        if not self.blocks:
            raise InvalidInput("no tunable block: give at least one TunableBlock", name="blocks",
                               value=blocks)
        names = [b.name for b in self.blocks]
        if len(set(names)) != len(names):
            raise InvalidInput(f"block names {names} repeat a name", name="blocks", value=names)
        sizes = {c.n_models for c in comps} - {1}
        if len(sizes) > 1:
            raise InvalidInput(f"the model sets have {sorted(sizes)} models, expected the same "
                               "number in every ModelSet (dimension mismatch)", name="models",
                               value=sorted(sizes))
        self.n_models = sizes.pop() if sizes else 1
        # --- signals: q = [fixed outputs; block outputs; external inputs and point disturbances]
        producers: dict[str, str] = {}
        yf = [s for c in comps for s in c.outputs]
        u = [s for b in self.blocks for s in b.outputs]
        for who, sigs in [(c.name, c.outputs) for c in comps] + [(b.name, b.outputs)
                                                                 for b in self.blocks]:
            for s in sigs:
                if s in producers:
                    raise InvalidInput(f"signal {s!r} is an output of both {producers[s]!r} and "
                                       f"{who!r}, expected one producer per signal", name=s,
                                       value=(producers[s], who))
                producers[s] = who
        ext = list(inputs)
        for s in ext:
            if s in producers:
                raise InvalidInput(f"external input {s!r} is also an output of {producers[s]!r}",
                                   name=s, value=producers[s])
        if len(set(ext)) != len(ext):
            raise InvalidInput(f"inputs {ext} repeat a name", name="inputs", value=ext)
        valid = list(producers) + ext
        pts = list(points)
        for p in pts:
            if p not in valid:
                raise _unknown(p, valid, "points")
        self.w_names = tuple(ext + [f"d:{p}" for p in pts])
        self.points = tuple(pts)
        self.yf_names, self.u_names = tuple(yf), tuple(u)
        self.q_names = tuple(yf + u + list(self.w_names))
        self.e_names = tuple(s for b in self.blocks for s in b.inputs)
        nyf, nu, nw = len(yf), len(u), len(self.w_names)
        nq = nyf + nu + nw
        col = {s: i for i, s in enumerate(self.q_names)}

        def drive(sig: str, who: str) -> FloatArray:
            if sig not in col or sig.startswith("d:"):
                raise _unknown(sig, valid, f"input of {who!r}")
            row = np.zeros(nq)
            row[col[sig]] = 1.0
            if sig in pts:
                row[col[f"d:{sig}"]] = 1.0
            return row

        hf = [drive(s, c.name) for c in comps for s in c.inputs]
        hk = [drive(s, b.name) for b in self.blocks for s in b.inputs]
        Hf = np.array(hf).reshape(-1, nq)
        Hk = np.array(hk).reshape(-1, nq)
        sl_y, sl_u, sl_w = slice(0, nyf), slice(nyf, nyf + nu), slice(nyf + nu, nq)
        self._H = (Hf[:, sl_y], Hf[:, sl_u], Hf[:, sl_w], Hk[:, sl_y], Hk[:, sl_u], Hk[:, sl_w])
        self._col = col
        self._nyf, self._nu, self._nw, self._nq = nyf, nu, nw, nq
        self._ne = len(self.e_names)
        self._build_state_space()
        self.has_delay = any(c.tau > 0 for c in comps)
        # --- parameters
        self.param_names = tuple(n for b in self.blocks for n in b.param_names)
        if len(set(self.param_names)) != len(self.param_names):
            raise InvalidInput("two blocks give the same parameter name", name="blocks",
                               value=self.param_names)
        self.lower = np.concatenate([b.lower for b in self.blocks])
        self.upper = np.concatenate([b.upper for b in self.blocks])
        self.initial = np.concatenate([b.initial for b in self.blocks])
        offs = np.cumsum([0] + [b.n_params for b in self.blocks])
        self.param_slices = [slice(int(a), int(b))
                             for a, b in zip(offs[:-1], offs[1:], strict=True)]
        e_off = np.cumsum([0] + [len(b.inputs) for b in self.blocks])
        u_off = np.cumsum([0] + [len(b.outputs) for b in self.blocks])
        self._eslices = [slice(int(a), int(b)) for a, b in zip(e_off[:-1], e_off[1:],
                                                              strict=True)]
        self._uslices = [slice(int(a), int(b)) for a, b in zip(u_off[:-1], u_off[1:],
                                                              strict=True)]
        self.n_k_states = int(sum(b.n_states for b in self.blocks))
        self._jac_key = b""
        self._jac: list[tuple[Any, ...]] = []
        # (A, Bu, Ce, Deu) of a subset of models, gathered once per subset (closed_loop)
        self._Bwu: FloatArray | None = None  # [Bw Bu], the right-hand side of frequency()
        self._loop_parts: dict[bytes, tuple[FloatArray, ...]] = {}

    # ------------------------------------------------------------------ signal rows
    def row(self, signal: str, what: str) -> FloatArray:
        """Row of q (nq,) giving ``signal`` as produced (at a point: p, without d_p).

        ``"-name"`` negates; a ``"d:p"`` name selects the disturbance itself.
        """
        sign = -1.0 if signal.startswith("-") else 1.0
        sig = signal[1:] if signal.startswith("-") else signal
        if sig not in self._col:
            raise _unknown(sig, [s for s in self._col if not s.startswith("d:")], what)
        r = np.zeros(self._nq)
        r[self._col[sig]] = sign
        return r

    def point_rows(self, point: str, what: str) -> tuple[FloatArray, FloatArray, int]:
        """Rows of p' = p + d_p and of -p, and the w index of d_p, for the point ``point``."""
        if point not in self.points:
            raise _unknown(point, list(self.points), f"{what} (analysis points)")
        p = self.row(point, what)
        d = self.row(f"d:{point}", what)
        return p + d, -p, self.w_names.index(f"d:{point}")

    def w_index(self, signal: str, what: str) -> int:
        """Index of an external input (or ``"d:p"``) in w."""
        if signal not in self.w_names:
            raise _unknown(signal, list(self.w_names), f"{what} (external inputs)")
        return self.w_names.index(signal)

    # ------------------------------------------------------------------ state space of P
    def _build_state_space(self) -> None:
        comps, M = self.components, self.n_models
        Hff, HfK, Hfw, HKf, HKK, HKw = self._H
        nx = sum(c.A.shape[1] for c in comps)
        nyf, nuf = self._nyf, Hff.shape[0]

        def stack(k: int, shape: tuple[int, int]) -> FloatArray:
            out = np.zeros((M, *shape))
            for j in range(M):
                out[j] = _blockdiag([getattr(c, "ABCD"[k])[min(j, c.n_models - 1)]
                                     for c in comps], *shape)
            return out

        A = stack(0, (nx, nx))
        B = stack(1, (nx, nuf))
        C = stack(2, (nyf, nx))
        D = stack(3, (nyf, nuf))
        Mloop = np.eye(nyf) - D @ Hff
        cond = np.linalg.cond(Mloop) if nyf else np.zeros(M)
        if np.any(~np.isfinite(cond)) or np.any(cond > 1e12):
            raise InvalidInput("the fixed components form an algebraic loop that is not "
                               "well posed (I - D H singular), e.g. a feedthrough loop with "
                               "gain 1", name="systems", value=float(np.max(cond)))
        L = np.linalg.inv(Mloop) if nyf else np.zeros((M, 0, 0))
        LC, LDu, LDw = L @ C, L @ D @ HfK, L @ D @ Hfw
        self.A = A + B @ Hff @ LC
        self.Bu = B @ (Hff @ LDu + HfK)
        self.Bw = B @ (Hff @ LDw + Hfw)
        nu, nw = self._nu, self._nw
        # q = [yf; u; w] = Cq x + Dqw w + Dqu u
        self.Cq = np.concatenate([LC, np.zeros((M, nu + nw, nx))], axis=1)
        self.Dqu = np.concatenate([LDu, np.broadcast_to(np.eye(nu), (M, nu, nu)),
                                   np.zeros((M, nw, nu))], axis=1)
        self.Dqw = np.concatenate([LDw, np.zeros((M, nu, nw)),
                                   np.broadcast_to(np.eye(nw), (M, nw, nw))], axis=1)
        # e = HKf yf + HKK u + HKw w
        self.Ce = HKf @ LC
        self.Deu = HKf @ LDu + HKK
        self.Dew = HKf @ LDw + HKw
        self.n_x = nx

    # ------------------------------------------------------------------ frequency responses
    def frequency(self, models: NDArray[np.intp], omega: FloatArray
                  ) -> tuple[ComplexArray, ComplexArray, ComplexArray, ComplexArray]:
        """P at the (model, frequency) pairs: (Qw (k, nq, nw), Qu (k, nq, nu), Ew, Eu).

        Delays are exact (e^{-j omega tau}); the rest is C (j omega - A)^{-1} B + D per
        component, then the fixed algebraic interconnection.
        """
        k = omega.size
        s = 1j * omega
        if not self.has_delay:  # one solve with P's state space
            nw = self._nw
            if self._Bwu is None:
                self._Bwu = np.concatenate([self.Bw, self.Bu], axis=2)
            rhs = self._Bwu[models]
            X = (np.linalg.solve(s[:, None, None] * np.eye(self.n_x) - self.A[models], rhs)
                 if self.n_x else rhs.astype(complex))
            Q = self.Cq[models] @ X
            E = self.Ce[models] @ X
            out = (Q[..., :nw] + self.Dqw[models], Q[..., nw:] + self.Dqu[models],
                   E[..., :nw] + self.Dew[models], E[..., nw:] + self.Deu[models])
            return cast(tuple[ComplexArray, ComplexArray, ComplexArray, ComplexArray],
                        tuple(np.asarray(a, dtype=complex) for a in out))
        Hff, HfK, Hfw, HKf, HKK, HKw = self._H
        nyf, nuf = self._nyf, Hff.shape[0]
        G = np.zeros((k, nyf, nuf), dtype=complex)
        r = c = 0
        for comp in self.components:
            ll, m = len(comp.outputs), len(comp.inputs)
            if comp.tau > 0.0:
                g = np.exp(-s * comp.tau)[:, None, None] * np.eye(ll)
            else:
                j = np.minimum(models, comp.n_models - 1)
                n = comp.A.shape[1]
                g = np.broadcast_to(comp.D[j], (k, ll, m)).astype(complex)
                if n:
                    X = np.linalg.solve(s[:, None, None] * np.eye(n) - comp.A[j], comp.B[j])
                    g = g + comp.C[j] @ X
            G[:, r:r + ll, c:c + m] = g
            r, c = r + ll, c + m
        rhs = G @ np.concatenate([Hfw, HfK], axis=1)
        Y = np.linalg.solve(np.eye(nyf) - G @ Hff, rhs) if nyf else rhs
        nw, nu = self._nw, self._nu
        Yw, Yu = Y[..., :nw], Y[..., nw:]
        Qw = np.concatenate([Yw, np.zeros((k, nu, nw)),
                             np.broadcast_to(np.eye(nw), (k, nw, nw))], axis=1)
        Qu = np.concatenate([Yu, np.broadcast_to(np.eye(nu), (k, nu, nu)),
                             np.zeros((k, nw, nu))], axis=1)
        Ew = np.asarray(HKf @ Yw + HKw, dtype=complex)
        Eu = np.asarray(HKf @ Yu + HKK, dtype=complex)
        return np.asarray(Qw, dtype=complex), np.asarray(Qu, dtype=complex), Ew, Eu

    def as_block_inputs(self, rows: FloatArray) -> tuple[FloatArray, FloatArray] | None:
        """Write the outputs ``rows @ q`` as ``Lam e + D0 w`` exactly, if they can be.

        When every output is a constant combination of the blocks' inputs e plus a direct
        term of w (rows @ Cq = Lam Ce and rows @ Dqu = Lam Deu on every model), the closed
        loop is ``Lam (I - Eu K)^-1 Ew + D0``, which has no cancellation where the loop gain
        is large (the sensitivity at a point at low frequency), unlike the LFT
        ``Qw + Qu K (I - Eu K)^-1 Ew``. Returns ``(Lam (nz, ne), D0 (M, nz, nw))`` (entries of
        D0 at rounding level set to 0), or ``None`` (also with delays).
        """
        if self.has_delay or not self._ne:
            return None
        R = np.concatenate([rows @ self.Cq, rows @ self.Dqu], axis=2)  # (M, nz, nx + nu)
        E = np.concatenate([self.Ce, self.Deu], axis=2)  # (M, ne, nx + nu)
        lam = R[0] @ np.linalg.pinv(E[0])
        scale = max(float(np.abs(R).max()), 1.0)
        if float(np.abs(R - lam @ E).max()) > 1e-12 * scale:
            return None
        D0 = rows @ self.Dqw - lam @ self.Dew
        D0[np.abs(D0) < 1e-12 * max(float(np.abs(rows @ self.Dqw).max()), 1.0)] = 0.0
        return lam, D0

    # ------------------------------------------------------------------ the blocks
    def k_matrices(self, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray,
                                                 FloatArray]:
        """Block-diagonal (Ak, Bk, Ck, Dk) of the tunable blocks at ``x`` (p,)."""
        mats = [b.matrices(x[sl]) for b, sl in zip(self.blocks, self.param_slices, strict=True)]
        if len(mats) == 1:  # one block: its own matrices (the block diagonal of one)
            return cast(tuple[FloatArray, FloatArray, FloatArray, FloatArray],
                        tuple(np.array(m, dtype=float) for m in mats[0]))
        nk, ne, nu = self.n_k_states, self._ne, self._nu
        return (_blockdiag([m[0] for m in mats], nk, nk), _blockdiag([m[1] for m in mats], nk,
                                                                      ne),
                _blockdiag([m[2] for m in mats], nu, nk), _blockdiag([m[3] for m in mats], nu,
                                                                      ne))

    def k_frequency(self, x: FloatArray, omega: FloatArray) -> ComplexArray:
        """K(j omega) (F, nu, ne) at ``x``."""
        s = 1j * omega
        out = np.zeros((omega.size, self._nu, self._ne), dtype=complex)
        for b, ps, es, us in zip(self.blocks, self.param_slices, self._eslices, self._uslices,
                                 strict=True):
            a, bb, c, d = (np.asarray(m, dtype=float) for m in b.matrices(x[ps]))
            g = np.broadcast_to(d, (omega.size, *d.shape)).astype(complex)
            if a.shape[0]:
                if a.shape[0] == 1:  # a PI / first-order block: (jw - a)^-1 elementwise
                    g = g + (c @ bb) / (s[:, None, None] - a[0, 0])
                else:
                    g = g + c @ np.linalg.solve(s[:, None, None] * np.eye(a.shape[0]) - a,
                                                np.broadcast_to(bb, (omega.size, *bb.shape)))
            if len(self.blocks) == 1:
                return np.asarray(g, dtype=complex)
            out[:, us, es] = g
        return out

    def scalar_first_order(self, x: FloatArray) -> tuple[float, float, float] | None:
        """Return (a, c b, d) of K(s) = d + c b / (s - a) for a scalar first-order block.

        The numbers :meth:`k_frequency` computes K(j omega) from; ``None`` unless the only
        block is scalar and first order.
        """
        if len(self.blocks) != 1 or self._nu != 1 or self._ne != 1 or self.n_k_states != 1:
            return None
        a, bb, c, d = (np.asarray(m, dtype=float) for m in self.blocks[0].matrices(x))
        return float(a[0, 0]), float((c @ bb)[0, 0]), float(d[0, 0])

    def k_gradient(self, x: FloatArray, omega: float) -> ComplexArray:
        """dK(j omega)/dx (p, nu, ne) at one frequency."""
        s = 1j * omega
        key = x.tobytes()
        if self._jac_key != key:
            self._jac = [b.jacobian(x[ps]) for b, ps in zip(self.blocks, self.param_slices,
                                                              strict=True)]
            self._jac_key = key
        out = np.zeros((x.size, self._nu, self._ne), dtype=complex)
        for b, ps, es, us, jac in zip(self.blocks, self.param_slices, self._eslices,
                                      self._uslices, self._jac, strict=True):
            a, bb, c, _ = (np.asarray(m, dtype=float) for m in b.matrices(x[ps]))
            dA, dB, dC, dD = jac
            g = dD.astype(complex)
            n = a.shape[0]
            if n:
                R = np.linalg.inv(s * np.eye(n) - a)
                X, Y = R @ bb, c @ R
                g = g + dC @ X + Y @ dA @ X + Y @ dB
            out[ps, us, es] = g
        return out

    # ------------------------------------------------------------------ closed loop
    def loop_parts(self, models: NDArray[np.intp]) -> tuple[FloatArray, ...]:
        """Return (A, Bu, Ce, Deu) of P on ``models``, gathered once per subset of models."""
        key = np.asarray(models, dtype=np.intp).tobytes()
        parts = self._loop_parts.get(key)
        if parts is None:
            parts = (self.A[models], self.Bu[models], self.Ce[models], self.Deu[models])
            if len(self._loop_parts) < 16:
                self._loop_parts[key] = parts
        return parts

    def closed_loop(self, x: FloatArray, w_cols: Sequence[int] | None = None,
                    rows: FloatArray | None = None, models: NDArray[np.intp] | None = None
                    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Closed-loop state space (A, B, C, D), stacked over models, at ``x``.

        Inputs are the columns ``w_cols`` of w, outputs ``rows @ q`` (rows (nz, nq)); with
        neither, only A is meaningful (B, C, D are empty). States: P's then the blocks'.

        Raises
        ------
        InvalidInput
            If the loop through the blocks' feedthrough is not well posed (I - Dk Deu singular).
        """
        Ak, Bk, Ck, Dk = self.k_matrices(x)
        idx = np.arange(self.n_models) if models is None else models
        A, Bu, Ce, Deu = self.loop_parts(idx)
        nu = self._nu
        W = np.eye(nu) - Dk @ Deu  # (m, nu, nu)
        R = np.linalg.inv(W)
        RDk = R @ Dk
        top = np.concatenate([A + Bu @ RDk @ Ce, Bu @ R @ Ck], axis=2)
        bot = np.concatenate([Bk @ (Ce + Deu @ RDk @ Ce), Ak + Bk @ Deu @ R @ Ck], axis=2)
        Acl = np.concatenate([top, bot], axis=1)
        m = len(idx)
        if w_cols is None or rows is None:
            return Acl, np.zeros((m, Acl.shape[1], 0)), np.zeros((m, 0, Acl.shape[1])), \
                np.zeros((m, 0, 0))
        cols = list(w_cols)
        Bw, Dew = self.Bw[idx][:, :, cols], self.Dew[idx][:, :, cols]
        Cq, Dqu, Dqw = rows @ self.Cq[idx], rows @ self.Dqu[idx], rows @ self.Dqw[idx][:, :, cols]
        Bcl = np.concatenate([Bw + Bu @ RDk @ Dew, Bk @ (Dew + Deu @ RDk @ Dew)], axis=1)
        Ccl = np.concatenate([Cq + Dqu @ RDk @ Ce, Dqu @ R @ Ck], axis=2)
        Dcl = Dqw + Dqu @ RDk @ Dew
        return Acl, Bcl, Ccl, Dcl


__all__ = ["Interconnection"]
