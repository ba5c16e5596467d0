"""Planar RNEA, forward dynamics and the closed-loop right-hand side against Pinocchio."""

from __future__ import annotations

import numpy as np
import pytest

from overact_pin import Robot
from overact_pin.exceptions import RobotModelError
from overact_pin.kernels.planar import planar_geometry
from overact_pin.kernels.planar_dynamics import (
    closed_loop_rhs,
    planar_forward,
    planar_gravity,
    planar_inertia,
    planar_rnea,
)

SCALE = (1.3, 0.7, 1.15)  # a model error: the controller's model has other inertias


@pytest.fixture(scope="module")
def tables(planar: Robot) -> tuple[np.ndarray, ...]:
    model = planar.with_inertia_scale(SCALE)
    return (planar_geometry(planar), planar_inertia(planar), planar_inertia(model),
            planar_gravity(planar))


def _states(k: int) -> np.ndarray:
    rng = np.random.default_rng(9)
    X = rng.uniform(-3, 3, (k, 9))
    X[0, :3] = 0.0  # stretched
    return X


def test_rnea_and_forward_match_pinocchio(planar: Robot, tables: tuple[np.ndarray, ...]) -> None:
    geom, inert, _, g = tables
    for x in _states(50):
        q, v, a = x[:3], x[3:6], x[6:]
        tau = planar.inverse_dynamics(q, v, a)
        np.testing.assert_allclose(planar_rnea(q, v, a, geom, inert, g), tau, rtol=0,
                                   atol=1e-12 * max(1.0, np.abs(tau).max()))
        qdd = planar.forward_dynamics(q, v, a)
        np.testing.assert_allclose(planar_forward(q, v, a, geom, inert, g), qdd, rtol=0,
                                   atol=1e-12 * max(1.0, np.abs(qdd).max()))


def test_closed_loop_rhs_matches_pinocchio(planar: Robot,
                                           tables: tuple[np.ndarray, ...]) -> None:
    geom, inert, inert_model, g = tables
    model = planar.with_inertia_scale(SCALE)
    kw = 50.0
    for x in _states(50):
        xs, qdot_d = np.concatenate([x[:3], x[3:6]]), x[6:]
        q, v = xs[:3], xs[3:]
        tau = model.inverse_dynamics(q, v, kw * (qdot_d - v))
        ref = np.concatenate([v, planar.forward_dynamics(q, v, tau)])
        out = closed_loop_rhs(xs, qdot_d, kw, geom, inert, inert_model, g)
        assert np.abs(out - ref).max() <= 1e-12 * max(1.0, np.abs(ref).max())


def test_exact_model_tracks_the_rate_command(tables: tuple[np.ndarray, ...]) -> None:
    geom, inert, _, g = tables
    x = np.array([0.2, -0.4, 1.0, 0.5, -0.3, 0.1])
    qdot_d = np.array([1.0, 2.0, -1.0])
    out = closed_loop_rhs(x, qdot_d, 50.0, geom, inert, inert, g)
    np.testing.assert_allclose(out[3:], 50.0 * (qdot_d - x[3:]), rtol=1e-12)


def test_inertia_of_a_scaled_model(tables: tuple[np.ndarray, ...]) -> None:
    _, inert, inert_model, _ = tables
    np.testing.assert_allclose(inert_model[:, 0], np.array(SCALE) * inert[:, 0])


def test_rejects_a_non_planar_robot(panda: Robot) -> None:
    with pytest.raises(RobotModelError, match="not a planar arm"):
        planar_inertia(panda)


def test_a_two_link_arm_without_pinocchio_tables() -> None:
    # n = 2 (work arrays sized by n): a point mass at the end of each massless link, closed form
    geom = np.array([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    inert = np.array([[1.0, 1.0, 0.0, 0.0], [1.0, 1.0, 0.0, 0.0]])
    q, v, a, g = np.array([0.3, 0.4]), np.zeros(2), np.array([1.0, 0.0]), np.zeros(2)
    c2 = np.cos(q[1])
    M = np.array([[3 + 2 * c2, 1 + c2], [1 + c2, 1.0]])  # m = l = 1
    np.testing.assert_allclose(planar_rnea(q, v, a, geom, inert, g), M @ a, atol=1e-14)
    np.testing.assert_allclose(planar_forward(q, v, M @ a, geom, inert, g), a, atol=1e-13)
