"""The user notebooks (notebooks/*.ipynb): committed stripped, in sync with _build.py, and runnable.

Each notebook is executed with nbclient in a fresh kernel of *this* interpreter (the native
``python3`` kernel of the installed ipykernel, whatever kernel specs the user has registered),
with the Agg backend, in a temporary working directory and without ``OVERACT_PIN_VIEWER`` (the
Meshcat viewer cells stay off). A cell error fails the test; so does a figure cell that displays
no image, or anything written to stderr (warnings included).
"""

from __future__ import annotations

import os
import re
import sys
import time
import uuid
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

from jupyter_client import KernelManager  # noqa: E402
from jupyter_client.kernelspec import KernelSpecManager  # noqa: E402

from scripts import load_script  # noqa: E402

NOTEBOOKS_DIR = Path(__file__).resolve().parents[1] / "notebooks"
EXPECTED = (
    "01_robot_model",
    "02_allocators",
    "03_tuning",
    "04_identification_and_hinf",
    "05_closed_loop",
    "06_your_robot",
    "07_structured_hinf",
    "08_cmg_cluster",
)
#: Seconds allowed per cell (the slowest cell, a fast-budget pipeline on the Panda, takes ~10 s).
CELL_TIMEOUT = 180


def _notebook_paths() -> list[Path]:
    return sorted(NOTEBOOKS_DIR.glob("*.ipynb"))


def _build_module():
    return load_script("notebooks/_build.py")


@pytest.fixture(scope="module")
def jupyter_dir(tmp_path_factory) -> Path:
    """Connection files and the IPython profile of the test kernels (not the user's)."""
    return tmp_path_factory.mktemp("jupyter")


def _kernel_manager(jupyter_dir: Path) -> KernelManager:
    """A manager of this interpreter's ipykernel, immune to user-registered kernel specs.

    With no kernel directory to search, jupyter_client falls back to ipykernel's native spec,
    whose command is ``[sys.executable, "-m", "ipykernel_launcher", ...]``.
    """
    specs = KernelSpecManager(kernel_dirs=[])
    connection = jupyter_dir / f"kernel-{uuid.uuid4().hex}.json"
    return KernelManager(kernel_name="python3", kernel_spec_manager=specs,
                         connection_file=str(connection))


def _kernel_env(jupyter_dir: Path) -> dict[str, str]:
    env = dict(os.environ, MPLBACKEND="Agg", IPYTHONDIR=str(jupyter_dir / "ipython"))
    env.pop("OVERACT_PIN_VIEWER", None)
    return env


def _execute(nb, cwd: Path, jupyter_dir: Path):
    client = nbclient.NotebookClient(
        nb, km=_kernel_manager(jupyter_dir), timeout=CELL_TIMEOUT, allow_errors=False,
        resources={"metadata": {"path": str(cwd)}},
    )
    return client.execute(env=_kernel_env(jupyter_dir))


# ---------------------------------------------------------------------- static checks
def test_the_eight_notebooks_are_committed():
    assert [p.stem for p in _notebook_paths()] == list(EXPECTED)


@pytest.mark.parametrize("path", _notebook_paths(), ids=lambda p: p.stem)
def test_committed_notebook_is_stripped(path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            assert cell.outputs == [], f"{path.name} cell {i} has outputs"
            assert cell.execution_count is None, f"{path.name} cell {i} has an execution count"
        assert set(cell.metadata) <= {"tags"}, f"{path.name} cell {i}: {dict(cell.metadata)}"
    assert nb.metadata.kernelspec.name == "python3"


def test_notebooks_are_what_the_build_script_writes():
    build = _build_module()
    assert list(build.NOTEBOOKS) == list(EXPECTED)
    for name in EXPECTED:
        committed = (NOTEBOOKS_DIR / f"{name}.ipynb").read_text(encoding="utf-8")
        assert committed == build.build(name), (
            f"{name}.ipynb differs from notebooks/_build.py: run python notebooks/_build.py")


def test_build_check_reports_a_stale_notebook(tmp_path, monkeypatch):
    build = _build_module()
    for name in EXPECTED:
        (tmp_path / f"{name}.ipynb").write_text(build.build(name), encoding="utf-8")
    monkeypatch.setattr(build, "HERE", tmp_path)
    assert build.main(["--check"]) == 0
    (tmp_path / "03_tuning.ipynb").write_text("{}", encoding="utf-8")
    assert build.main(["--check"]) == 1


@pytest.mark.parametrize("path", _notebook_paths(), ids=lambda p: p.stem)
def test_viewer_only_behind_the_environment_guard(path):
    nb = nbformat.read(path, as_version=4)
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "code" and re.search(r"\bshow\(", cell.source):
            assert 'if os.environ.get("OVERACT_PIN_VIEWER")' in cell.source, (
                f"{path.name} cell {i} starts the viewer without the OVERACT_PIN_VIEWER guard")


@pytest.mark.parametrize("path", _notebook_paths(), ids=lambda p: p.stem)
def test_notebook_cites_the_paper_and_has_figures(path):
    nb = nbformat.read(path, as_version=4)
    text = "\n".join(c.source for c in nb.cells if c.cell_type == "markdown")
    assert re.search(r"paper §\d|spec(/procedure\.md)? §\d", text), path.name
    assert any("figure" in c.metadata.get("tags", []) for c in nb.cells), path.name


# ---------------------------------------------------------------------- execution
def test_kernel_runs_this_interpreter(tmp_path, jupyter_dir):
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(
        "import os, sys\nprint(sys.executable)\nprint(os.getcwd())\n"
        "print(os.environ.get('MPLBACKEND'), os.environ.get('OVERACT_PIN_VIEWER'))")])
    _execute(nb, tmp_path, jupyter_dir)
    lines = nb.cells[0].outputs[0].text.splitlines()
    assert Path(lines[0]).resolve() == Path(sys.executable).resolve()
    assert Path(lines[1]).resolve() == tmp_path.resolve()
    assert lines[2] == "Agg None"


def test_a_failing_cell_fails_the_run(tmp_path, jupyter_dir):
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("1 / 0")])
    with pytest.raises(nbclient.exceptions.CellExecutionError, match="ZeroDivisionError"):
        _execute(nb, tmp_path, jupyter_dir)


@pytest.mark.parametrize("path", _notebook_paths(), ids=lambda p: p.stem)
def test_notebook_executes(path, tmp_path, jupyter_dir, record_property):
    nb = nbformat.read(path, as_version=4)
    start = time.perf_counter()
    _execute(nb, tmp_path, jupyter_dir)
    elapsed = time.perf_counter() - start
    record_property("seconds", round(elapsed, 1))
    for i, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        stderr = [o.text for o in cell.outputs if o.output_type == "stream"
                  and o.name == "stderr"]
        assert not stderr, f"{path.name} cell {i} wrote to stderr:\n{''.join(stderr)}"
        if "figure" in cell.metadata.get("tags", []):
            images = [o for o in cell.outputs if "image/png" in o.get("data", {})]
            assert len(images) == 1, (
                f"{path.name} cell {i} should display one figure, displayed {len(images)}")
    assert list(tmp_path.iterdir()) == [], f"{path.name} wrote files: {list(tmp_path.iterdir())}"
