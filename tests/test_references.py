"""Reference trajectories: values, anchoring, path geometry, and bad input."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from overact_pin.exceptions import InvalidInput
from overact_pin.references import (
    Ramp,
    Reference,
    Step,
    Trajectory,
    as_reference,
    polyline_distance,
)


# ---------------------------------------------------------------------- Ramp
def test_ramp_values_before_and_after_start() -> None:
    ramp = Ramp(direction=(3.0, 4.0), slope=2.0, origin=(1.0, -1.0), t_start=0.5)
    assert ramp.direction == (0.6, 0.8)
    y, v = ramp(0.2)  # before the start: hold the origin
    np.testing.assert_array_equal(y, [1.0, -1.0])
    np.testing.assert_array_equal(v, [0.0, 0.0])
    y, v = ramp(1.5)  # 1 s after the start, 2 m/s along (0.6, 0.8)
    np.testing.assert_allclose(y, [1.0 + 1.2, -1.0 + 1.6], rtol=0, atol=1e-15)
    np.testing.assert_allclose(v, [1.2, 1.6], rtol=0, atol=1e-15)


def test_ramp_from_angle_and_anchoring() -> None:
    ramp = Ramp.from_angle(2 * math.pi / 3)
    np.testing.assert_allclose(ramp.direction, [-0.5, math.sqrt(3) / 2], atol=1e-15)
    assert ramp.slope == 1.0 and ramp.origin is None
    with pytest.raises(InvalidInput, match="has no origin"):
        ramp(0.1)
    anchored = ramp.anchored([0.2, 0.3])
    assert anchored.origin == (0.2, 0.3)
    assert anchored.anchored([9.0, 9.0]) is anchored  # an origin, once set, stays
    np.testing.assert_allclose(anchored(1.0)[0], [0.2 - 0.5, 0.3 + math.sqrt(3) / 2],
                               atol=1e-15)


def test_ramp_path_distance_is_perpendicular_distance_to_the_line() -> None:
    ramp = Ramp(direction=(1.0, 1.0), origin=(0.0, 0.0))
    pts = np.array([[1.0, 1.0], [1.0, 0.0], [-2.0, -1.0], [0.0, 3.0]])
    # distance of (a, b) to the line y = x is |a − b| / √2, on either side and beyond the origin
    expected = np.abs(pts[:, 0] - pts[:, 1]) / math.sqrt(2)
    np.testing.assert_allclose(ramp.path_distance(pts), expected, atol=1e-15)
    np.testing.assert_allclose(ramp.path_direction([0.0, 1.0]), [[2**-0.5, 2**-0.5]] * 2)


def test_ramp_in_3d() -> None:
    ramp = Ramp(direction=(0.0, 0.0, 2.0), slope=0.5, origin=(1.0, 2.0, 3.0))
    assert ramp.m == 3
    np.testing.assert_allclose(ramp(2.0)[0], [1.0, 2.0, 4.0])
    np.testing.assert_allclose(ramp.path_distance([[4.0, 6.0, -7.0]]), [5.0])


# ---------------------------------------------------------------------- Step
def test_step_values_and_path() -> None:
    step = Step(amplitude=(0.0, 0.2), t_step=0.1, origin=(1.0, 0.0))
    np.testing.assert_array_equal(step(0.05)[0], [1.0, 0.0])
    np.testing.assert_array_equal(step(0.1)[0], [1.0, 0.2])
    np.testing.assert_array_equal(step(0.3)[1], [0.0, 0.0])  # no feed-forward
    np.testing.assert_allclose(step.path_distance([[1.5, 7.0]]), [0.5])
    np.testing.assert_allclose(step.path_direction([0.0]), [[0.0, 1.0]])
    assert Step(amplitude=(0.1, 0.0)).anchored([2.0, 3.0]).origin == (2.0, 3.0)


# ---------------------------------------------------------------------- Trajectory
def test_trajectory_finite_difference_rate_matches_the_analytic_rate() -> None:
    circle = Trajectory(lambda t: 0.3 * np.array([np.cos(2 * t), np.sin(2 * t)]))
    for t in (0.0, 0.4, 1.3):
        y, v = circle(t)
        np.testing.assert_allclose(y, 0.3 * np.array([np.cos(2 * t), np.sin(2 * t)]), atol=0)
        np.testing.assert_allclose(v, 0.6 * np.array([-np.sin(2 * t), np.cos(2 * t)]),
                                   rtol=0, atol=1e-8)


def test_trajectory_uses_the_given_velocity_and_default_path_metrics() -> None:
    line = Trajectory(lambda t: np.array([t, 0.0]), velocity=lambda t: np.array([1.0, 0.0]))
    t = np.linspace(0.0, 1.0, 11)
    np.testing.assert_array_equal(line.sample(t)[1], np.tile([1.0, 0.0], (11, 1)))
    # default path distance: to the sampled polyline (here the segment [0, 1] × {0})
    np.testing.assert_allclose(line.path_distance([[0.5, 0.2], [1.3, -0.4]], t), [0.2, 0.5])
    np.testing.assert_allclose(line.path_direction([0.0, 0.5]), [[1.0, 0.0]] * 2)
    still = Trajectory(lambda t: np.array([1.0, 2.0]))
    assert np.all(np.isnan(still.path_direction([0.0, 1.0])))  # no motion: no direction
    with pytest.raises(InvalidInput, match="needs the sample times"):
        line.path_distance([[0.0, 0.0]])


# ---------------------------------------------------------------------- plain callables
def test_as_reference_wraps_a_plain_callable() -> None:
    ref = as_reference(lambda t: (np.array([t, 2 * t]), np.array([1.0, 2.0])))
    assert isinstance(ref, Reference)
    Y, V = ref.sample([0.0, 0.5])
    np.testing.assert_array_equal(Y, [[0.0, 0.0], [0.5, 1.0]])
    np.testing.assert_array_equal(V, [[1.0, 2.0], [1.0, 2.0]])
    ramp = Ramp(direction=(1.0, 0.0))
    assert as_reference(ramp) is ramp


def test_polyline_distance_against_hand_values() -> None:
    P = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    Y = np.array([[0.5, -0.5], [2.0, 0.5], [1.0, 2.0], [-1.0, 0.0]])
    np.testing.assert_allclose(polyline_distance(Y, P), [0.5, 1.0, 1.0, 1.0])
    np.testing.assert_allclose(polyline_distance(Y[:1], P[:1]), [math.sqrt(0.5)])


def test_references_are_frozen() -> None:
    ramp = Ramp(direction=(1.0, 0.0))
    with pytest.raises(dataclasses.FrozenInstanceError):
        ramp.slope = 2.0  # type: ignore[misc]


# ---------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda: Ramp(direction=(0.0, 0.0)), "non-zero vector"),
        (lambda: Ramp(direction=()), "non-zero vector"),
        (lambda: Ramp(direction=(1.0, math.nan)), "non-finite"),
        (lambda: Ramp(direction=(1.0, 0.0), slope=-1.0), "slope"),
        (lambda: Ramp(direction=(1.0, 0.0), slope=math.inf), "slope"),
        (lambda: Ramp(direction=(1.0, 0.0), origin=(0.0, 0.0, 0.0)), r"origin has shape \(3,\)"),
        (lambda: Ramp(direction=(1.0, 0.0), t_start=math.nan), "t_start"),
        (lambda: Ramp.from_angle("north"), "theta"),  # type: ignore[arg-type]
        (lambda: Step(amplitude=(0.0, 0.0)), "non-zero vector"),
        (lambda: Step(amplitude=(0.1, 0.0), t_step=math.inf), "t_step"),
        (lambda: Trajectory(position=3.0), "function of t"),  # type: ignore[arg-type]
        (lambda: Trajectory(lambda t: t, velocity="fast"), "function of t or None"),  # type: ignore[arg-type]
        (lambda: Trajectory(lambda t: t, fd_step=0.0), "fd_step"),
        (lambda: as_reference(42), "expected a Ramp"),  # type: ignore[arg-type]
    ],
)
def test_invalid_construction(build, match) -> None:
    with pytest.raises(InvalidInput, match=match):
        build()


@pytest.mark.parametrize(
    ("fun", "match"),
    [
        (lambda t: (np.array([t, math.nan]), np.zeros(2)), r"y_d at t = 0 s contains non-finite"),
        (lambda t: (np.zeros(2), np.array([math.inf, 0.0])), "ydot_d at t = 0 s contains non-fin"),
        (lambda t: np.zeros(2), "expected a pair"),
        (lambda t: (np.zeros(2), np.zeros(3)), r"ydot_d at t = 0 s has shape \(3,\)"),
        (lambda t: (np.zeros(2), np.zeros(2), 0.0), "expected a pair"),
        (lambda t: (np.zeros(2 if t < 0.2 else 3), np.zeros(2 if t < 0.2 else 3)),
         "changes length"),
    ],
)
def test_bad_reference_output_is_caught_by_sample(fun, match) -> None:
    with pytest.raises(InvalidInput, match=match):
        as_reference(fun).sample([0.0, 0.5])


@pytest.mark.parametrize("ramp", [Ramp.from_angle(0.3, slope=1.0, origin=(0.1, 0.2)),
                                  Ramp((0.6, 0.8, 0.0), slope=0.7, origin=(0.1, 0.2, 0.3),
                                       t_start=0.5)])
def test_ramp_sample_is_the_loop_vectorised(ramp: Ramp) -> None:
    t = np.arange(301) * 0.01
    fast, loop = ramp.sample(t), Reference.sample(ramp, t)  # the base class: sample by sample
    np.testing.assert_array_equal(fast[0], loop[0])
    np.testing.assert_array_equal(fast[1], loop[1])
