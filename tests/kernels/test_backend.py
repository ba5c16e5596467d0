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


def test_default_is_numba_here_and_chosen_once() -> None:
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
