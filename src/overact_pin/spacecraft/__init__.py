"""A spacecraft slewing on the CMG pyramid, on full multibody dynamics (issue 14, foundation).

- :mod:`.model`: the free-flying Pinocchio model (bus + gimbals + rotors), its inertia.
- :mod:`.dynamics`: the joints' rate loops and Pinocchio's ``aba``, integrated on the manifold.
- :mod:`.integrators`: the one swappable interval integrator (the package's adaptive
  Dormand–Prince by default, RK4, ``solve_ivp``).
- :mod:`.attitude`: quaternion error and the per-axis PD/PID attitude law.
- :mod:`.steering`: CMG steering laws (pseudo-inverse, SR inverse with dither, allocators).
- :mod:`.slew`: rest-to-rest slews and their results; :mod:`.plotting`: their figures.

Example
-------
>>> import numpy as np
>>> from overact_pin.spacecraft import build_spacecraft, simulate_slew, Slew, SRDitherSteering
>>> sc = build_spacecraft()
>>> res = simulate_slew(sc, SRDitherSteering(h0=sc.h0), Slew([0, 0, 1], 0.1), duration=0.5)
>>> res.steering
'sr_dither'
"""

from .attitude import AttitudePD, axis_angle_quaternion, error_angle, quaternion_error
from .dynamics import JointRateLoops
from .integrators import INTEGRATORS, integrate_interval
from .model import DEFAULT_BUS_INERTIA, DEFAULT_BUS_MASS, Spacecraft, build_spacecraft
from .slew import Slew, SlewResult, simulate_slew, singular_slew
from .steering import AllocatorSteering, PseudoInverse, SRDitherSteering, as_steering_law

__all__ = [
    "DEFAULT_BUS_INERTIA",
    "DEFAULT_BUS_MASS",
    "INTEGRATORS",
    "AllocatorSteering",
    "AttitudePD",
    "JointRateLoops",
    "PseudoInverse",
    "SRDitherSteering",
    "Slew",
    "SlewResult",
    "Spacecraft",
    "as_steering_law",
    "axis_angle_quaternion",
    "build_spacecraft",
    "error_angle",
    "integrate_interval",
    "quaternion_error",
    "simulate_slew",
    "singular_slew",
]
