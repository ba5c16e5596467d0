"""The cluster's momentum h(δ) and Jacobian A(δ) for one configuration, in scalar arithmetic.

The simulator evaluates them at every sample; :func:`overact_pin.systems.cmg.momentum` and
:func:`~overact_pin.systems.cmg.momentum_jacobian` compute the same closed forms (Wie's) for
any batch shape but cost ~20 µs each on a single configuration; this is the single-configuration
path (~3 µs), tested equal to them.

Example
-------
>>> import numpy as np
>>> from overact_pin.systems import cmg
>>> d = np.array([0.3, -0.2, 1.1, 0.5])
>>> h, A = momentum_and_jacobian(d, beta=cmg.DEFAULT_BETA, h0=1.0)
>>> bool(np.allclose(h, cmg.momentum(d)) and np.allclose(A, cmg.momentum_jacobian(d)))
True
"""

from __future__ import annotations

import math

import numpy as np

from .._validation import FloatArray


def momentum_and_jacobian(delta: FloatArray, *, beta: float,
                          h0: float) -> tuple[FloatArray, FloatArray]:
    """Return h (3,) [N·m·s] and A = ∂h/∂δ (3, 4) [N·m·s/rad] at gimbal angles δ (4,) [rad]."""
    cb, sb = math.cos(beta), math.sin(beta)
    d1, d2, d3, d4 = delta.tolist()
    s1, s2, s3, s4 = math.sin(d1), math.sin(d2), math.sin(d3), math.sin(d4)
    c1, c2, c3, c4 = math.cos(d1), math.cos(d2), math.cos(d3), math.cos(d4)
    h = np.array([-cb * s1 - c2 + cb * s3 + c4,
                  c1 - cb * s2 - c3 + cb * s4,
                  sb * (s1 + s2 + s3 + s4)])
    A = np.array([[-cb * c1, s2, cb * c3, -s4],
                  [-s1, -cb * c2, s3, cb * c4],
                  [sb * c1, sb * c2, sb * c3, sb * c4]])
    return h0 * h, h0 * A


def det3(M: FloatArray) -> float:
    """Return det M of a (3, 3) matrix by the cofactor expansion."""
    (a, b, c), (d, e, f), (g, h, i) = M.tolist()
    return float(a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g))


__all__ = ["det3", "momentum_and_jacobian"]
