"""Python's cyclic garbage collector around the program's imports and its exit.

When ``overact-pin`` runs as a program (``main()`` without ``argv``) it imports about 300,000
long-lived objects (numpy, scipy, pinocchio, numba, matplotlib, python-control) and exits right
after its command. The collector would traverse those objects again and again while they are
imported and once more when the interpreter shuts down; neither finds garbage worth the time
(about 0.25 s during the imports, 0.3 s of collections during ``reproduce`` and 0.7 s at exit
on the 2-core machine). :func:`imports` pauses the collector while a command imports and then
moves everything imported to the collector's permanent generation (:func:`gc.freeze`);
:func:`exiting` does the same just before the process ends. Objects created later are
collected as usual.

Called from Python (``main(argv)``, the tests, a notebook), the collector is left alone: a
frozen heap is never collected again, which only a process about to end may afford.
"""

from __future__ import annotations

import argparse
import gc
from collections.abc import Iterator
from contextlib import contextmanager

#: The attribute :func:`overact_pin.cli.main` sets on the parsed arguments: True when the
#: command runs as the program (``argv`` read from ``sys.argv``).
AS_PROGRAM = "as_program"


def as_program(args: argparse.Namespace) -> bool:
    """Return whether the command of ``args`` runs as the program (see the module docstring)."""
    return bool(getattr(args, AS_PROGRAM, False))


@contextmanager
def imports(args: argparse.Namespace) -> Iterator[None]:
    """Run the body (a command's imports) with the collector paused, then freeze the heap.

    Only when the command runs as the program; otherwise the body runs unchanged.
    """
    if not as_program(args):
        yield
        return
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        gc.freeze()
        if enabled:
            gc.enable()


def exiting() -> None:
    """Freeze the heap so that the interpreter's shutdown does not traverse it (program only)."""
    gc.freeze()


__all__ = ["AS_PROGRAM", "as_program", "exiting", "imports"]
