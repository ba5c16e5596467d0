"""tune_structured against brute force, the paper's synthesize_pi, exact norms; bad problems."""

from __future__ import annotations

import control
import numpy as np
import pytest
from _bisection import bisection_norm
from scipy.optimize import minimize

from overact_pin.exceptions import InfeasibleSpecification, InvalidInput, UnknownName
from overact_pin.hinf.reference import synthesize_pi_reference
from overact_pin.structured import (
    PI,
    ComplementarySensitivity,
    Delay,
    Gain,
    Margins,
    ModelSet,
    Sensitivity,
    WeightedGain,
    tune_structured,
)
from overact_pin.structured.paper import gains, synthesize_pi_structured

XI, WD, T1, T2, TMAX = 0.7, 3.0, 10.0, 10.0, 1.2


def s_des():
    s = control.tf("s")
    return s**2 / (s**2 + 2 * XI * WD * s + WD**2)


# ----------------------------------------------------------------------------- brute force
def brute_values(kp, ki, w):
    """gamma = ||S/S_des|| and ||T|| for PI gains (arrays) by direct evaluation on j w."""
    s = 1j * w
    chi = s**3 + T2 * s**2 + T1 * kp[:, None] * s + T1 * ki[:, None]
    gam = np.abs((s + T2) * (s**2 + 2 * XI * WD * s + WD**2) / chi).max(axis=1)
    gam = np.maximum(gam, T2 * WD**2 / (T1 * ki))  # the DC limit of S/S_des
    tt = np.abs(T1 * (kp[:, None] * s + ki[:, None]) / chi).max(axis=1)
    stable = (kp > 0) & (ki > 0) & (T2 * kp > ki)  # Routh
    return np.where(stable, gam, np.inf), np.where(stable, tt, np.inf)


def test_two_parameters_against_brute_force():
    res = tune_structured([control.tf([T1], [1.0, T2, 0.0], inputs="u", outputs="y"),
                           control.summing_junction(["r", "-y"], "e"), PI("K", "e", "u")],
                          [Sensitivity("y", max_gain=s_des()),
                           ComplementarySensitivity("y", bound=TMAX, hard=True)],
                          inputs=["r"], points=["y"], n_starts=2, rng=1)
    w = np.logspace(-3, 3, 3000)
    kp, ki = np.meshgrid(np.logspace(-1, 2, 50), np.logspace(-1.5, 2.5, 50), indexing="ij")
    gam, tt = brute_values(kp.ravel(), ki.ravel(), w)
    gam = np.where(tt <= TMAX, gam, np.inf)
    i = int(np.argmin(gam))

    def penalised(z):
        g, t = brute_values(np.array([np.exp(z[0])]), np.array([np.exp(z[1])]), w)
        return g[0] + 1e4 * max(0.0, t[0] - TMAX)

    pol = minimize(penalised, np.log([kp.ravel()[i], ki.ravel()[i]]), method="Nelder-Mead",
                   options={"xatol": 1e-9, "fatol": 1e-12, "maxfev": 2000})
    best = min(pol.fun, gam[i])
    assert res.feasible and res.value("T at y") <= 1.0
    assert res.soft_value == pytest.approx(best, rel=1e-3)
    assert res.soft_value >= best * (1 - 1e-3)  # no better than the optimum (certified)
    np.testing.assert_allclose(list(res.parameters.values()), np.exp(pol.x), rtol=2e-2)


# ----------------------------------------------------------------------------- the paper
PAPER_CASES = [((10.0, 10.0), (10.0, 10.0), 0.66),
               pytest.param((10.0, 10.0), (10.0, 10.0), 0.8, marks=pytest.mark.slow),
               ((8.0, 12.0), (8.0, 12.0), 0.66),
               pytest.param((8.0, 12.0), (12.0, 16.0), 0.66, marks=pytest.mark.slow)]


@pytest.fixture(scope="module")
def box_a():
    return synthesize_pi_structured((8.0, 12.0), (8.0, 12.0), 0.66)


@pytest.mark.parametrize(("t1b", "t2b", "c"), PAPER_CASES)
def test_paper_problem_gives_synthesize_pi_gains(t1b, t2b, c, box_a):
    ours = box_a if (t1b, t2b, c) == ((8.0, 12.0), (8.0, 12.0), 0.66) else \
        synthesize_pi_structured(t1b, t2b, c)
    ref = synthesize_pi_reference(t1b, t2b, c)
    assert ours.feasible and ref.feasible
    np.testing.assert_allclose(gains(ours), [ref.kp, ref.ki], rtol=1e-3)
    assert ours.soft_value == pytest.approx(ref.gamma_perf, rel=1e-5)
    assert ours.value("coupling") / c == pytest.approx(ref.gamma_coupling, rel=1e-4)


def test_reported_norms_are_exact(box_a):
    """Every certified value against an independent closed form + bisection (1e-6)."""
    kp, ki = gains(box_a)
    assert len(box_a.model_labels) == 49
    for j, lab in enumerate(box_a.model_labels):
        t1, t2 = lab["t1"], lab["t2"]
        chi = [1.0, t2, t1 * kp, t1 * ki]
        perf = control.ss(control.tf(np.polymul([1.0, t2], [1.0, 2 * XI * WD, WD**2]), chi))
        tc = control.ss(control.tf([t2, t1 * kp, t1 * ki], chi))
        assert box_a.values[0, j] == pytest.approx(bisection_norm(perf.A, perf.B, perf.C,
                                                                  perf.D), rel=1e-6)
        assert box_a.values[1, j] == pytest.approx(0.66 * bisection_norm(tc.A, tc.B, tc.C,
                                                                         tc.D), rel=1e-6)
    assert box_a.values[0].max() == box_a.soft_value
    assert box_a.worst_model[1] == int(np.argmax(box_a.values[1]))


# ----------------------------------------------------------------------------- bad problems
def loop_systems(block):
    return [control.tf([1.0], [1.0, -1.0], inputs="u", outputs="y"),
            control.summing_junction(["r", "-y"], "e"), block]


def test_no_start_stabilises():
    k = Gain("K", "e", "u", initial=[[0.2]], lower=0.0, upper=0.5)  # pole at 1 - k >= 0.5
    with pytest.raises(InfeasibleSpecification, match="no start stabilises") as err:
        tune_structured(loop_systems(k), [Sensitivity("y")], inputs=["r"], points=["y"],
                        n_starts=2)
    assert err.value.best == pytest.approx(0.5, abs=1e-6)


def test_hard_requirement_that_cannot_be_met():
    # ||S|| >= 1 at high frequency for a strictly proper loop: ||S||_inf <= 0.9 is impossible
    with pytest.raises(InfeasibleSpecification, match="hard requirements not met") as err:
        tune_structured(loop_systems(Gain("K", "e", "u", initial=[[3.0]])),
                        [Sensitivity("y", bound=0.9, hard=True), WeightedGain("r", "u")],
                        inputs=["r"], points=["y"], n_starts=1, max_iter=30)
    assert err.value.best >= 1.0 / 0.9 * (1 - 1e-9)
    assert err.value.result.feasible is False


def test_unknown_requirement_signal_names_the_item():
    with pytest.raises(UnknownName, match=r"gain r -> yy: unknown signal 'yy'"):
        tune_structured(loop_systems(PI("K", "e", "u")), [WeightedGain("r", "yy")],
                        inputs=["r"])


@pytest.mark.parametrize(("kwargs", "match"), [
    (dict(n_starts=0), r"n_starts = 0"), (dict(workers=0), r"workers = 0"),
    (dict(rng="x"), r"rng = 'x'"), (dict(margin=0.7), r"margin = 0.7"),
    (dict(omega=[1.0, -2.0]), r"omega must be"),
    (dict(starts=[[1.0, 2.0]]), r"starts\[0\] = \[1.0, 2.0\], expected 1 finite values"),
    (dict(starts=[[np.nan]]), r"starts\[0\] = \[nan\], expected 1 finite"),
    (dict(polish="bfgs"), r"polish = 'bfgs', expected 'bundle' or 'full'"),
    (dict(points_per_decade=0), r"points_per_decade = 0"),
])
def test_invalid_settings(kwargs, match):
    with pytest.raises(InvalidInput, match=match):
        tune_structured(loop_systems(Gain("K", "e", "u", initial=[[3.0]])), [Sensitivity("y")],
                        inputs=["r"], points=["y"], **kwargs)


def test_given_starts_run_after_the_initial_values():
    systems, reqs = small_problem()
    x1 = np.array([0.3, 0.05])
    res = tune_structured(systems, reqs, inputs=["r"], points=["y"], n_starts=1, starts=[x1])
    assert res.start_values.shape[0] == 2  # the start count grows to hold every given start
    with pytest.raises(InvalidInput, match=r"starts\[0\] = \[-1.0, 0.05\] is outside"):
        tune_structured(systems, reqs, inputs=["r"], points=["y"], starts=[[-1.0, 0.05]])
    assert res.history[1][0] == pytest.approx(tune_structured(
        [*systems[:2], PI("K", "e", "u", kp=0.3, ki=0.05)], reqs, inputs=["r"],
        points=["y"], n_starts=1).history[0][0], rel=1e-12)


# ----------------------------------------------------------------------------- determinism
def small_problem():
    plants = ModelSet([control.tf([k], [1.0, 2.0, 0.0], inputs="u", outputs="y")
                       for k in (2.0, 3.0)])
    return ([plants, control.summing_junction(["r", "-y"], "e"), PI("K", "e", "u")],
            [Sensitivity("y", max_gain=control.tf([2.0, 0.0], [1.0, 1.0])),
             ComplementarySensitivity("y", bound=1.3, hard=True)])


def test_same_seed_same_result_for_any_worker_count():
    systems, reqs = small_problem()
    a = tune_structured(systems, reqs, inputs=["r"], points=["y"], n_starts=3, rng=5)
    b = tune_structured(systems, reqs, inputs=["r"], points=["y"], n_starts=3,
                        rng=np.random.default_rng(5), workers=2)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.values, b.values)
    assert a.feasible and len(a.history) == 4  # 3 starts + the polish of the best


def test_both_polishes_reach_the_same_optimum():
    """The bundle-only polish (default) and BFGS restarts + bundle agree (certified values)."""
    systems, reqs = small_problem()
    out = {p: tune_structured(systems, reqs, inputs=["r"], points=["y"], n_starts=2, rng=3,
                              polish=p) for p in ("bundle", "full")}
    assert all(r.feasible for r in out.values())
    assert out["bundle"].soft_value == pytest.approx(out["full"].soft_value, rel=1e-6)


def test_result_blocks_and_plot():
    systems, reqs = small_problem()
    res = tune_structured(systems, reqs, inputs=["r"], points=["y"], n_starts=1)
    k = res.blocks["K"]
    assert isinstance(k, control.StateSpace) and k.input_labels == ["e"]
    kp, ki = res.parameters["K.kp"], res.parameters["K.ki"]
    assert complex(k(2j)) == pytest.approx(kp + ki / 2j)
    assert res.optimised_values.shape == (2, 2) and res.values.shape == (2, 2)
    fig = res.plot()
    assert len(fig.axes) == 2 and all(len(ax.lines) >= 3 for ax in fig.axes)


# ----------------------------------------------------------------------------- delays
def test_delay_in_the_loop_is_frequency_exact():
    """A PI on 1/(s+1) with a 0.3 s delay: the certified margin value uses e^{-j w tau}."""
    tau = 0.3
    systems = [control.tf([1.0], [1.0, 1.0], inputs="ud", outputs="y"),
               Delay(tau, "u", "ud"), control.summing_junction(["r", "-y"], "e"),
               PI("K", "e", "u", kp=0.5, ki=0.5)]
    res = tune_structured(systems, [Sensitivity("u", bound=1.6, hard=True),
                                    Margins("u", disk_margin=0.6)],
                          inputs=["r"], points=["u"], n_starts=1)
    kp, ki = res.parameters["K.kp"], res.parameters["K.ki"]
    w = np.logspace(-3, 3, 400001)
    L = (kp + ki / (1j * w)) * np.exp(-1j * w * tau) / (1j * w + 1.0)
    S = 1.0 / (1.0 + L)
    assert res.values[0, 0] == pytest.approx(np.abs(S).max() / 1.6, rel=1e-6)
    assert res.values[1, 0] == pytest.approx(0.6 * np.abs(S - 0.5).max(), rel=1e-6)
    assert np.isfinite(res.cross_check[0, 0])  # the Padé loop's Hamiltonian norm, alongside
    assert res.cross_check[0, 0] == pytest.approx(res.values[0, 0], rel=1e-3)


# ----------------------------------------------------------------------------- spawned workers
SCRIPT = '''
import control
from overact_pin.structured import PI, Sensitivity, tune_structured

def run():
    G = control.tf([10.0], [1.0, 10.0, 0.0], inputs="u", outputs="y")
    res = tune_structured([G, control.summing_junction(["r", "-y"], "e"), PI("K", "e", "u")],
                          [Sensitivity("y")], inputs=["r"], points=["y"], n_starts=2,
                          workers=2, mp_context="spawn")
    print("feasible", res.feasible)

{call}
'''


@pytest.mark.slow
@pytest.mark.parametrize("guarded", [True, False])
def test_spawned_workers_need_the_main_guard(tmp_path, guarded):
    import os
    import subprocess
    import sys

    call = 'if __name__ == "__main__":\n    run()' if guarded else "run()"
    script = tmp_path / "user_script.py"
    script.write_text(SCRIPT.format(call=call))
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         timeout=600, env=os.environ.copy(), cwd=tmp_path, check=False)
    if guarded:
        assert out.returncode == 0 and "feasible True" in out.stdout, out.stderr
    else:
        assert out.returncode != 0
        assert "if __name__ == \"__main__\":" in out.stderr and "InvalidInput" in out.stderr
        assert out.stderr.count("Traceback") == 1, out.stderr


def test_stability_gradient_stays_inside_the_bounds():
    # a filter time constant at its lower bound: a central difference could step to tf <= 0
    # (no filter, 1/tf = inf); next to a bound the difference is one-sided
    from overact_pin.structured import PID
    from overact_pin.structured.engine import Engine
    from overact_pin.structured.interconnect import Interconnection

    G = control.tf([10.0], [1.0, 10.0, 0.0], inputs="u", outputs="y")
    net = Interconnection([G, control.summing_junction(["r", "-y"], "e")],
                          [PID("K", "e", "u", kp=1.0, ki=1.0, kd=0.1, tf=0.01,
                               tune_filter=True)], inputs=["r"], points=["y"])
    eng = Engine(net, [Sensitivity("y").compile(net)])
    x = np.array([1.0, 1.0, 0.1, net.lower[3]])
    a, g = eng.alpha_gradient(x)
    assert np.isfinite(a) and np.all(np.isfinite(g))
    h = 1e-6
    xp = x.copy()
    xp[3] += h
    assert g[3] == pytest.approx((eng.alpha_gradient(xp)[0] - a) / h, rel=1e-9)


@pytest.mark.slow
def test_pid_with_a_tuned_filter_on_the_paper_problem():
    """The filter runs to its lower bound (it only costs phase); with the default bound
    (tf / 100) the design is certified, where tf >= 1e-6 s made the exact norms disagree."""
    from overact_pin.structured import PID
    from overact_pin.structured.paper import pi_problem

    systems, reqs, kw = pi_problem((8.0, 12.0), (8.0, 12.0), 0.66)
    block = PID("K", "e", "u", kp=3.5, ki=4.5, kd=0.05, tf=0.1, tune_filter=True)
    res = tune_structured([systems[0], systems[1], block], reqs, n_starts=2, **kw)
    assert res.feasible and res.parameters["K.tf"] == pytest.approx(1e-3, rel=1e-9)
    assert res.soft_value < 0.5 * 3.0167  # well below the PI's gamma
