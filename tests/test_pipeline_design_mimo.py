"""``[design] method``: the PI per axis tuned on the coupled 2×2 model beside the paper's design.

Checks: the option's validation and its place in the settings hash; the MIMO design's γ
against the small-gain design's on the same coupled model set, and both against an
independent frequency sweep of the 2×2 closed loop built with python-control (the design
takes ~10 s and each pipeline run ~15 s: slow tests); the pipeline
end to end (results.json section, report table and sentence tied to the numbers, resume,
``"mimo"`` driving the headline closed loop) and the CLI flag.
"""

from __future__ import annotations

import dataclasses
import json
import re

import control
import numpy as np
import pytest

from overact_pin import ReproduceConfig
from overact_pin.cli import main
from overact_pin.exceptions import ConfigError
from overact_pin.hinf import synthesize_pi
from overact_pin.pipeline import GAConfig, SuiteConfig, reproduce, summarize
from overact_pin.pipeline.design_mimo import (
    MimoDesign,
    conservatism_sentence,
    coupled_axis_model,
    design_mimo,
)
from overact_pin.pipeline.schema import DesignConfig

#: The seed-0 fast budget's identified box (tests/data/reproduce_seed0.json), c_max widened to
#: make the coupling matter.
BOX = ((106.573, 117.785), (108.478, 122.463), 0.05)


@pytest.mark.parametrize("bad", ["hinf", "MIMO", 3])
def test_bad_method_is_a_config_error(bad):
    with pytest.raises(ConfigError, match="design.method") as e:
        ReproduceConfig.from_mapping({"design": {"method": bad}})
    assert "\n" not in str(e.value)
    if isinstance(bad, str):
        assert repr(bad) in str(e.value) and "'small_gain', 'both', 'mimo'" in str(e.value)


def test_mimo_method_needs_the_pi_structure():
    with pytest.raises(ConfigError, match="structure = 'pi'"):
        DesignConfig(method="both", structure="pid")


def test_settings_hash_covers_the_method():
    hashes = {m: ReproduceConfig(design=DesignConfig(method=m)).settings_hash()
              for m in ("small_gain", "both", "mimo")}
    assert len(set(hashes.values())) == 3


def test_cli_bad_design_method_is_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["reproduce", "--design-method", "robust", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "design.method = 'robust'" in err[0]
    assert not list(tmp_path.iterdir())  # nothing written


def _sweep_gamma(kp, ki, t1b, t2b, c, *, xi=0.7, wd=3.0) -> float:
    """Worst sampled sigma_max(S(jw)) / |S_des(jw)| over the box's vertices and c = ±c_max."""
    w = np.geomspace(1e-2, 1e3, 3000)
    K = control.append(*(control.ss(control.tf([p, i], [1.0, 0.0])) for p, i in zip(
        kp, ki, strict=True)))
    sdes = (1j * w) ** 2 / ((1j * w) ** 2 + 2 * xi * wd * 1j * w + wd**2)
    worst = 0.0
    for t1 in t1b:
        for t2 in t2b:
            for cc in (-c, c):
                G = coupled_axis_model(t1, t2, cc)
                L = G * K
                assert np.all(np.real(control.feedback(L, np.eye(2)).poles()) < 0)
                Lw = np.moveaxis(L.frequency_response(w).frdata, -1, 0)  # (F, 2, 2)
                S = np.linalg.inv(np.eye(2) + Lw)  # (I + G K)^-1
                sv = np.linalg.svd(S, compute_uv=False)[:, 0]
                worst = max(worst, float(np.max(sv / np.abs(sdes))))
    return worst


@pytest.fixture(scope="module")
def designs():
    t1b, t2b, c = BOX
    sg = synthesize_pi(t1b, t2b, c)
    return sg, design_mimo(sg, xi=0.7, wd=3.0)


@pytest.mark.slow
def test_mimo_gamma_is_certified_below_the_small_gain_designs(designs):
    sg, m = designs
    assert (m.small_gain_kp, m.small_gain_ki) == (sg.kp, sg.ki)
    assert m.gamma <= m.gamma_small_gain  # it optimises that, from the small-gain gains
    assert m.conservatism == pytest.approx(m.gamma_small_gain / m.gamma - 1.0)
    # coupling costs the small-gain design performance: its per-axis γ understates the coupled
    assert m.gamma_small_gain > sg.gamma_perf
    # both certified values against an independent sweep of the 2×2 loop (a lower bound that
    # the exact norm exceeds by the grid's resolution only)
    for kp, ki, gamma in ((m.kp, m.ki, m.gamma), ([sg.kp] * 2, [sg.ki] * 2, m.gamma_small_gain)):
        swept = _sweep_gamma(kp, ki, BOX[0], BOX[1], BOX[2])
        assert swept <= gamma * (1 + 1e-9)
        assert swept == pytest.approx(gamma, rel=2e-3)


@pytest.mark.slow
def test_margins_are_per_loop_and_plausible(designs):
    _, m = designs
    for name in ("phase_margin_deg", "delay_margin_s", "crossover_rad_per_s",
                 "sensitivity_peak"):
        assert getattr(m, name).shape == (2, 2)
    assert np.all((m.phase_margin_deg > 30) & (m.phase_margin_deg < 90))
    assert np.all(np.isfinite(m.delay_margin_s) & (m.delay_margin_s > 0))
    assert np.all(m.crossover_rad_per_s > 0)
    assert np.all(m.sensitivity_peak >= 1.0)


@pytest.mark.slow
def test_mimo_design_round_trips(designs, tmp_path):
    _, m = designs
    m.save(tmp_path / "d")
    back = MimoDesign.load(tmp_path / "d")
    for f in dataclasses.fields(m):
        assert np.array_equal(np.asarray(getattr(back, f.name)), np.asarray(getattr(m, f.name)))


def _tiny(method: str) -> ReproduceConfig:
    return ReproduceConfig(suite=SuiteConfig(n_directions=4),
                           ga=GAConfig(generations=1, population=4),
                           design=DesignConfig(method=method))


@pytest.fixture(scope="module")
def both_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("both") / "run"
    return out, reproduce(_tiny("both"), out)


@pytest.mark.slow
def test_both_reports_the_designs_side_by_side(both_run):
    out, result = both_run
    s = json.loads((out / "results.json").read_text(encoding="utf-8"))
    dm = s["design_mimo"]
    assert dm["drives_closed_loop"] == "small_gain"
    # the small-gain column is the headline design and its closed loop
    assert dm["small_gain"]["kp_per_axis"] == [s["design"]["kp"]] * 2
    assert dm["small_gain"]["max_path_deviation_closed_m"] == \
        s["closed_loop"]["max_path_deviation_closed_m"]
    assert dm["small_gain_gamma_per_axis"] == s["design"]["gamma_perf"]
    assert dm["mimo"]["gamma_coupled"] <= dm["small_gain"]["gamma_coupled"]
    assert dm["mimo"]["max_path_deviation_closed_m"] == \
        result.closed_loop_other.max_path_deviation
    report = (out / "report.md").read_text(encoding="utf-8")
    assert "## Small-gain design vs design on the coupled model" in report
    sentence = conservatism_sentence(dm)
    assert sentence in report
    # the prose states the run's numbers
    numbers = [float(v) for v in re.findall(r"(\d+\.\d+)", sentence)]
    for v in (dm["small_gain"]["gamma_coupled"], dm["mimo"]["gamma_coupled"],
              dm["small_gain_gamma_per_axis"]):
        assert round(v, 4) in numbers
    excess = 100 * dm["small_gain_gamma_excess_rel"]
    verdict = f"Yes, by {excess:.2g} %" if excess > 0 else "No"
    assert verdict in sentence
    row = [ln for ln in report.splitlines() if ln.startswith("| worst ‖S/S_des‖∞ on the coupled")]
    assert row == [f"| worst ‖S/S_des‖∞ on the coupled model set (exact) | "
                   f"{dm['small_gain']['gamma_coupled']:.4f} | "
                   f"{dm['mimo']['gamma_coupled']:.4f} |"]


@pytest.mark.slow
def test_both_resumes_from_the_saved_mimo_stages(both_run):
    out, first = both_run
    events = []
    again = reproduce(_tiny("both"), out, progress=lambda st, info: events.append((st, info)))
    assert ("design_mimo", {"event": "loaded"}) in events
    assert ("closed_loop_other", {"event": "loaded"}) in events
    a, b = summarize(first), summarize(again)
    assert a["design_mimo"] == b["design_mimo"]
    # the MIMO design and its ramp run numpy whatever the run's backend, as the small-gain ones
    assert a["backend"]["design_mimo"] == a["backend"]["closed_loop_other"] == "numpy"
    assert list(a["backend"]) == ["tuning", "open_loop", "identification", "design",
                                  "design_mimo", "closed_loop", "closed_loop_other"]
    assert b["backend"] == a["backend"]  # the loaded stages: the backends they were run with


@pytest.mark.slow
def test_small_gain_default_has_no_mimo_section(both_run):
    _, result = both_run
    plain = dataclasses.replace(result, design_mimo=None, closed_loop_other=None)
    assert "design_mimo" not in summarize(plain)


@pytest.mark.slow
def test_mimo_drives_the_headline_closed_loop(both_run):
    _, both = both_run
    result = reproduce(_tiny("mimo"), None)
    s, sb = summarize(result), summarize(both)
    dm = s["design_mimo"]
    assert dm["drives_closed_loop"] == "mimo"
    assert s["closed_loop"]["max_path_deviation_closed_m"] == \
        dm["mimo"]["max_path_deviation_closed_m"]
    # the same two designs and ramps as "both", with the roles of the two runs swapped
    for col in ("mimo", "small_gain"):
        assert dm[col]["max_path_deviation_closed_m"] == pytest.approx(
            sb["design_mimo"][col]["max_path_deviation_closed_m"], rel=1e-12)


@pytest.mark.slow
def test_cli_fast_with_both(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["reproduce", "--fast", "--design-method", "both", "--out", str(out),
                 "--no-progress", "--workers", "2"]) == 0
    capsys.readouterr()
    s = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert s["config"]["design"]["method"] == "both"
    dm = s["design_mimo"]
    assert dm["mimo"]["gamma_coupled"] <= dm["small_gain"]["gamma_coupled"]
    assert conservatism_sentence(dm) in (out / "report.md").read_text(encoding="utf-8")
