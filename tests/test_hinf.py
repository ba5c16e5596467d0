"""Tests of overact_pin.hinf: robust structured H-infinity PI / PID design (spec §6, paper §5)."""

from __future__ import annotations

import json

import matplotlib

matplotlib.use("Agg")

import control  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from overact_pin import hinf  # noqa: E402
from overact_pin.exceptions import (  # noqa: E402
    InfeasibleSpecification,
    InvalidInput,
    UnknownName,
)
from overact_pin.hinf import PIDesign, evaluate_design, reference, synthesize_pi  # noqa: E402
from overact_pin.hinf.design import _design_from  # noqa: E402
from overact_pin.hinf.structure import ControllerStructure  # noqa: E402

XI, WD = 0.7, 3.0
# Assumed boxes for the paper's numbers (the paper does not print its identified box): an
# allocator of static gain t1/t2 ~ 1 and time constant 1/t2 ~ 0.1 s, +-20 %; and the same t1
# range with a faster allocator (t2 in [12, 16]), on which the paper's K meets c_max = 0.66.
BOX_A = ((8.0, 12.0), (8.0, 12.0))
BOX_B = ((8.0, 12.0), (12.0, 16.0))
C_PAPER = 0.66


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def design_a() -> PIDesign:
    return synthesize_pi(*BOX_A, C_PAPER)


@pytest.fixture(scope="module")
def design_pid() -> PIDesign:
    return synthesize_pi(*BOX_A, C_PAPER, structure="pid")


# ----------------------------------------------------------------------------- independent code
def char_poly(kp, ki, t1, t2):
    """s^3 + t2 s^2 + t1 kp s + t1 ki, written out again here."""
    return [1.0, t2, t1 * kp, t1 * ki]


def brute_force(t1, t2, c_max, kp_grid, ki_grid, w):
    """Best worst-case gamma over a (kp, ki) grid by direct evaluation on j w; Routh stability."""
    s = 1j * w
    kp, ki = np.meshgrid(kp_grid, ki_grid, indexing="ij")
    kp, ki = kp.ravel(), ki.ravel()
    best = (np.inf, None, None)
    num_perf = np.abs((s + t2) * (s**2 + 2 * XI * WD * s + WD**2))
    for lo in range(0, kp.size, 256):
        a, b = kp[lo:lo + 256, None], ki[lo:lo + 256, None]
        den = s**3 + t2 * s**2 + t1 * a * s + t1 * b
        gam = (num_perf / np.abs(den)).max(axis=1)
        tc = (np.abs(t2 * s**2 + t1 * a * s + t1 * b) / np.abs(den)).max(axis=1)
        ok = (a[:, 0] > 0) & (b[:, 0] > 0) & (t2 * a[:, 0] > b[:, 0]) & (tc < 1.0 / c_max)
        if ok.any():
            i = int(np.argmin(np.where(ok, gam, np.inf)))
            if gam[i] < best[0]:
                best = (float(gam[i]), float(a[i, 0]), float(b[i, 0]))
    return best


def independent_norms(design: PIDesign, t1: float, t2: float):
    """(gamma, ||T_c||, stable) of one model, built from the controller with python-control."""
    G = control.tf([t1], [1.0, t2, 0.0])
    K = design.controller
    poles = control.feedback(G * K, 1).poles()
    stable = bool(np.all(poles.real < 0))
    S = control.feedback(control.tf([1.0], [1.0]), G * K)
    perf = control.minreal(S * control.tf([1.0, 2 * XI * WD, WD**2], [1.0, 0.0, 0.0]),
                           verbose=False)
    tc = control.minreal((t1 * K + control.tf([t2, 0.0], [1.0]))
                         / (control.tf([1.0, t2, 0.0], [1.0]) + t1 * K), verbose=False)
    if not stable:
        return np.inf, np.inf, False
    return (control.norm(perf, "inf", tol=1e-10, method="slycot"),
            control.norm(tc, "inf", tol=1e-10, method="slycot"), True)


# ----------------------------------------------------------------------------- optimality
@pytest.mark.parametrize("c_max", [0.66, 0.8])  # 0.66: constraint inactive, 0.8: active
def test_single_plant_matches_brute_force(c_max):
    t1 = t2 = 10.0
    d = synthesize_pi((t1, t1), (t2, t2), c_max)
    assert d.models.shape == (1, 2)
    w = np.logspace(-4, 4, 4000)
    g0, kp0, ki0 = brute_force(t1, t2, c_max, np.logspace(-1, 2, 70), np.logspace(-1.5, 2.5, 70),
                               w)
    g1, _, _ = brute_force(t1, t2, c_max, np.linspace(0.9 * kp0, 1.1 * kp0, 60),
                           np.linspace(0.9 * ki0, 1.1 * ki0, 60), w)
    assert g1 <= g0
    assert d.gamma_perf == pytest.approx(g1, rel=5e-3)
    assert d.gamma_coupling < 1.0 / c_max


def test_constraint_is_active_when_it_binds():
    d = synthesize_pi((10.0, 10.0), (10.0, 10.0), 0.8)
    # The coupling constraint binds: the design sits at the default safety margin of 1e-4.
    assert d.coupling_margin_rel == pytest.approx(1e-4, abs=1e-5)
    assert d.coupling_margin > 0


def test_backoff_when_the_exact_check_finds_a_violation(monkeypatch):
    """The reference: an optimistic sampled ||T_c|| (0.5 % low) is caught and corrected."""
    peaks, design_from = hinf._Family.peaks, hinf._design_from
    checks = []

    def optimistic(self, gains):
        gam, tau = peaks(self, gains)
        return gam, tau * 0.995

    def counted(*args):
        checks.append(design_from(*args))
        return checks[-1]

    monkeypatch.setattr(hinf._Family, "peaks", optimistic)
    monkeypatch.setattr(reference, "_design_from", counted)  # where the reference looks
    d = reference.synthesize_pi_reference((10.0, 10.0), (10.0, 10.0), 0.8)
    assert len(checks) >= 2
    assert checks[0].gamma_coupling > 1 / 0.8  # the first solution violated the exact check
    assert d.feasible and d.gamma_coupling <= (1 - 0.5e-4) / 0.8


def test_hinf_norm_guards_against_wrong_slycot_results():
    # A stable system for which slycot's ab13dd (tol <= 1e-8) returns the feedthrough 1.0.
    sys = control.tf([1, 205.2, 1053, 2649, 1800], [1, 201, 1.491e4, 1.108e5, 1.845e5])
    w = np.logspace(-3, 4, 200001)
    dense = np.abs(sys(1j * w)).max()
    value = hinf._hinf_norm(sys, "S/S_des", lower=dense * (1 - 1e-9))
    assert value == pytest.approx(dense, rel=1e-6)
    assert value > 1.2


# ----------------------------------------------------------------------------- exact norms
@pytest.mark.parametrize("which", ["pi", "pid"])
def test_norms_agree_with_control_norm(which, design_a, design_pid):
    d = design_a if which == "pi" else design_pid
    for (t1, t2), g, tau in zip(d.models[::4], d.gamma_perf_models[::4],
                                d.gamma_coupling_models[::4], strict=True):
        ge, te, stable = independent_norms(d, t1, t2)
        assert stable
        assert g == pytest.approx(ge, rel=1e-4)
        assert tau == pytest.approx(te, rel=1e-4)
    i, j = np.argmax(d.gamma_perf_models), np.argmax(d.gamma_coupling_models)
    assert d.gamma_perf == d.gamma_perf_models[i]
    assert d.worst_perf_model == tuple(d.models[i])
    assert d.gamma_coupling == d.gamma_coupling_models[j]
    assert d.worst_coupling_model == tuple(d.models[j])


def test_sampled_peaks_match_slycot():
    """The vectorised evaluation (grid + peak refinement) is accurate, not just the final check."""
    models = hinf._model_grid(*BOX_A, (3, 3))
    fam = hinf._Family(hinf.ControllerStructure.pi(), models, XI, WD,
                       hinf.default_frequencies(BOX_A[1], WD))
    gains = np.array([[6.56, 13.74], [3.5, 4.5], [1.0, 0.3], [20.0, 60.0]])
    gam, tau = fam.peaks(gains)
    assert np.all(fam.stability(gains) < 0)
    for c, (kp, ki) in enumerate(gains):
        for m, (t1, t2) in enumerate(models):
            perf, tc = hinf.closed_loop_transfers(hinf.ControllerStructure.pi(), [kp, ki], t1, t2)
            assert gam[c, m] == pytest.approx(control.norm(perf, "inf", tol=1e-10), rel=1e-7)
            assert tau[c, m] == pytest.approx(control.norm(tc, "inf", tol=1e-10), rel=1e-7)


def test_stable_on_grid_and_constraint_on_denser_grid(design_a):
    d = design_a
    assert d.feasible and d.stable
    assert np.all(d.pole_real_max < 0)
    assert d.coupling_margin > 0 and np.all(d.gamma_coupling_models < d.coupling_bound)
    dense = hinf._model_grid(*BOX_A, (11, 11))
    for t1, t2 in dense:
        assert np.roots(char_poly(d.kp, d.ki, t1, t2)).real.max() < 0
        tc = control.tf([t2, t1 * d.kp, t1 * d.ki], char_poly(d.kp, d.ki, t1, t2))
        assert control.norm(tc, "inf", tol=1e-10, method="slycot") < 1.0 / C_PAPER
    # Routh conditions of the PI at the worst vertex
    assert d.kp > 0 and d.ki > 0 and BOX_A[1][0] * d.kp > d.ki
    assert d.vertex_poles.shape == (4, 3) and np.all(d.vertex_poles.real < 0)


def test_pid_is_at_least_as_good_as_pi(design_a, design_pid):
    d = design_pid
    assert d.structure == "pid" and d.kd > 0 and d.n_f == pytest.approx(120.0)
    assert d.feasible and d.stable and d.vertex_poles.shape == (4, 4)
    # K = kp + ki/s + kd s/(1 + s/n_f)
    s = 2.0j
    K = d.controller(s)
    assert K == pytest.approx(d.kp + d.ki / s + d.kd * s / (1 + s / d.n_f), rel=1e-12)
    # the PI is the PID with kd = 0, so the PID optimum cannot be worse
    assert d.gamma_perf <= design_a.gamma_perf * (1 + 1e-3)


def test_evaluate_design_detects_instability():
    unstable = evaluate_design([1.0, 20.0], (10.0, 10.0), (10.0, 10.0), 0.5)  # t2 kp < ki
    assert not unstable.feasible and not unstable.stable
    assert unstable.gamma_perf == np.inf and unstable.gamma_coupling == np.inf
    stable = evaluate_design([1.0, 9.9], (10.0, 10.0), (10.0, 10.0), 0.5)  # t2 kp > ki
    assert stable.stable


# ----------------------------------------------------------------------------- specifications
def test_gamma_max_infeasible_reports_best_value(design_a):
    with pytest.raises(InfeasibleSpecification, match=r"gamma_max = 2 cannot be met") as err:
        synthesize_pi(*BOX_A, C_PAPER, gamma_max=2.0)
    assert err.value.requirement == "gamma_max"
    assert err.value.best == pytest.approx(design_a.gamma_perf, rel=1e-6)
    with pytest.raises(InfeasibleSpecification, match=r">= 1"):
        synthesize_pi(*BOX_A, C_PAPER, gamma_max=0.9)


def test_gamma_max_met():
    d = synthesize_pi((10.0, 10.0), (10.0, 10.0), 0.66, gamma_max=1.5)
    assert d.feasible and d.gamma_perf <= 1.5 and d.gamma_max == 1.5


@pytest.mark.parametrize("c_max", [0.0, 0.99])
def test_coupling_alone_always_satisfiable(c_max):
    d = synthesize_pi((10.0, 10.0), (10.0, 10.0), c_max)
    assert d.feasible and d.gamma_coupling < d.coupling_bound
    if c_max == 0.0:
        assert d.coupling_bound == np.inf
    else:  # small gains with ki / kp -> 0: ||T_c|| - 1 ~ ki / (t2 kp) + t1 kp / t2^2
        assert d.ki / (10.0 * d.kp) < 1.0 / c_max - 1.0


BAD = [
    (dict(t1_bounds=(12.0, 8.0)), InvalidInput, r"t1_bounds = \(12, 8\): lower bound > upper"),
    (dict(t1_bounds=(-1.0, 8.0)), InvalidInput, r"t1_bounds = \(-1, 8\): the lower bound must"),
    (dict(t2_bounds=(0.0, 8.0)), InvalidInput, r"t2_bounds = \(0, 8\).*> 0"),
    (dict(t2_bounds=(1.0, 2.0, 3.0)), InvalidInput, r"t2_bounds has shape \(3,\), expected \(2,\)"),
    (dict(t1_bounds=(np.nan, 8.0)), InvalidInput, r"t1_bounds contains non-finite"),
    (dict(c_max=1.0), InvalidInput, r"c_max = 1.0, expected 0 <= c_max < 1"),
    (dict(c_max=1.5), InvalidInput, r"c_max = 1.5, expected 0 <= c_max < 1.*unstable"),
    (dict(c_max=-0.1), InvalidInput, r"c_max = -0.1, expected"),
    (dict(c_max="big"), InvalidInput, r"c_max = 'big' is not a number"),
    (dict(xi=0.0), InvalidInput, r"xi = 0.0, expected a finite value > 0"),
    (dict(xi=-0.7), InvalidInput, r"xi = -0.7, expected a finite value > 0"),
    (dict(wd=0.0), InvalidInput, r"wd = 0.0, expected a finite value > 0"),
    (dict(wd=float("inf")), InvalidInput, r"wd = inf, expected a finite value > 0"),
    (dict(grid=(1, 3)), InvalidInput, r"grid\[0\] = 1, expected an integer >= 2"),
    (dict(grid=3), InvalidInput, r"grid = 3, expected a pair"),
    (dict(gamma_max=-1.0), InvalidInput, r"gamma_max = -1.0, expected a finite value > 0"),
    (dict(structure="pd"), UnknownName, r"structure = 'pd' is not one of \['pi', 'pid'\]"),
    (dict(n_f=0.0, structure="pid"), InvalidInput, r"n_f = 0.0, expected a finite value > 0"),
    (dict(rng="seed"), InvalidInput, r"rng = 'seed', expected an int seed"),
    (dict(margin=0.7), InvalidInput, r"margin = 0.7, expected 0 < margin < 0.5"),
    (dict(margin=0.0), InvalidInput, r"margin = 0.0, expected 0 < margin < 0.5"),
]


@pytest.mark.parametrize(("kwargs", "error", "match"), BAD)
def test_invalid_input(kwargs, error, match):
    args = dict(t1_bounds=BOX_A[0], t2_bounds=BOX_A[1], c_max=C_PAPER)
    args.update(kwargs)
    with pytest.raises(error, match=match):
        synthesize_pi(**args)


# ----------------------------------------------------------------------------- the paper
def test_paper_controller_vs_ours(design_a):
    """The paper's K = 6.56 + 13.74/s on the assumed boxes, against our optimum.

    Recorded values: on BOX_A the paper's K has gamma = 2.036 and ||T_c|| = 1.981 (at t1 = 12,
    t2 = 8), above 1/0.66 = 1.515, so it is not a valid design there; ours meets the constraint
    (gamma = 3.017: the constraint costs performance). On BOX_B the paper's K is feasible with
    gamma = 1.524, ||T_c|| = 1.479, and our optimum (kp ~ 7.0, ki ~ 12.2, close to the paper's
    gains) reaches gamma = 1.477.
    """
    paper_a = evaluate_design(hinf.PAPER_GAINS, *BOX_A, C_PAPER)
    assert paper_a.gamma_perf == pytest.approx(2.036, abs=1e-3)
    assert paper_a.gamma_coupling == pytest.approx(1.981, abs=1e-3)
    assert paper_a.worst_coupling_model == (12.0, 8.0)
    assert not paper_a.feasible
    assert design_a.feasible and design_a.gamma_coupling < 1 / C_PAPER < paper_a.gamma_coupling

    paper_b = evaluate_design(hinf.PAPER_GAINS, *BOX_B, C_PAPER)
    ours_b = synthesize_pi(*BOX_B, C_PAPER)
    assert paper_b.feasible
    assert paper_b.gamma_perf == pytest.approx(1.524, abs=1e-3)
    assert paper_b.gamma_coupling == pytest.approx(1.479, abs=1e-3)
    assert ours_b.feasible and ours_b.gamma_perf <= paper_b.gamma_perf
    assert ours_b.gamma_perf == pytest.approx(1.477, abs=1e-3)


# ----------------------------------------------------------------------------- results
def test_deterministic():
    a = synthesize_pi((9.0, 11.0), (9.0, 11.0), 0.7, rng=3, n_starts=3)
    b = synthesize_pi((9.0, 11.0), (9.0, 11.0), 0.7, rng=np.random.default_rng(3), n_starts=3)
    assert (a.kp, a.ki, a.gamma_perf, a.gamma_coupling) == (b.kp, b.ki, b.gamma_perf,
                                                            b.gamma_coupling)


def test_save_load_to_dict_plot(design_a, tmp_path):
    d = design_a
    path = d.save(tmp_path / "design")
    assert path.name == "design.json" and (tmp_path / "design.npz").exists()
    back = PIDesign.load(tmp_path / "design")
    assert back.kp == d.kp and back.ki == d.ki and back.n_f is None
    assert back.t1_bounds == d.t1_bounds and back.worst_perf_model == d.worst_perf_model
    np.testing.assert_array_equal(back.vertex_poles, d.vertex_poles)
    np.testing.assert_array_equal(back.gamma_coupling_models, d.gamma_coupling_models)
    out = json.loads(json.dumps(d.to_dict()))
    assert out["coupling_margin"] == pytest.approx(1 / C_PAPER - d.gamma_coupling)
    assert out["controller"]["num"] == pytest.approx([d.kp, d.ki])
    assert len(out["vertex_poles"]["real"]) == 4
    assert isinstance(d.controller, control.TransferFunction)
    fig = d.plot()
    assert len(fig.axes) == 2
    for ax in fig.axes:  # the realisations one collection, the worst model and levels lines
        (realisations,) = ax.collections
        assert len(realisations.get_segments()) >= len(d.models) and len(ax.lines) >= 2


def test_wide_box_and_tight_coupling_still_feasible_with_small_gains():
    # a box as a poorly tuned allocator gives it (some directions barely move): the coupling
    # requirement alone is satisfiable for any c_max < 1 (small kp, ki/kp -> 0), at the price
    # of performance; the synthesis must find it rather than report an infeasible spec.
    d = synthesize_pi((0.604, 72.5), (1.343, 101.1), 0.9208)
    assert d.feasible
    assert d.gamma_coupling < 1.0 / 0.9208
    assert d.kp < 0.1 and d.ki < d.kp
    assert np.all(d.pole_real_max < 0)


# ----------------------------------------------------------------------------- the reference
REFERENCE_CASES = [(BOX_A, C_PAPER), (((10.0, 10.0), (10.0, 10.0)), 0.66),
                   pytest.param(((10.0, 10.0), (10.0, 10.0)), 0.8, marks=pytest.mark.slow),
                   pytest.param(BOX_B, C_PAPER, marks=pytest.mark.slow)]


@pytest.mark.parametrize(("box", "c_max"), REFERENCE_CASES)
def test_same_optimum_as_the_dedicated_reference(box, c_max, design_a):
    """synthesize_pi (the general tuner) against the dedicated Nelder-Mead it replaced.

    gamma agrees to 1e-6 and is never worse by more than the sampling accuracy (5e-8); the
    gains agree only to ~1e-3 because gamma is quadratic along the valley of the kink.
    """
    ours = design_a if (box, c_max) == (BOX_A, C_PAPER) else synthesize_pi(*box, c_max)
    ref = reference.synthesize_pi_reference(*box, c_max)
    assert ours.feasible and ref.feasible
    assert ours.gamma_perf == pytest.approx(ref.gamma_perf, rel=1e-6)
    assert ours.gamma_perf <= ref.gamma_perf * (1 + 5e-8)
    np.testing.assert_allclose(ours.gains, ref.gains, rtol=2e-3)
    assert ours.gamma_coupling <= (1 - 0.5e-4) / c_max


def test_reported_norms_equal_the_slycot_check(design_a):
    """The design's norms (the tuner's certification) against slycot's on the same grid."""
    d = design_a
    e = _design_from(ControllerStructure.pi(), d.gains, *BOX_A, C_PAPER, XI, WD, (7, 7), None)
    np.testing.assert_array_equal(d.models, e.models)
    np.testing.assert_allclose(d.gamma_perf_models, e.gamma_perf_models, rtol=1e-8)
    np.testing.assert_allclose(d.gamma_coupling_models, e.gamma_coupling_models, rtol=1e-8)
    np.testing.assert_allclose(d.pole_real_max, e.pole_real_max, rtol=1e-9)
    np.testing.assert_allclose(d.vertex_poles, e.vertex_poles, rtol=1e-12)
