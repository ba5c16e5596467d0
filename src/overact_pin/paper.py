"""The values published in the paper (Evain et al., IFAC 2017), each in one place.

Every default of overact_pin that is "the paper's value" reads it from here; the comment next
to each cites the section of the paper (``/work/shared/paper``) or of ``spec/procedure.md``.
This module imports nothing from the package, so any layer may use it.

Example
-------
>>> from overact_pin import paper
>>> paper.PI_GAINS, paper.TEMPLATE_XI, paper.TEMPLATE_WD
((6.56, 13.74), 0.7, 3.0)
"""

from __future__ import annotations

import math

#: Initial configuration of the planar 3R arm [rad] (paper §3.1: q0 = (5π/6, 2π/3, 2π/3)).
Q0_PLANAR_3R: tuple[float, float, float] = (5 * math.pi / 6, 2 * math.pi / 3, 2 * math.pi / 3)

#: Sampling period of the allocator [s] (paper §3.1: Ts = 0.01 s).
TS = 0.01

#: Speed of the manoeuvres [m/s] (paper §3.1, V = 1 m/s; spec §3).
MANOEUVRE_SPEED = 1.0

#: NSGA-II (MOGA-II in the paper) budget: generations × individuals (paper §3.2: 10 × 40).
GA_GENERATIONS = 10
GA_POPULATION = 40

#: Cross-coupling bound used for the design (paper §4; printed "m/s", dimensionless, spec §5).
C_MAX = 0.66

#: Template of the desired closed loop: damping ξ and bandwidth ω_d [rad/s] (paper §5).
TEMPLATE_XI = 0.7
TEMPLATE_WD = 3.0

#: The paper's PI controller per axis, K(s) = kp + ki/s: (kp [1], ki [1/s]) (paper §5, eq.
#: after Fig 10, obtained for c_max = 0.66 with MATLAB's structured H∞ synthesis).
PI_KP = 6.56
PI_KI = 13.74
PI_GAINS: tuple[float, float] = (PI_KP, PI_KI)

__all__ = ["C_MAX", "GA_GENERATIONS", "GA_POPULATION", "MANOEUVRE_SPEED", "PI_GAINS", "PI_KI",
           "PI_KP", "Q0_PLANAR_3R", "TEMPLATE_WD", "TEMPLATE_XI", "TS"]
