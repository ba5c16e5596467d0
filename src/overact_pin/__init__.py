"""overact_pin: control design for over-actuated robots (Evain et al., IFAC 2017) on Pinocchio."""

from __future__ import annotations

from .robot import Robot
from .exceptions import (
    CheckpointError,
    ConfigError,
    InfeasibleSpecification,
    InvalidInput,
    OutputError,
    OveractError,
    RobotFileNotFound,
    RobotModelError,
    SolverError,
    UnknownName,
)

__version__ = "0.1.0"

__all__ = [
    "CheckpointError",
    "ConfigError",
    "InfeasibleSpecification",
    "InvalidInput",
    "OutputError",
    "OveractError",
    "RobotFileNotFound",
    "Robot",
    "RobotModelError",
    "SolverError",
    "UnknownName",
    "__version__",
]
