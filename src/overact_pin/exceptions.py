"""The one exception hierarchy of overact_pin.

Every error the library raises on purpose derives from :class:`OveractError`, and each subclass
also derives from the matching built-in exception so callers can catch either. Exceptions carry
the offending values as attributes and their message says what was expected.

Example
-------
>>> from overact_pin.exceptions import InvalidInput, OveractError
>>> try:
...     raise InvalidInput("q has shape (2,), expected (3,)", name="q", value=(2,))
... except ValueError as err:
...     isinstance(err, OveractError)
True
"""

from __future__ import annotations

from typing import Any


class OveractError(Exception):
    """Base class of every error raised by overact_pin.

    Parameters
    ----------
    message
        Human-readable description: what was wrong and what was expected.
    **data
        The offending values, stored as attributes (e.g. ``name="q", value=...``).
    """

    def __init__(self, message: str, **data: Any) -> None:
        super().__init__(message)
        self.message = message
        self.data = data
        for key, val in data.items():
            setattr(self, key, val)

    def __str__(self) -> str:
        return self.message


class InvalidInput(OveractError, ValueError):
    """An argument has the wrong shape, type, range, or a non-finite value."""


class UnknownName(OveractError, KeyError):
    """A name (allocator, frame, robot, gene, config key...) is not one of the valid names.

    The message lists the valid names.
    """

    def __str__(self) -> str:  # KeyError would otherwise quote the message
        return self.message


class RobotFileNotFound(OveractError, FileNotFoundError):
    """A URDF (or mesh directory) does not exist."""


class RobotModelError(OveractError, ValueError):
    """A robot description cannot be used: malformed XML, floating base, unsupported joint."""


class ConfigError(OveractError, ValueError):
    """A configuration file or mapping has unknown keys, wrong types or invalid values."""


class InfeasibleSpecification(OveractError, ValueError):
    """A design specification cannot be met; says which requirement fails and the best value."""


class SolverError(OveractError, RuntimeError):
    """A numerical solver (scipy, slycot, QP solver, Pinocchio) failed; wraps the original."""


class CheckpointError(OveractError, RuntimeError):
    """A checkpoint or saved result is corrupted, incompatible, or does not match the run."""


class OutputError(OveractError, OSError):
    """An output folder or file cannot be written."""


class RunWarning(UserWarning):
    """A run finished, but something in it is suspicious (the message says what and why)."""


__all__ = [
    "CheckpointError",
    "ConfigError",
    "InfeasibleSpecification",
    "InvalidInput",
    "OutputError",
    "OveractError",
    "RobotFileNotFound",
    "RobotModelError",
    "RunWarning",
    "SolverError",
    "UnknownName",
]
