"""The wheel ships the URDF data and the installed package loads it (no network).

The wheel is built from the checkout without build isolation (the build backend, hatchling,
must be installed: it is part of the ``test`` extra), then unpacked into a temporary folder that
a subprocess puts first on ``sys.path``: the package imported there, and the URDF it loads,
must come from the wheel, not from the repository.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

pytest.importorskip("build", reason="the 'build' frontend is needed to build the wheel")
pytest.importorskip("hatchling", reason="the build backend must be installed (no isolation)")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("dist")
    env = {**os.environ, "PIP_NO_INDEX": "1"}  # never reach for the network
    proc = subprocess.run(
        [sys.executable, "-m", "build", "--wheel", "--no-isolation", "--outdir", str(out),
         str(REPO)],
        capture_output=True, text=True, env=env, timeout=300, check=False,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    wheels = list(out.glob("overact_pin-*.whl"))
    assert len(wheels) == 1, wheels
    return wheels[0]


def test_wheel_contains_the_urdf(wheel):
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
        assert "overact_pin/urdf/planar_3r.urdf" in names
        assert "overact_pin/robot/model.py" in names and "overact_pin/py.typed" in names
        shipped = zf.read("overact_pin/urdf/planar_3r.urdf")
    assert shipped == (REPO / "urdf" / "planar_3r.urdf").read_bytes()


def test_installed_package_loads_planar_3r_from_itself(wheel, tmp_path):
    site = tmp_path / "site"
    with zipfile.ZipFile(wheel) as zf:
        zf.extractall(site)
    script = """
import json, sys
from importlib import resources
import numpy as np
import overact_pin
from overact_pin import Robot
from overact_pin.robot import shipped_urdf
robot = Robot.planar_3r()
q0 = np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3])
print(json.dumps({
    "package": overact_pin.__file__,
    "urdf": str(shipped_urdf("planar_3r")),
    "resource": str(resources.files("overact_pin").joinpath("urdf", "planar_3r.urdf")),
    "n": robot.n, "m": robot.m, "reach": robot.reach,
    "J": robot.jacobian(q0).round(4).tolist(),
}))
"""
    env = {**os.environ, "PYTHONPATH": str(site)}
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          env=env, cwd=tmp_path, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout.strip().splitlines()[-1])
    site_dir = site.resolve()
    assert Path(info["package"]).resolve().is_relative_to(site_dir), info
    urdf = Path(info["urdf"]).resolve()
    assert urdf == (site_dir / "overact_pin" / "urdf" / "planar_3r.urdf"), info
    assert urdf == Path(info["resource"]).resolve()
    assert not urdf.is_relative_to(REPO.resolve())
    assert (info["n"], info["m"], info["reach"]) == (3, 2, 1.2)
    assert [[abs(x) for x in row] for row in info["J"]] == [[0.0, 0.2, 0.2],
                                                             [0.0, 0.3464, 0.3464]]


def test_wheel_version_is_the_one_of_version_py(wheel):
    from overact_pin._version import __version__

    assert wheel.name.startswith(f"overact_pin-{__version__}-")
    with zipfile.ZipFile(wheel) as zf:
        meta = next(n for n in zf.namelist() if n.endswith(".dist-info/METADATA"))
        lines = zf.read(meta).decode("utf-8").splitlines()
    assert f"Version: {__version__}" in lines


def test_pyproject_has_no_second_version():
    import tomllib

    project = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))
    assert "version" not in project["project"] and "version" in project["project"]["dynamic"]
    assert project["tool"]["hatch"]["version"]["path"] == "src/overact_pin/_version.py"
