"""plots: every figure draws the expected artists (axes, curves, labels, legends)."""

from __future__ import annotations

import matplotlib
import numpy as np
import pytest

from overact_pin import Robot, plots
from overact_pin.pipeline import GAConfig, ReproduceConfig, SuiteConfig, reproduce

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def run():
    """Every result of the pipeline on a tiny budget, in memory."""
    cfg = ReproduceConfig.fast(suite=SuiteConfig(n_directions=6),
                               ga=GAConfig(generations=2, population=4))
    return reproduce(cfg, out=None)


def _labels(ax) -> tuple[str, str]:
    return ax.get_xlabel(), ax.get_ylabel()


def _legend(ax) -> list[str]:
    leg = ax.get_legend()
    return [t.get_text() for t in leg.get_texts()] if leg is not None else []


def test_kinematic():
    from overact_pin.kinematic import simulate_kinematic

    robot = Robot.planar_3r()
    q0 = np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3])
    res = simulate_kinematic(robot, "pinv", q0, ydot_d_fn=np.array([0.8, 0.5]), duration=0.2)
    fig = plots.plot_kinematic(res)
    path, rates = fig.axes
    assert _labels(path) == ("y₁ [m]", "y₂ [m]")
    assert len(path.lines) == 3 and _legend(path) == ["start", "end"]
    assert rates.get_ylabel() == "q̇_d [rad/s]" and len(rates.lines) >= robot.n
    np.testing.assert_array_equal(path.lines[0].get_xdata(), res.y[:, 0])


def test_open_loop(run):
    ol = run.open_loop
    fig = ol.plot()
    assert len(fig.axes) == 3
    dev, time, path = fig.axes
    assert dev.get_ylabel() == "max deviation [deg]"
    np.testing.assert_allclose(dev.lines[0].get_ydata(), ol.deviation_deg)
    assert time.get_ylabel() == "time to saturation [s]"
    assert _labels(path) == ("y₁ [m]", "y₂ [m]")
    assert len(path.lines) >= len(ol.directions)  # one path per direction (+ circle, start)


def test_pareto(run):
    tun = run.tuning
    fig = tun.plot()
    (ax,) = [a for a in fig.axes if a.get_xlabel()]  # (a colour bar may add an axis)
    assert _labels(ax) == ("max deviation [deg]", "mean time to saturation [s]")
    assert "NSGA-II" in ax.get_title() and len(ax.collections) == 1  # the feasible scatter
    offsets = ax.collections[0].get_offsets()
    assert len(offsets) == int(tun.individuals.feasible.sum())
    star = ax.lines[-1]
    np.testing.assert_allclose([star.get_xdata()[0], star.get_ydata()[0]], tun.chosen_criteria)


def test_identification(run):
    ident = run.identification
    fig = ident.plot("params")
    assert len(fig.axes) == 3
    assert fig.axes[2].get_ylabel() == "|c| [-]"
    assert any("nominal" in t for t in _legend(fig.axes[0]))
    fig = ident.plot("worst")
    assert fig.axes[-1].get_xlabel() == "t [s]" and len(fig.axes[0].lines) >= 2


def test_hinf_design(run):
    fig = run.design.plot()
    assert len(fig.axes) == 2
    perf, coupling = fig.axes
    assert "S/S_des" in perf.get_title() and "T_c" in coupling.get_title()
    assert coupling.get_xlabel() == "ω [rad/s]"
    assert perf.lines and coupling.lines and _legend(perf) and _legend(coupling)


def test_closed_loop(run):
    fig = run.closed_loop.plot(open_loop=run.closed_loop_open)
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert "distance to path [mm]" in labels and "direction deviation [deg]" in labels
    path = fig.axes[labels.index("y₂ [m]")]
    assert "reference" in _legend(path) and "start" in _legend(path)


def test_figure_given_is_drawn_into_and_saved_atomically(run, tmp_path):
    fig = plt.figure()
    assert run.open_loop.plot(fig=fig) is fig
    out = plots.save_figure(fig, tmp_path / "f.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not plt.fignum_exists(fig.number)  # saving closes it


#: The figures of ``reproduce`` (fixed margins, no layout engine: see the plots module).
RUN_FIGURES = {
    "pareto": lambda run: run.tuning.plot(),
    "open_loop": lambda run: run.open_loop.plot(),
    "identification_params": lambda run: run.identification.plot("params"),
    "identification_worst": lambda run: run.identification.plot("worst"),
    "hinf_design": lambda run: run.design.plot(),
    "closed_loop": lambda run: run.closed_loop.plot(open_loop=run.closed_loop_open),
}


@pytest.mark.parametrize("name", sorted(RUN_FIGURES))
def test_run_figure_fits_its_fixed_margins(run, name):
    fig = RUN_FIGURES[name](run)
    assert fig.get_layout_engine() is None  # savefig draws it once
    fig.draw_without_rendering()
    renderer = fig.canvas.get_renderer()
    boxes = [ax.get_tightbbox(renderer) for ax in fig.axes]  # ticks, labels, titles, legends
    boxes += [text.get_window_extent(renderer) for text in fig.texts]  # the suptitle
    width, height = fig.bbox.width, fig.bbox.height
    for box in boxes:  # nothing clipped at the figure's edge
        assert box.x0 >= 0 and box.y0 >= 0 and box.x1 <= width and box.y1 <= height, (name, box)
    for i, a in enumerate(boxes):  # no label runs into another axes or the title
        for b in boxes[i + 1:]:
            assert not a.overlaps(b), (name, a, b)


def _fits(fig) -> bool:
    fig.draw_without_rendering()
    renderer = fig.canvas.get_renderer()
    boxes = [ax.get_tightbbox(renderer) for ax in fig.axes]
    inside = all(b.x0 >= 0 and b.x1 <= fig.bbox.width for b in boxes)
    return inside and not any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1:])


def test_fixed_margins_hold_seven_character_tick_labels():
    # the CMG cluster's identification has t2 ticks such as 48.225; 7 characters still fit
    fig = plots.MARGINS["identification_params"].figure((12, 3.6), 1, 3)
    for ax in fig.subplots(1, 3):
        ax.plot([0.0, 1.0], [-0.0035, 0.0])
        ax.set_ylabel("t2 [1/s]")
        ax.set_xlabel("direction index")
    assert _fits(fig)
    assert max(len(t.get_text()) for t in fig.axes[0].get_yticklabels()) == 7  # −0.0035
    narrow = plots.Margins(left=0.6, right=0.1, bottom=0.55, top=0.35, wgap=0.6)
    fig = narrow.figure((12, 3.6), 1, 3)  # the check fails when the gaps are too small
    for ax in fig.subplots(1, 3):
        ax.plot([0.0, 1.0], [-0.0035, 0.0])
        ax.set_ylabel("t2 [1/s]")
    assert not _fits(fig)


def test_fixed_margins_place_the_grid_in_inches():
    fig = plots.Margins(left=1.0, right=0.5, bottom=0.4, top=0.6, wgap=0.8,
                        hgap=0.2).figure((8.0, 5.0), 2, 3)
    axes = fig.subplots(2, 3)
    pos = [[ax.get_position() for ax in row] for row in axes]
    np.testing.assert_allclose([pos[1][0].x0 * 8, pos[1][2].x1 * 8], [1.0, 8.0 - 0.5])
    np.testing.assert_allclose([pos[1][0].y0 * 5, pos[0][0].y1 * 5], [0.4, 5.0 - 0.6])
    np.testing.assert_allclose([(pos[0][1].x0 - pos[0][0].x1) * 8,
                                (pos[0][0].y0 - pos[1][0].y1) * 5], [0.8, 0.2])
    widths = [p.width * 8 for p in pos[0]]
    np.testing.assert_allclose(widths, (8.0 - 1.5 - 2 * 0.8) / 3)
