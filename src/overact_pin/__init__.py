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

from ._version import __version__
from .allocators import available_allocators, make_allocator
from .allocators.ekf import EKFParams
from .closed_loop import ClosedLoopResult, MeasurementNoise, simulate_closed_loop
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
from .hinf import PIDesign, synthesize_pi
from .identification import Identification, identify
from .kinematic import KinematicResult, simulate_kinematic
from .maneuvers import ManeuverSuite
from .open_loop import OpenLoopResult, evaluate_open_loop
from .pipeline import ReproduceConfig, ReproduceResult, reproduce
from .references import Ramp, Step, Trajectory
from .robot import Robot
from .robot_spec import RobotSpec
from .tuning import SearchSpace, TuningResult, tune_allocator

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
    "SolverError",
    "Step",
    "Trajectory",
    "TuningResult",
    "UnknownName",
    "__version__",
    "available_allocators",
    "evaluate_open_loop",
    "identify",
    "make_allocator",
    "reproduce",
    "simulate_closed_loop",
    "simulate_kinematic",
    "synthesize_pi",
    "tune_allocator",
]
