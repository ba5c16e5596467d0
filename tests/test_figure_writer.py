"""Figures drawn in forked processes (pipeline.figure_writer): same files, no child relied on."""

from __future__ import annotations

import os
import time

import matplotlib.pyplot as plt
import pytest

from overact_pin.exceptions import InvalidInput
from overact_pin.pipeline import figure_writer
from overact_pin.pipeline.figure_writer import save_figures, start_figures
from overact_pin.plots import MARGINS

needs_fork = pytest.mark.skipif(not figure_writer.can_fork(), reason="figures fork on Linux only")


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _drawer(k: int):
    def draw():
        fig = MARGINS["pareto"].figure((3.0, 2.0))
        fig.subplots().plot([0, 1, 2], [k, 0, k * k])
        return fig
    return draw


FIGS = {f"f{k}.png": _drawer(k) for k in range(5)}


def _bytes(folder) -> dict[str, bytes]:
    return {name: (folder / name).read_bytes() for name in FIGS}


@needs_fork
@pytest.mark.parametrize("workers", [2, 3, 8])
def test_any_worker_count_writes_the_same_files(tmp_path, workers):
    one, many = tmp_path / "one", tmp_path / "many"
    one.mkdir()
    many.mkdir()
    assert save_figures(FIGS, one, workers=1) == [one / n for n in FIGS]
    assert save_figures(FIGS, many, workers=workers) == [many / n for n in FIGS]
    assert _bytes(many) == _bytes(one)
    assert len(set(_bytes(one).values())) == len(FIGS)  # five different figures


@needs_fork
def test_children_draw_their_share(tmp_path):
    parent = os.getpid()
    drawn_by: dict[str, int] = {}

    def spy(name, k):
        def draw():
            (tmp_path / f"{name}.pid").write_text(str(os.getpid()))
            return _drawer(k)()
        return draw

    figs = {f"f{k}.png": spy(f"f{k}", k) for k in range(4)}
    pending = start_figures(figs, tmp_path, workers=2)
    assert pending.forked == 1
    pending.finish()
    for k in range(4):
        drawn_by[f"f{k}"] = int((tmp_path / f"f{k}.pid").read_text())
    assert [drawn_by[f"f{k}"] == parent for k in range(4)] == [True, False, True, False]


@needs_fork
def test_background_start_leaves_every_figure_to_children(tmp_path):
    pending = start_figures(FIGS, tmp_path, workers=2, in_background=True)
    assert pending.forked == 1
    assert pending.finish() == [tmp_path / n for n in FIGS]
    reference = tmp_path / "ref"
    reference.mkdir()
    save_figures(FIGS, reference, workers=1)
    assert _bytes(tmp_path) == _bytes(reference)


def test_one_worker_forks_nothing(tmp_path):
    for background in (False, True):
        pending = start_figures(FIGS, tmp_path, workers=1, in_background=background)
        assert pending.forked == 0
        assert all(p.is_file() for p in pending.finish())


def test_without_fork_figures_are_drawn_here(tmp_path, monkeypatch):
    monkeypatch.setattr(figure_writer, "can_fork", lambda: False)
    pending = start_figures(FIGS, tmp_path, workers=4)
    assert pending.forked == 0
    assert all(p.is_file() for p in pending.finish())


@needs_fork
def test_a_failing_child_share_is_drawn_by_the_parent(tmp_path):
    parent = os.getpid()

    def only_here():
        if os.getpid() != parent:
            raise RuntimeError("child cannot draw")
        return _drawer(1)()

    figs = {"a.png": _drawer(0), "b.png": only_here, "c.png": _drawer(2), "d.png": only_here}
    save_figures(figs, tmp_path, workers=2)
    assert all((tmp_path / n).is_file() for n in figs)


@needs_fork
def test_an_error_in_a_figure_surfaces_from_the_parent(tmp_path):
    def broken():
        raise ValueError("bad data for the figure")

    figs = {"a.png": _drawer(0), "b.png": broken}  # b is the child's share
    with pytest.raises(ValueError, match="bad data for the figure"):
        save_figures(figs, tmp_path, workers=2)
    assert (tmp_path / "a.png").is_file() and not (tmp_path / "b.png").exists()


@needs_fork
def test_a_hung_child_is_killed_and_its_share_drawn_here(tmp_path, monkeypatch):
    parent = os.getpid()

    def hangs_in_child():
        if os.getpid() != parent:
            time.sleep(3600)
        return _drawer(3)()

    monkeypatch.setattr(figure_writer, "CHILD_TIMEOUT_S", 0.5)
    save_figures({"a.png": _drawer(0), "b.png": hangs_in_child}, tmp_path, workers=2)
    assert (tmp_path / "b.png").is_file()


@needs_fork
def test_cancel_kills_the_children_and_reaps_them(tmp_path, forked_pids):
    def sleeps():
        time.sleep(3600)
        return _drawer(0)()

    pending = start_figures({"a.png": sleeps}, tmp_path, workers=2, in_background=True)
    assert pending.forked == 1 and len(forked_pids) == 1
    pending.cancel()
    assert pending.forked == 0 and not (tmp_path / "a.png").exists()
    with pytest.raises(ChildProcessError):  # killed and reaped: no zombie is left
        os.waitpid(forked_pids[0], os.WNOHANG)


def test_bad_worker_count_is_refused(tmp_path):
    with pytest.raises(InvalidInput, match=r"workers = 0, expected an integer >= 1"):
        save_figures(FIGS, tmp_path, workers=0)


@needs_fork
def test_an_error_redrawing_a_share_leaves_no_child_running(tmp_path, forked_pids):
    parent = os.getpid()

    def broken():
        raise ValueError("bad data for the figure")

    def sleeps_in_child():
        if os.getpid() != parent:
            time.sleep(3600)
        return _drawer(2)()

    # three shares: this process draws a.png, child 1 fails on b.png, child 2 sleeps on c.png
    figs = {"a.png": _drawer(0), "b.png": broken, "c.png": sleeps_in_child}
    with pytest.raises(ValueError, match="bad data for the figure"):
        save_figures(figs, tmp_path, workers=3)
    assert len(forked_pids) == 2
    for pid in forked_pids:
        with pytest.raises(ChildProcessError):  # both killed or ended, and reaped
            os.waitpid(pid, os.WNOHANG)
