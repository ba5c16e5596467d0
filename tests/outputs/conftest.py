"""Fixtures of the output tests: bare Pinocchio models (the outputs work below Robot)."""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest

from overact_pin.robot import shipped_urdf


@pytest.fixture(scope="session")
def panda_model() -> pin.Model:
    import example_robot_data as erd

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return erd.load("panda").model


@pytest.fixture(scope="session")
def planar_model() -> pin.Model:
    return pin.buildModelFromUrdf(str(shipped_urdf("planar_3r")))


def _fd_check(out, model, qs, eps=1e-6):
    """Worst |J − FD(y)| and |H − FD(J)| over configurations ``qs`` (tangent-space FD)."""
    data, data2 = model.createData(), model.createData()
    worst_j = worst_h = worst_sym = 0.0
    for q in qs:
        y, J, H = out.kinematics(data, q)
        for k in range(model.nv):
            dv = np.zeros(model.nv)
            dv[k] = eps
            yp, Jp, _ = out.kinematics(data2, pin.integrate(model, q, dv))
            ym, Jm, _ = out.kinematics(data2, pin.integrate(model, q, -dv))
            worst_j = max(worst_j, np.abs(J[:, k] - (yp - ym) / (2 * eps)).max())
            worst_h = max(worst_h, np.abs(H[:, :, k] - (Jp - Jm) / (2 * eps)).max())
        worst_sym = max(worst_sym, np.abs(H - H.transpose(0, 2, 1)).max())
    return worst_j, worst_h, worst_sym


def _random_configurations(model, rng, size):
    """Panda-style random configurations inside the joint limits (deterministic)."""
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    return rng.uniform(lo, hi, (size, model.nq))


@pytest.fixture
def fd_check():
    """The finite-difference checker (see :func:`_fd_check`)."""
    return _fd_check


@pytest.fixture
def random_configurations():
    """Random configurations inside the joint limits (see :func:`_random_configurations`)."""
    return _random_configurations
