"""Shared fixtures of the overact_pin test suite.

- ``planar``: the paper's planar arm, ``Robot.planar_3r()`` (session-scoped, do not mutate).
- ``panda``: the 7-DoF Panda from example-robot-data, end effector ``panda_hand_tcp``,
  position output (m = 3), fingers locked (session-scoped, do not mutate).
- ``robots``: parametrised over ``planar`` and ``panda`` (test ids ``planar``, ``panda``).
- ``q0``: the paper's initial configuration (5π/6, 2π/3, 2π/3) of the planar arm (spec §0), a
  fresh array per test.
- ``server``: a loopback Meshcat server for the viewer tests (module-scoped, closed after the
  module); tests/meshcat_scene.py decodes what it holds.
- every test runs with matplotlib's headless Agg backend and its figures are closed afterwards.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: before anything imports pyplot

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from overact_pin import Robot  # noqa: E402

ROBOT_NAMES = ("planar", "panda")


@pytest.fixture(scope="session")
def planar() -> Robot:
    """The paper's planar 3R arm (output "xy", m = 2)."""
    return Robot.planar_3r()


@pytest.fixture(scope="session")
def panda() -> Robot:
    """Franka Panda, 7 joints, output = position of panda_hand_tcp (m = 3)."""
    return Robot.from_example_robot_data("panda", "panda_hand_tcp", output="position")


@pytest.fixture(params=ROBOT_NAMES)
def robots(request: pytest.FixtureRequest) -> Robot:
    """Each shipped robot in turn: the planar arm, then the Panda."""
    return request.getfixturevalue(request.param)


@pytest.fixture
def q0() -> np.ndarray:
    """The paper's initial configuration of the planar arm (spec §0) [rad]."""
    return np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3])


@pytest.fixture(scope="module")
def server():
    """A Meshcat server on the loopback interface, shared by one module's tests."""
    from overact_pin.viewer import MeshcatServer

    srv = MeshcatServer()  # bound to 127.0.0.1; stopped (terminate, then kill) at the end
    yield srv
    srv.close()
    assert not srv.alive


@pytest.fixture(autouse=True)
def _close_figures():
    """Close every matplotlib figure a test leaves open."""
    yield
    plt.close("all")


#: A 4-joint planar arm (links 0.3 m, uniform 1 kg rods, horizontal plane, end-effector frame
#: ``tip``, reach 1.2 m), for "other robots" tests: a test file, not shipped, like a user's own
#: URDF. test_report.py reads the same file (a test module cannot import conftest: sub-folders
#: have their own conftest.py, and whichever is imported first is "conftest").
FOUR_JOINT_URDF = (Path(__file__).resolve().parent / "data" / "planar_4r.urdf").read_text()


@pytest.fixture(scope="session")
def four_joint_urdf(tmp_path_factory: pytest.TempPathFactory):
    """Path of a 4-joint planar arm URDF (end-effector frame ``tip``, reach 1.2 m)."""
    path = tmp_path_factory.mktemp("urdf") / "planar_4r.urdf"
    path.write_text(FOUR_JOINT_URDF)
    return path


@pytest.fixture
def forked_pids(monkeypatch: pytest.MonkeyPatch) -> Iterator[list[int]]:
    """The pids of the children this process forks during the test (``os.fork`` recorded).

    A child still running when the test ends (a failed test's) is killed and reaped, so that
    it cannot hold the test run's output open.
    """
    import os
    import signal

    pids: list[int] = []
    fork = os.fork

    def recording_fork() -> int:
        pid = fork()
        if pid:
            pids.append(pid)
        return pid

    monkeypatch.setattr(os, "fork", recording_fork)
    yield pids
    for pid in pids:
        try:
            if os.waitpid(pid, os.WNOHANG) == (0, 0):  # still running: only then kill it
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
        except ChildProcessError:  # reaped already (by the code under test)
            pass
