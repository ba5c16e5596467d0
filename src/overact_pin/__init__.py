"""overact_pin: control design for over-actuated robots (Evain et al., IFAC 2017) on Pinocchio.

The four stages of the procedure, each usable on its own:

>>> from overact_pin import Robot, make_allocator, ManeuverSuite, evaluate_open_loop
>>> robot = Robot.planar_3r()
>>> result = evaluate_open_loop(robot, make_allocator("ekf", robot), ManeuverSuite())
>>> bool(result.reached.all())
True

and all of them in one call: :func:`reproduce` (``overact-pin reproduce``).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from ._version import __version__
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

#: Public names imported on first use (``import overact_pin`` stays fast: worker processes
#: and the CLI do not pay for python-control or pymoo unless they use them).
_LAZY: dict[str, str] = {
    "ClosedLoopResult": "closed_loop",
    "EKFParams": "allocators.ekf",
    "Identification": "identification",
    "KinematicResult": "kinematic",
    "ManeuverSuite": "maneuvers",
    "MeasurementNoise": "closed_loop",
    "OpenLoopResult": "open_loop",
    "PIDesign": "hinf",
    "Ramp": "references",
    "ReproduceConfig": "pipeline",
    "ReproduceResult": "pipeline",
    "Robot": "robot",
    "RobotSpec": "robot_spec",
    "SearchSpace": "tuning",
    "StructuredResult": "structured",
    "Step": "references",
    "Trajectory": "references",
    "TuningResult": "tuning",
    "available_allocators": "allocators",
    "evaluate_design": "hinf",
    "evaluate_open_loop": "open_loop",
    "identify": "identification",
    "make_allocator": "allocators",
    "reproduce": "pipeline",
    "show": "viewer",
    "simulate_closed_loop": "closed_loop",
    "simulate_kinematic": "kinematic",
    "synthesize_pi": "hinf",
    "tune_allocator": "tuning",
    "tune_structured": "structured",
    "workspace_radius": "robot_spec",
}

if TYPE_CHECKING:  # static analysers see the real imports
    from .allocators import available_allocators, make_allocator
    from .allocators.ekf import EKFParams
    from .closed_loop import ClosedLoopResult, MeasurementNoise, simulate_closed_loop
    from .hinf import PIDesign, evaluate_design, synthesize_pi
    from .identification import Identification, identify
    from .kinematic import KinematicResult, simulate_kinematic
    from .maneuvers import ManeuverSuite
    from .open_loop import OpenLoopResult, evaluate_open_loop
    from .pipeline import ReproduceConfig, ReproduceResult, reproduce
    from .references import Ramp, Step, Trajectory
    from .robot import Robot
    from .robot_spec import RobotSpec, workspace_radius
    from .structured import StructuredResult, tune_structured
    from .tuning import SearchSpace, TuningResult, tune_allocator
    from .viewer import show


def __getattr__(name: str) -> Any:
    """Import a public name from its module on first access (PEP 562)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))

__all__ = [
    "CheckpointError",
    "ClosedLoopResult",
    "ConfigError",
    "EKFParams",
    "Identification",
    "InfeasibleSpecification",
    "InvalidInput",
    "KinematicResult",
    "ManeuverSuite",
    "MeasurementNoise",
    "OpenLoopResult",
    "OutputError",
    "OveractError",
    "PIDesign",
    "Ramp",
    "ReproduceConfig",
    "ReproduceResult",
    "Robot",
    "RobotFileNotFound",
    "RobotModelError",
    "RobotSpec",
    "SearchSpace",
    "StructuredResult",
    "SolverError",
    "Step",
    "Trajectory",
    "TuningResult",
    "UnknownName",
    "__version__",
    "available_allocators",
    "evaluate_design",
    "evaluate_open_loop",
    "identify",
    "make_allocator",
    "reproduce",
    "show",
    "simulate_closed_loop",
    "simulate_kinematic",
    "synthesize_pi",
    "tune_allocator",
    "tune_structured",
    "workspace_radius",
]
