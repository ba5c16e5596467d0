"""The saturation rule of the manoeuvre suite (issues 13 item 5, 17 item 3, 10 item 4).

The envelope estimate against the CMG pyramid's closed form and a brute-force sample; the
joint-limit and stall ends; the planar arm's radius rule and numbers unchanged.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from overact_pin import Robot, make_allocator
from overact_pin.allocators import EKFParams
from overact_pin.maneuvers import ManeuverSuite
from overact_pin.open_loop import END_REASONS, SaturationRule, evaluate_open_loop
from overact_pin.open_loop.batched import simulate_batch
from overact_pin.open_loop.reference import simulate_reference
from overact_pin.open_loop.saturation import LIMIT_TOLERANCE, ray_sphere_distance
from overact_pin.robot import envelope_distances, envelope_is_ball
from overact_pin.systems.cmg import envelope_axes, singular_gimbal_angles

REFERENCE = Path(__file__).parent / "data" / "reproduce_seed0.json"

#: The six axis directions, in the order of ``envelope_axes``' keys.
AXES = {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0), "+z": (0, 0, 1),
        "-z": (0, 0, -1)}

#: Agreement of the numerical envelope with the closed form (measured: ~4e-13 relative).
ENVELOPE_RTOL = 1e-9


@pytest.fixture(scope="module")
def cmg() -> Robot:
    return Robot.cmg_pyramid()


# ---------------------------------------------------------------------- the envelope estimate
def test_cmg_envelope_along_the_axes_matches_the_closed_form(cmg):
    dirs = np.array(list(AXES.values()), dtype=float)
    s = envelope_distances(cmg, np.zeros(4), dirs)  # from h(0) = 0, the envelope's centre
    closed = np.array([envelope_axes()[k] for k in AXES])
    np.testing.assert_allclose(s, closed, rtol=ENVELOPE_RTOL)
    assert closed[0] == pytest.approx(3.1549, abs=1e-4) and closed[4] == pytest.approx(3.2658,
                                                                                        abs=1e-4)
    # the suite's saturation distances along the axes: the fraction of the closed form
    suite = ManeuverSuite(q0=(0.0,) * 4)
    rule = SaturationRule.build(cmg, suite, np.zeros(4), dirs)
    assert rule.kind == "envelope"
    np.testing.assert_allclose(rule.distance, suite.saturation_fraction * closed,
                               rtol=ENVELOPE_RTOL)


def test_cmg_envelope_scales_with_h0_and_beta():
    robot = Robot.cmg_pyramid(beta=np.deg2rad(45.0), h0=2.0)
    dirs = np.array([AXES["+x"], AXES["-z"]], dtype=float)
    closed = envelope_axes(beta=np.deg2rad(45.0), h0=2.0)
    np.testing.assert_allclose(envelope_distances(robot, np.zeros(4), dirs),
                               [closed["+x"], closed["-z"]], rtol=ENVELOPE_RTOL)


def test_envelope_estimate_is_attained_and_not_beaten_by_brute_force(panda):
    """Every returned distance is a point of the ray reached within the limits (checked by the
    estimator); no configuration of 200 000 sampled within the limits gets farther along a ray
    than the estimate (to within the samples' 2 cm offset from the ray)."""
    suite = ManeuverSuite(n_directions=6)
    q0 = suite.initial_configuration(panda)
    dirs = suite.directions(3)
    s = envelope_distances(panda, q0, dirs)
    assert np.all(s > 0.2)
    lim = panda.q_limits
    Q = np.random.default_rng(5).uniform(lim[:, 0], lim[:, 1], size=(200_000, panda.n))
    rel = panda.output_batch(Q) - panda.output(q0)
    for d, si in zip(dirs, s, strict=True):
        along = rel @ d
        perp = np.linalg.norm(rel - along[:, None] * d, axis=1)
        near = perp < 0.02
        assert near.sum() > 50
        assert along[near].max() <= si + 0.02  # 2 cm off the ray: at most ~2 cm farther


def test_envelope_estimate_is_kept_per_robot_and_checked(cmg):
    dirs = np.array([AXES["+z"]], dtype=float)
    a = envelope_distances(cmg, np.zeros(4), dirs)
    a[0] = -1.0  # a copy: the kept value does not change
    assert envelope_distances(cmg, np.zeros(4), dirs)[0] > 3.0
    with pytest.raises(Exception, match=r"directions must be unit vectors"):
        envelope_distances(cmg, np.zeros(4), [[1.0, 1.0, 0.0]])
    with pytest.raises(Exception, match=r"q0 has shape \(3,\), expected \(4,\)"):
        envelope_distances(cmg, np.zeros(3), dirs)


def test_ray_sphere_distance():
    d = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]])
    np.testing.assert_allclose(ray_sphere_distance(np.array([0.5, 0.0]), d, np.zeros(2), 1.0),
                               [0.5, 1.5, np.sqrt(0.75)], rtol=1e-15)


def test_which_envelopes_are_balls(planar, panda, cmg, four_joint_urdf):
    assert envelope_is_ball(planar) and envelope_is_ball(Robot.from_urdf(four_joint_urdf, "tip",
                                                                         output="xy"))
    assert not envelope_is_ball(panda) and not envelope_is_ball(cmg)
    assert ManeuverSuite().rule_for(planar) == "radius"
    assert ManeuverSuite().rule_for(panda) == "envelope"
    assert ManeuverSuite(reach=0.9).rule_for(panda) == "radius"  # a reach declares the ball
    assert ManeuverSuite(saturation_rule="envelope").rule_for(planar) == "envelope"
    assert ManeuverSuite(saturation_rule="radius").rule_for(cmg) == "radius"


# ---------------------------------------------------------------------- manoeuvres on the CMG
@pytest.mark.parametrize("allocator", ["ekf", "sr_dither"])
def test_cmg_manoeuvres_end_at_the_envelope(cmg, allocator):
    suite = ManeuverSuite(q0=(0.0,) * 4, n_directions=12)
    res = evaluate_open_loop(cmg, allocator, suite)
    assert res.saturation_rule == "envelope" and res.end_reason.tolist() == ["envelope"] * 12
    assert res.reached.all() and res.feasible
    np.testing.assert_allclose(
        res.saturation_distance,
        suite.saturation_fraction * envelope_distances(cmg, np.zeros(4), res.directions))
    for i in range(12):
        k = res.n_steps[i]
        progress = (res.y[i, : k + 1] - res.y[i, 0]) @ res.directions[i]
        assert progress[k] >= res.saturation_distance[i] > progress[k - 1]
        assert res.time_to_saturation[i] == pytest.approx(k * suite.ts)
    # the envelope lies 3.15–3.27 h0 away and V = 1 h0/s: about 3.2 s to saturation
    assert 3.0 < res.mean_time_to_saturation < 3.6


def test_cmg_pseudo_inverse_stalls_along_the_lost_direction(cmg):
    """At the internal singularity of singular direction x, the command ±x is lost: the
    pseudo-inverse cannot move (a stall from the first sample: penalty time, not saturated);
    the SR-dither inverse leaves it and saturates."""
    q0 = singular_gimbal_angles([1, 0, 0], [1, -1, 1, 1])
    dirs = np.array([[1.0, 0.0, 0.0]])
    suite = ManeuverSuite(q0=tuple(q0))
    rule = SaturationRule.build(cmg, suite, q0, dirs)
    for alloc_name, reason in (("pinv", "stall"), ("sr_dither", "envelope")):
        alloc = make_allocator(alloc_name, cmg)
        runs = simulate_batch(cmg, alloc.batched(1), q0, dirs, suite, rule, record=True)
        ref = simulate_reference(cmg, alloc, q0, dirs, suite, rule)
        assert runs.end_reason.tolist() == ref.end_reason.tolist() == [reason]
        if reason == "stall":
            assert runs.n_steps[0] == 0 and not runs.reached[0]
            assert runs.time[0] == suite.penalty_time
            assert np.isnan(runs.y[0, 1:]).all()  # nothing after the end is kept


# ---------------------------------------------------------------------- joint limits, stalls
def test_pseudo_inverse_on_the_panda_stops_at_joint_limits(panda):
    suite = ManeuverSuite(n_directions=6)
    res = evaluate_open_loop(panda, "pinv", suite)
    ref = evaluate_open_loop(panda, "pinv", suite, method="reference")
    assert res.end_reason.tolist() == ref.end_reason.tolist()
    limited = np.flatnonzero(res.end_reason == "joint_limit")
    assert limited.size >= 1 and res.reached[limited].all()
    pinv = make_allocator("pinv", panda)
    lim = panda.q_limits
    for i in limited:
        k = res.n_steps[i]
        q = res.q[i, k]
        assert np.all(q >= lim[:, 0]) and np.all(q <= lim[:, 1]) and np.isnan(res.q[i, k + 1]).all()
        q_next = q + suite.ts * pinv.step(q, suite.speed * res.directions[i])  # stateless
        beyond = np.maximum(lim[:, 0] - q_next, q_next - lim[:, 1])
        assert beyond.max() > LIMIT_TOLERANCE  # the next step would cross a limit
        assert res.time_to_saturation[i] == pytest.approx(k * suite.ts)
    # every joint stays within its limits along every manoeuvre
    Q = res.q[np.isfinite(res.q[..., 0])]
    assert np.all(Q >= lim[:, 0]) and np.all(Q <= lim[:, 1])


def test_a_stall_ends_at_the_first_slow_sample_with_the_penalty(planar):
    """The planar arm folded at q = (0, π, π) under the envelope rule: along ±x the pseudo-inverse
    cannot move (stall at sample 0); the radius rule (its default) runs to t_max instead."""
    general = ManeuverSuite(q0=(0.0, np.pi, np.pi), n_directions=4, saturation_rule="envelope")
    for method in ("batched", "reference"):
        res = evaluate_open_loop(planar, "pinv", general, method=method)
        assert res.end_reason[[0, 2]].tolist() == ["stall", "stall"]
        assert res.n_steps[0] == 0 and res.time_to_saturation[0] == general.penalty_time
        assert not res.reached[0] and res.deviation_deg[0] == 0.0
    paper = ManeuverSuite(q0=(0.0, np.pi, np.pi), n_directions=4)
    assert evaluate_open_loop(planar, "pinv", paper).end_reason[0] == "t_max"


def test_a_stall_after_moving_keeps_the_deviation_before_it(planar):
    """A sluggish EKF (its output-tracking variance 1e4 × the default): the output follows, then
    slows below 10 % of V near the edge; a stall ends it at the first sample of the slow
    stretch, after it had moved."""
    suite = ManeuverSuite(n_directions=4, saturation_rule="envelope", stall_time=0.2)
    slow = EKFParams(rd=(1e-4, 1e-4, 1e-8, 1e-8, 1e-8, 2.5e-3, 2.5e-3, 2.5e-3))
    res = evaluate_open_loop(planar, slow, suite)
    ref = evaluate_open_loop(planar, slow, suite, method="reference")
    assert res.end_reason.tolist() == ref.end_reason.tolist()
    np.testing.assert_array_equal(res.n_steps, ref.n_steps)
    np.testing.assert_allclose(res.deviation_deg, ref.deviation_deg, atol=1e-9)
    stalled = np.flatnonzero(res.end_reason == "stall")
    assert stalled.size >= 1
    for i in stalled:
        k = res.n_steps[i]
        assert k > 100 and res.deviation_deg[i] > 0.0 and not res.reached[i]
        assert np.isnan(res.y[i, k + 1:]).all() and np.isfinite(res.y[i, k]).all()


def test_end_reasons_are_known(untuned_planar):
    assert set(untuned_planar.end_reason.tolist()) <= set(END_REASONS)
    assert untuned_planar.end_counts["envelope"] == 36


# ---------------------------------------------------------------------- the planar arm unchanged
@pytest.fixture(scope="module")
def untuned_planar(planar):
    return evaluate_open_loop(planar, EKFParams(), ManeuverSuite(), backend="numpy")


def test_planar_default_suite_gives_the_pinned_numbers(untuned_planar):
    """The untuned EKF on the paper's suite: the numbers of tests/data/reproduce_seed0.json."""
    pinned = json.loads(REFERENCE.read_text(encoding="utf-8"))["full"]["open_loop"]
    pinned = pinned["untuned_default"]
    assert untuned_planar.saturation_rule == "radius"
    assert untuned_planar.max_deviation_deg == pinned["max_deviation_deg"]
    assert untuned_planar.mean_time_to_saturation == pinned["mean_time_to_saturation_s"]
    assert untuned_planar.worst_direction == pinned["worst_direction"]


def test_plot_shows_the_end_reasons(panda):
    res = evaluate_open_loop(panda, "pinv", ManeuverSuite(n_directions=6, t_max=2.0))
    fig = res.plot()
    labels = [t.get_text() for t in fig.axes[1].get_legend().get_texts()]
    n_lim = int(np.sum(res.end_reason == "joint_limit"))
    assert n_lim >= 1 and f"joint limit ({n_lim})" in labels
    path_labels = [t.get_text() for t in fig.axes[2].get_legend().get_texts()]
    assert "saturation along each d (envelope)" in path_labels
