"""Choice of the compute backend: ``"numba"`` (compiled kernels) or ``"numpy"`` (the reference).

The default is ``"numba"`` when numba imports, ``"numpy"`` otherwise, unless the environment
variable ``OVERACT_PIN_BACKEND`` names one (e.g. ``OVERACT_PIN_BACKEND=numpy overact-pin
reproduce``, the reference numbers). The numba probe runs once per process (cached), so that
every stage of a run uses the same backend and a result can report it. Importing this module
does not import numba: the probe runs on the first call of :func:`default_backend` or
:func:`resolve_backend`. :func:`backend_scope` sets the default for a block of code (the
pipeline runs its short design stage on numpy, :data:`overact_pin.pipeline.stages.DESIGN_BACKEND`).

Example
-------
>>> from overact_pin.kernels.backend import BACKENDS, resolve_backend
>>> resolve_backend("numpy")
'numpy'
>>> resolve_backend(None) in BACKENDS
True
"""

from __future__ import annotations

import contextlib
import contextvars
import functools
import importlib
import os
from collections.abc import Iterator
from typing import Any, Literal

from ..exceptions import InvalidInput, UnknownName

Backend = Literal["numba", "numpy"]
#: The valid backend names.
BACKENDS: tuple[Backend, ...] = ("numba", "numpy")


@functools.cache
def numba_module() -> Any:
    """Return the imported ``numba`` module, or ``None`` if it cannot be imported (cached)."""
    try:
        return importlib.import_module("numba")
    except ImportError:
        return None


#: Environment variable that sets the default backend (``"numba"`` or ``"numpy"``).
ENVIRONMENT_VARIABLE = "OVERACT_PIN_BACKEND"


#: The backend of the innermost :func:`backend_scope` (``None``: none is open).
_SCOPE: contextvars.ContextVar[Backend | None] = contextvars.ContextVar("overact_pin_backend",
                                                                        default=None)


@contextlib.contextmanager
def backend_scope(backend: str) -> Iterator[Backend]:
    """Make ``backend`` the default backend inside a ``with`` block (of this thread or task).

    Raises
    ------
    UnknownName, InvalidInput
        As :func:`resolve_backend`.

    Example
    -------
    >>> with backend_scope("numpy"):
    ...     default_backend()
    'numpy'
    """
    chosen = resolve_backend(backend)
    token = _SCOPE.set(chosen)
    try:
        yield chosen
    finally:
        _SCOPE.reset(token)


def default_backend() -> Backend:
    """Return the default backend: the scope's, the environment's, else numba if it imports.

    That is the open :func:`backend_scope`'s backend if any, else ``$OVERACT_PIN_BACKEND`` if
    set, else ``"numba"`` if numba imports, else ``"numpy"``.

    Raises
    ------
    UnknownName, InvalidInput
        As :func:`resolve_backend`, for an invalid ``OVERACT_PIN_BACKEND``.
    """
    scoped = _SCOPE.get()
    if scoped is not None:
        return scoped
    asked = os.environ.get(ENVIRONMENT_VARIABLE)
    if asked:
        return _environment_backend(asked)
    return "numba" if numba_module() is not None else "numpy"


def _environment_backend(asked: str) -> Backend:
    """Check the value of ``$OVERACT_PIN_BACKEND``; the errors name the variable.

    Raises
    ------
    UnknownName, InvalidInput
        As :func:`resolve_backend`, the message saying the value came from the environment.
    """
    if asked not in BACKENDS:
        raise UnknownName(f"{ENVIRONMENT_VARIABLE}={asked!r} is unknown; valid backends: "
                          f"{', '.join(BACKENDS)}", name=asked, valid=list(BACKENDS),
                          variable=ENVIRONMENT_VARIABLE)
    if asked == "numba" and numba_module() is None:
        raise InvalidInput(f"{ENVIRONMENT_VARIABLE}=numba asks for numba but numba cannot be "
                           f"imported (pip install numba), or set {ENVIRONMENT_VARIABLE}=numpy",
                           name=ENVIRONMENT_VARIABLE, value=asked)
    return resolve_backend(asked)


def resolve_backend(backend: str | None) -> Backend:
    """Check a backend name; ``None`` gives :func:`default_backend`.

    Raises
    ------
    UnknownName
        ``backend`` is not one of :data:`BACKENDS`.
    InvalidInput
        ``"numba"`` was asked for but numba cannot be imported.
    """
    if backend is None:
        return default_backend()
    if backend not in BACKENDS:
        raise UnknownName(f"backend {backend!r} is unknown; valid backends: "
                          f"{', '.join(BACKENDS)}", name=backend, valid=list(BACKENDS))
    if backend == "numba" and numba_module() is None:
        raise InvalidInput("backend 'numba' was asked for but numba cannot be imported "
                           "(pip install numba), or use backend='numpy'",
                           name="backend", value=backend)
    return backend


def set_workers(workers: int) -> int:
    """Bound the threads of the parallel kernels to ``workers``; return the number in use.

    Uses ``numba.set_num_threads`` (capped at numba's thread pool size,
    ``numba.config.NUMBA_NUM_THREADS``). The setting holds for the calling thread.

    Raises
    ------
    InvalidInput
        ``workers`` is not an integer ≥ 1, or numba is not importable.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidInput(f"workers = {workers!r}, expected an integer >= 1",
                           name="workers", value=workers)
    nb = numba_module()
    if nb is None:
        raise InvalidInput("set_workers needs numba (pip install numba)", name="workers",
                           value=workers)
    use = min(workers, int(nb.config.NUMBA_NUM_THREADS))
    nb.set_num_threads(use)
    return use
