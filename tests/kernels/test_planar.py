"""Planar closed-form kinematics against Pinocchio and Robot.kinematics_batch."""

from __future__ import annotations

import numpy as np
import pytest

from overact_pin import Robot
from overact_pin.exceptions import RobotModelError
from overact_pin.kernels.planar import planar_geometry, planar_kinematics


@pytest.fixture(scope="module")
def geom(planar: Robot) -> np.ndarray:
    return planar_geometry(planar)


def test_geometry_of_the_paper_arm(geom: np.ndarray) -> None:
    np.testing.assert_array_equal(geom, [[0, 0, 0], [0, 0.4, 0], [0, 0.4, 0], [0, 0.4, 0]])


def test_matches_pinocchio_and_numpy_batch(planar: Robot, geom: np.ndarray) -> None:
    rng = np.random.default_rng(3)
    Q = np.vstack([np.zeros(3), [0.0, np.pi, 0.0], [0.0, np.pi, np.pi],  # singular
                   rng.uniform(-4, 4, (200, 3))])
    Y, J, H = planar_kinematics(Q, geom)
    Yb, Jb, Hb = planar.kinematics_batch(Q)
    for a, b in ((Y, Yb), (J, Jb), (H, Hb)):
        assert np.abs(a - b).max() <= 1e-12
    for i in (0, 1, 2, 50):
        y, Jp, Hp = planar.kinematics(Q[i])
        assert np.abs(Y[i] - y).max() <= 1e-12
        assert np.abs(J[i] - Jp).max() <= 1e-12
        assert np.abs(H[i] - Hp).max() <= 1e-12


def test_finite_differences(geom: np.ndarray) -> None:
    q = np.array([0.3, -0.7, 1.1])
    eps = 1e-6
    E = np.eye(3) * eps
    _, J, H = planar_kinematics(q[None], geom)
    Yp, Jp, _ = planar_kinematics(q + E, geom)
    Ym, Jm, _ = planar_kinematics(q - E, geom)
    np.testing.assert_allclose((Yp - Ym).T / (2 * eps), J[0], atol=1e-9)
    np.testing.assert_allclose(np.moveaxis((Jp - Jm) / (2 * eps), 0, -1), H[0], atol=1e-9)


def test_rejects_a_non_planar_robot(panda: Robot) -> None:
    with pytest.raises(RobotModelError, match="not a planar arm"):
        planar_geometry(panda)
