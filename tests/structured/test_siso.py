"""The compiled scalar-loop kernels give numpy's closed loops bit for bit (structured/siso.py)."""

from __future__ import annotations

import numpy as np
import pytest

from overact_pin import hinf
from overact_pin.exceptions import InvalidInput
from overact_pin.structured.engine import Engine
from overact_pin.structured.lft import inv_small, lft
from overact_pin.structured.paper import pi_problem
from overact_pin.structured.problem import StructuredProblem

siso = pytest.importorskip("overact_pin.structured.siso")


def _data(rng, shape):
    """Complex data over 40 decades, with exact zeros and equal magnitudes mixed in."""
    z = (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)) * np.exp(
        rng.uniform(-46.0, 46.0, shape))
    z.flat[::17] = 0.0
    z.flat[5::23] = 1.0 + 0.0j
    return z


def _numpy(K, Eu, d):
    """The numpy path of Engine.evaluate on (..., 1, 1) arrays."""
    with np.errstate(all="ignore"):
        Minv = inv_small(np.eye(1) - Eu[..., None, None] @ K[..., None, None])
        return lft(tuple(None if a is None else a[..., None, None] for a in d),
                   K[..., None, None], Minv)[..., 0, 0]


@pytest.mark.parametrize("has_l", [True, False])
def test_flat_grid_and_gather_kernels_are_numpy_bit_for_bit(has_l):
    rng = np.random.default_rng(3)
    M, F = 7, 301
    K, Eu = _data(rng, (F,)), _data(rng, (M, F))
    d = [_data(rng, (M, F)) for _ in range(5)]
    if not has_l:
        d[3] = d[4] = None
    ref = _numpy(np.broadcast_to(K, (M, F)), Eu, d)
    zero = np.zeros((M, F), dtype=complex)
    args = [zero if a is None else a for a in d]
    np.testing.assert_array_equal(siso.lft_grid(K, Eu, *args, has_l), ref)
    Kb = np.ascontiguousarray(np.broadcast_to(K, (M, F))).ravel()
    flat = siso.lft_flat(Kb, Eu.ravel(), *(a.ravel() for a in args), has_l)
    np.testing.assert_array_equal(flat, ref.ravel())
    mods = rng.integers(0, M, 40)
    idx = rng.integers(0, F, (40, 9))
    np.testing.assert_array_equal(
        siso.lft_gather(np.ascontiguousarray(np.broadcast_to(K, (M, F)))[mods[:, None], idx],
                        mods, idx, Eu, *args, has_l), ref[mods[:, None], idx])
    assert np.isfinite(ref).mean() > 0.9  # the comparison is not one of non-finite values


def _problem():
    systems, reqs, kw = pi_problem((8.0, 12.0), (8.0, 12.0), 0.66)
    return StructuredProblem(systems, reqs, **kw)


def _engines_net():
    return _problem().net


def _engines(monkeypatch):
    prob = _problem()
    out = {}
    for backend in ("numpy", "numba"):
        monkeypatch.setenv("OVERACT_PIN_BACKEND", backend)
        out[backend] = Engine(prob.net, prob.specs, prob.omega)
    assert out["numba"]._siso and not out["numpy"]._siso
    return out


def test_engine_values_peaks_pieces_and_gradients_equal_on_both_backends(monkeypatch):
    eng = _engines(monkeypatch)
    rng = np.random.default_rng(0)
    for x in np.exp(rng.uniform(-1.0, 2.5, (12, 2))):
        ev = {b: e.evaluate(x) for b, e in eng.items()}
        if not ev["numpy"].stable:
            continue
        for field in ("values", "alpha", "peaks"):
            np.testing.assert_array_equal(getattr(ev["numba"], field),
                                          getattr(ev["numpy"], field))
        for a, b in zip(eng["numba"].pieces, eng["numpy"].pieces, strict=True):
            np.testing.assert_array_equal(a, b)
        for i in range(ev["numpy"].values.shape[0]):
            j = int(np.argmax(ev["numpy"].values[i]))
            w = float(ev["numpy"].peaks[i, j])
            np.testing.assert_array_equal(eng["numba"].gradient(x, i, j, w),
                                          eng["numpy"].gradient(x, i, j, w))


def test_synthesize_pi_identical_on_both_backends(monkeypatch):
    out = {}
    for backend in ("numpy", "numba"):
        monkeypatch.setenv("OVERACT_PIN_BACKEND", backend)
        d = hinf.synthesize_pi((9.0, 11.0), (9.0, 11.0), 0.66, grid=(2, 2),
                               validation_grid=(3, 3), n_starts=1)
        out[backend] = (d.kp, d.ki, d.gamma_perf, d.gamma_coupling)
    assert out["numba"] == out["numpy"]



def test_k_scalar_is_k_frequency_bit_for_bit():
    net = _engines_net()
    w = np.geomspace(1e-7, 1e7, 2001)
    for x in ([4.7, 9.9], [1e-3, 1e4], [123.0, 0.0]):
        x = np.asarray(x)
        a, cb, d = net.scalar_first_order(x)
        np.testing.assert_array_equal(siso.k_scalar(w, a, cb, d),
                                      net.k_frequency(x, w).reshape(-1))


def test_candidates_are_the_engines_with_ties_and_plateaus(monkeypatch):
    eng = _engines(monkeypatch)["numpy"]
    rng = np.random.default_rng(1)
    sv = rng.uniform(0.0, 1.0, (9, 60))
    sv[2, 10:14] = sv[4, 30] = sv[7, 0] = sv.max()  # a plateau, ties, a maximum at an edge
    for data in (sv, np.round(sv, 1), np.where(sv > 0.99, np.inf, sv)):
        k, jj, kk, v = eng._candidates(0, data, data.max(axis=1))
        got = siso.candidates(data, 0.05, 12)
        for a, b in zip(got, (jj, kk, v), strict=True):
            np.testing.assert_array_equal(a, b)


def test_loop_matrix_is_closed_loop_bit_for_bit_with_feedthrough():
    import control

    from overact_pin.structured.blocks import PI
    from overact_pin.structured.interconnect import Interconnection
    from overact_pin.structured.models import ModelSet

    plants = ModelSet([control.tf([1.0, b], [1.0, 3.0], inputs="u", outputs="y")
                       for b in (0.5, 1.0, 2.0)])  # biproper: feedthrough u -> y
    lead = control.tf([0.3, 1.0], [1.0, 4.0], inputs="e", outputs="v")  # feedthrough 0.3
    net = Interconnection([plants, control.summing_junction(["r", "-y"], "e"), lead],
                          [PI("K", "v", "u")], inputs=["r"], points=["y"])
    models = np.arange(net.n_models)
    assert np.any(net.Deu)
    for x in ([4.7, 9.9], [1e-3, 1e4], [0.2, 0.0]):
        x = np.asarray(x)
        k = [float(m[0, 0]) for m in net.k_matrices(x)]
        np.testing.assert_array_equal(siso.loop_matrix(*net.loop_parts(models), *k),
                                      net.closed_loop(x)[0])


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_a_subset_engine_is_a_new_engine_on_those_models(monkeypatch, backend):
    monkeypatch.setenv("OVERACT_PIN_BACKEND", backend)
    prob = _problem()
    full = Engine(prob.net, prob.specs, prob.omega)
    models = [0, 4, 5, 8]
    sub, new = full.subset(models), Engine(prob.net, prob.specs, prob.omega, models=models)
    x = np.array([3.5, 4.5])
    a, b = sub.evaluate(x), new.evaluate(x)
    for field in ("values", "alpha", "peaks"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    for p, q in zip(sub.pieces, new.pieces, strict=True):
        np.testing.assert_array_equal(p, q)
    with pytest.raises(InvalidInput):
        full.subset([0, 9])
