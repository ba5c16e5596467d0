"""Shared helper of the spacecraft tests (not a conftest.py: a second module named conftest
shadows tests/conftest.py for ``from conftest import ...`` in tests/test_report.py)."""

from __future__ import annotations

import numpy as np

from overact_pin.spacecraft.model import DEFAULT_BUS_INERTIA
from overact_pin.systems import cmg


def composite_inertia(delta, bus=DEFAULT_BUS_INERTIA):
    """Inertia about the bus origin, bus frame, summed by hand from the URDF's constants."""
    J = np.diag(bus).astype(float)
    g, s = cmg.gimbal_axes(), cmg.spin_axes_at_zero()
    for i in range(4):
        c, sn = ((1, 0), (0, 1), (-1, 0), (0, -1))[i]
        r = np.array([c, sn, 0.0]) * cmg.MOUNT_RADIUS
        spin = s[i] * np.cos(delta[i]) + np.cross(g[i], s[i]) * np.sin(delta[i])
        # rotor: I_s along the spin axis, I_t across; gimbal: isotropic
        I_rot = (cmg.ROTOR_TRANSVERSE_INERTIA * np.eye(3)
                 + (cmg.ROTOR_SPIN_INERTIA - cmg.ROTOR_TRANSVERSE_INERTIA) * np.outer(spin, spin))
        m = cmg.ROTOR_MASS + cmg.GIMBAL_MASS
        J += I_rot + cmg.GIMBAL_INERTIA * np.eye(3) + m * (r @ r * np.eye(3) - np.outer(r, r))
    return J
