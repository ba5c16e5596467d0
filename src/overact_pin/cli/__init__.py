"""The ``overact-pin`` command line.

One sub-command per module of this package (``reproduce``, ``tune``, ``compare``,
``identify``, ``design``, ``view``, ``info``); each module exposes ``register(subparsers)``
which adds its parser and sets
``func`` to a handler ``(args) -> int``. :func:`main` turns every :class:`OveractError` (and
``OSError``/``KeyboardInterrupt``, also one that a compiled numba kernel re-raises as a
``SystemError`` caused by it) into a one-line message on stderr and a non-zero exit code:
users never see a deep traceback for bad input. Only this package prints or exits.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from ..exceptions import OveractError
from . import collector

#: Sub-command modules, in the order ``--help`` lists them.
COMMANDS = ("reproduce", "tune", "compare", "identify", "design", "view", "info")

EXIT_ERROR = 2
EXIT_INTERRUPTED = 130


def build_parser() -> argparse.ArgumentParser:
    """Return the top-level parser with every available sub-command registered."""
    from .._version import __version__

    parser = argparse.ArgumentParser(
        prog="overact-pin",
        description=(
            "Design the control of an over-actuated robot: EKF allocator tuned by a genetic "
            "algorithm, identification, robust H-infinity PI, closed-loop validation "
            "(Evain et al., IFAC 2017)."
        ),
    )
    parser.add_argument("--version", action="version", version=f"overact-pin {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        try:
            module = importlib.import_module(f".{name}", __name__)
        except ModuleNotFoundError as e:
            if e.name == f"{__name__}.{name}":
                continue  # command not part of this build
            raise
        module.register(sub)
    return parser


def interrupted_inside(error: BaseException) -> bool:
    """Tell whether ``error`` was caused by a ``KeyboardInterrupt`` (its cause/context chain).

    A SIGINT that arrives while a compiled numba kernel runs surfaces as a ``SystemError``
    ("returned a result with an exception set") whose chain holds the ``KeyboardInterrupt``.

    Example
    -------
    >>> try:
    ...     raise SystemError("kernel") from KeyboardInterrupt()
    ... except SystemError as e:
    ...     interrupted_inside(e)
    True
    """
    seen: set[int] = set()
    e: BaseException | None = error
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return True
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return False


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; return the exit code (0 success, 2 error, 130 interrupted)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return EXIT_ERROR
    setattr(args, collector.AS_PROGRAM, argv is None)
    try:
        return int(args.func(args) or 0)
    except OveractError as e:
        print(f"overact-pin {args.command}: error: {e}", file=sys.stderr)
        return EXIT_ERROR
    except OSError as e:
        print(f"overact-pin {args.command}: error: {e}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(f"overact-pin {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except SystemError as e:
        if not interrupted_inside(e):
            raise
        print(f"overact-pin {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        if argv is None:  # the process ends next (see .collector)
            collector.exiting()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
