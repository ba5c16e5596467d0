"""Backend selection: default, forced numpy without numba, and the lazy numba import."""

from __future__ import annotations

import subprocess
import sys

import pytest

from overact_pin.exceptions import InvalidInput, UnknownName
from overact_pin.kernels import backend


def _run(code: str) -> str:
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    return out.stdout.strip()


def test_import_overact_pin_does_not_import_numba() -> None:
    code = ("import sys, overact_pin, overact_pin.kernels, overact_pin.kernels.backend; "
            "import overact_pin.allocators, overact_pin.open_loop; "
            "print('numba' in sys.modules)")
    assert _run(code) == "False"


def test_numpy_backend_when_numba_is_absent() -> None:
    # sys.modules["numba"] = None makes `import numba` raise ImportError
    code = ("import sys; sys.modules['numba'] = None\n"
            "from overact_pin.kernels import backend\n"
            "print(backend.default_backend(), backend.resolve_backend(None))\n"
            "try:\n"
            "    backend.resolve_backend('numba')\n"
            "except ValueError as e:\n"
            "    print('refused:', 'pip install numba' in str(e))\n")
    assert _run(code).splitlines() == ["numpy numpy", "refused: True"]


def test_numpy_backend_when_import_is_monkeypatched(monkeypatch: pytest.MonkeyPatch) -> None:
    def fail(name: str) -> None:
        raise ImportError(f"no {name}")

    backend.numba_module.cache_clear()
    monkeypatch.setattr(backend.importlib, "import_module", fail)
    try:
        assert backend.default_backend() == "numpy"
        with pytest.raises(InvalidInput, match="numba cannot be imported"):
            backend.resolve_backend("numba")
        assert backend.resolve_backend("numpy") == "numpy"
    finally:
        backend.numba_module.cache_clear()


def test_default_is_numba_here_and_chosen_once(monkeypatch: pytest.MonkeyPatch) -> None:
    # a caller's OVERACT_PIN_BACKEND=numpy would otherwise make the default numpy
    monkeypatch.delenv(backend.ENVIRONMENT_VARIABLE, raising=False)
    backend.numba_module.cache_clear()
    assert backend.default_backend() == "numba"  # numba is a dependency, installed
    first = backend.numba_module()
    assert backend.numba_module() is first
    assert backend.resolve_backend(None) == "numba"


@pytest.mark.parametrize("name", ["cuda", "", "NUMBA"])
def test_unknown_backend(name: str) -> None:
    with pytest.raises(UnknownName, match="valid backends: numba, numpy"):
        backend.resolve_backend(name)


@pytest.mark.parametrize("workers", [0, -1, 1.5, True, "2"])
def test_set_workers_rejects(workers: object) -> None:
    with pytest.raises(InvalidInput, match="workers"):
        backend.set_workers(workers)  # type: ignore[arg-type]


def test_set_workers_bounds_threads() -> None:
    import numba

    before = numba.get_num_threads()
    try:
        assert backend.set_workers(1) == 1
        assert numba.get_num_threads() == 1
        cap = numba.config.NUMBA_NUM_THREADS
        assert backend.set_workers(cap + 5) == cap
    finally:
        numba.set_num_threads(before)


def test_environment_variable_sets_the_default(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(backend.ENVIRONMENT_VARIABLE, "numpy")
    assert backend.default_backend() == "numpy"
    monkeypatch.setenv(backend.ENVIRONMENT_VARIABLE, "fortran")
    with pytest.raises(UnknownName, match="valid backends"):
        backend.default_backend()


def test_a_bad_environment_value_is_named_with_the_variable(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # the value came from the environment, not from an argument: the message says where to fix it
    monkeypatch.setenv(backend.ENVIRONMENT_VARIABLE, "Numba")
    with pytest.raises(UnknownName) as err:
        backend.default_backend()
    assert str(err.value) == ("OVERACT_PIN_BACKEND='Numba' is unknown; valid backends: "
                              "numba, numpy")
    assert err.value.data == {"name": "Numba", "valid": ["numba", "numpy"],
                              "variable": "OVERACT_PIN_BACKEND"}
    with pytest.raises(UnknownName, match="^OVERACT_PIN_BACKEND="):
        backend.resolve_backend(None)  # the default, read from the environment
    with pytest.raises(UnknownName, match="^backend 'Numba' is unknown"):
        backend.resolve_backend("Numba")  # an argument keeps its own message


def test_numba_asked_in_the_environment_without_numba_names_the_variable(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(backend.ENVIRONMENT_VARIABLE, "numba")
    monkeypatch.setattr(backend, "numba_module", lambda: None)
    with pytest.raises(InvalidInput, match="^OVERACT_PIN_BACKEND=numba asks for numba"):
        backend.default_backend()


def test_allocators_and_evaluation_run_without_numba() -> None:
    code = ("import sys; sys.modules['numba'] = None\n"
            "import numpy as np\n"
            "from overact_pin import Robot\n"
            "from overact_pin.allocators import make_allocator\n"
            "from overact_pin.maneuvers import ManeuverSuite\n"
            "from overact_pin.open_loop import evaluate_batch\n"
            "from overact_pin.allocators import EKFParams\n"
            "robot = Robot.planar_3r()\n"
            "for name in ('ekf', 'pinv', 'dls', 'gradient_projection'):\n"
            "    a = make_allocator(name, robot)\n"
            "    assert a.backend == 'numpy', a.backend\n"
            "    a.reset(np.full(3, 0.3)); a.step(np.full(3, 0.3), np.array([0.1, 0.0]))\n"
            "ev = evaluate_batch(robot, [EKFParams()], ManeuverSuite(n_directions=2))\n"
            "print(ev.feasible.tolist())\n")
    assert _run(code) == "[True]"


def test_the_whole_procedure_runs_without_numba() -> None:
    """Every stage of both pipelines and every allocator on the CMG cluster, numba hidden."""
    code = ("import sys, json, warnings; sys.modules['numba'] = None\n"
            "warnings.simplefilter('ignore')\n"
            "import numpy as np\n"
            "from overact_pin import Robot\n"
            "from overact_pin.allocators import available_allocators, make_allocator\n"
            "from overact_pin.pipeline import GAConfig, ReproduceConfig, SuiteConfig, reproduce\n"
            "from overact_pin.robot_spec import RobotSpec\n"
            "cmg = Robot.cmg_pyramid()\n"
            "q = np.array([0.3, -0.2, 0.1, 0.4])\n"
            "for name in available_allocators():\n"
            "    a = make_allocator(name, cmg)\n"
            "    assert a.backend == 'numpy', (name, a.backend)\n"
            "    a.reset(q); assert np.isfinite(a.step(q, np.array([0.1, 0.0, 0.05]))).all()\n"
            "seen = set()\n"
            "for builtin in ('planar_3r', 'cmg_pyramid'):\n"
            "    cfg = ReproduceConfig(robot=RobotSpec(builtin=builtin),\n"
            "                          suite=SuiteConfig(n_directions=8),\n"
            "                          ga=GAConfig(generations=1, population=4))\n"
            "    seen |= set(reproduce(cfg, None).summary()['backend'].values())\n"
            "print(json.dumps(sorted(seen)))\n")
    assert _run(code) == '["numpy"]'
