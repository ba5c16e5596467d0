import dataclasses
from typing import ClassVar

import numpy as np
import pytest

from overact_pin import Robot
from overact_pin.allocators import DLSParams, EKFParams, available_allocators, make_allocator
from overact_pin.allocators.base import Allocator, AllocatorParams, BatchAllocator
from overact_pin.exceptions import CheckpointError, InvalidInput, UnknownName
from overact_pin.maneuvers import PAPER_Q0, ManeuverSuite
from overact_pin.open_loop import (
    P_COND_LIMIT,
    OpenLoopResult,
    evaluate_batch,
    evaluate_open_loop,
)

ALLOCATORS = available_allocators()


@pytest.fixture(scope="module")
def untuned(planar):
    """The untuned default of spec §2 on the paper's suite (N = 36)."""
    return evaluate_open_loop(planar, EKFParams(), ManeuverSuite())


def _compare(a, b, *, atol_q, atol_criteria=1e-9):
    np.testing.assert_array_equal(a.n_steps, b.n_steps)
    np.testing.assert_array_equal(a.reached, b.reached)
    np.testing.assert_array_equal(a.finite & a.stable, b.finite & b.stable)
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=atol_q)  # NaN padding compares equal
    np.testing.assert_allclose(a.y, b.y, rtol=0, atol=atol_q)
    np.testing.assert_allclose(a.deviation_deg, b.deviation_deg, rtol=0, atol=atol_criteria)
    np.testing.assert_allclose(a.time_to_saturation, b.time_to_saturation, rtol=0,
                               atol=atol_criteria)


# ---------------------------------------------------------------------- batched == reference
@pytest.mark.parametrize("name", ALLOCATORS)
def test_batched_equals_reference_planar(planar, name):
    suite = ManeuverSuite()
    fast = evaluate_open_loop(planar, name, suite)
    ref = evaluate_open_loop(planar, name, suite, method="reference")
    assert (fast.method, ref.method) == ("batched", "reference")
    # the batch uses the closed-form numpy kinematics, the reference Pinocchio: round-off only
    _compare(fast, ref, atol_q=1e-9)
    if name == "ekf":
        np.testing.assert_allclose(fast.p_eig_min, ref.p_eig_min, rtol=1e-6)
        np.testing.assert_allclose(fast.p_eig_max, ref.p_eig_max, rtol=1e-9)
    else:
        assert np.isnan(fast.p_eig_min).all() and np.isnan(ref.p_eig_min).all()


@pytest.mark.parametrize("name", ALLOCATORS)
def test_batched_equals_reference_panda(panda, name):
    # Panda's chain-length reach (1.09 m) overestimates its workspace (≈ 0.95 m from joint 1,
    # spec §3 "unless given"): give a reach the arm attains, so every manoeuvre saturates.
    suite = ManeuverSuite.for_robot(panda, n_directions=6, t_max=1.5, reach=0.9)
    fast = evaluate_open_loop(panda, name, suite)
    ref = evaluate_open_loop(panda, name, suite, method="reference")
    if name == "qp":  # the QP honours the joint limits (issue 10 item 4): in direction 4 joint 2
        # stops at its 1.7628 rad limit short of the 0.9 m sphere
        assert fast.reached.tolist() == [True] * 4 + [False, True]
        assert abs(fast.q[4, fast.n_steps[4] - 1, 1] - panda.q_limits[1, 1]) < 1e-9
    else:
        assert fast.reached.all()
    # The QP allocator's active-set solver (DAQP) turns the 1e-16 differences between the
    # numpy and Pinocchio kinematics into ~5e-9 rad over a manoeuvre, and into 1.4e-7 rad once a
    # joint-limit bound becomes active (direction 4, joint 2): bounded at 1e-6.
    _compare(fast, ref, atol_q=1e-6 if name == "qp" else 1e-9)


@pytest.mark.parametrize("name", ALLOCATORS)
def test_batched_equals_reference_under_the_envelope_rule(panda, name):
    """The general rule (envelope, joint limits, stall) on the Panda's default suite: the two
    paths end every manoeuvre at the same sample for the same reason."""
    suite = ManeuverSuite(n_directions=6, t_max=2.0)
    fast = evaluate_open_loop(panda, name, suite, backend="numpy")
    ref = evaluate_open_loop(panda, name, suite, method="reference", backend="numpy")
    assert fast.saturation_rule == ref.saturation_rule == "envelope"
    assert fast.end_reason.tolist() == ref.end_reason.tolist()
    np.testing.assert_array_equal(fast.saturation_distance, ref.saturation_distance)
    _compare(fast, ref, atol_q=1e-6 if name == "qp" else 1e-9)


def test_batched_equals_reference_on_the_cmg_cluster():
    cmg = Robot.cmg_pyramid()
    suite = ManeuverSuite(n_directions=8, t_max=4.0)
    for name in ("ekf", "sr_dither"):
        fast = evaluate_open_loop(cmg, name, suite, backend="numpy")
        ref = evaluate_open_loop(cmg, name, suite, method="reference", backend="numpy")
        assert fast.end_reason.tolist() == ref.end_reason.tolist()
        _compare(fast, ref, atol_q=1e-9)


def test_round_off_at_an_exact_singularity_is_amplified(planar):
    """Started exactly folded (q = (0, π, π)) with the command (−1, sin π): the EKF without κ
    escapes only through the 1.2e-16 cross-track component of the command, so the escape time
    depends on round-off: the test says so and only bounds what is robust."""
    suite = ManeuverSuite(q0=(0.0, np.pi, np.pi), n_directions=4)
    p = EKFParams(kappa=False)
    fast = evaluate_open_loop(planar, p, suite)
    ref = evaluate_open_loop(planar, p, suite, method="reference")
    np.testing.assert_array_equal(fast.reached, ref.reached)
    np.testing.assert_array_equal(fast.n_steps[[0, 1, 3]], ref.n_steps[[0, 1, 3]])
    assert 1.0 < fast.time_to_saturation[2] < 5.0 and 1.0 < ref.time_to_saturation[2] < 5.0


# ---------------------------------------------------------------------- the paper's suite
def test_untuned_default_reaches_saturation_everywhere(untuned):
    assert untuned.reached.all()
    assert untuned.feasible
    assert 1.3 <= untuned.mean_time_to_saturation <= 1.6
    assert untuned.time_to_saturation.min() >= 1.194  # |Δy| ≤ V Ts per step: no shortcut
    np.testing.assert_allclose(untuned.criteria, [untuned.max_deviation_deg,
                                                  untuned.mean_time_to_saturation])


def test_untuned_default_deviates_at_the_folded_singularity(planar, untuned):
    """θ = 120° (i = 12) and θ = 340° (i = 34) pass |y| = 0.4 m next to a folded configuration
    (det JJᵀ < 1e-3 m⁴ there, 0.0192 at q0) and deviate most there; every other direction
    stays far from it and keeps below 10°."""
    big = np.flatnonzero(untuned.deviation_deg > 10.0)
    assert big.tolist() == [12, 34]
    assert untuned.deviation_deg[12] > 90.0 and untuned.worst_direction == 12
    for i in range(36):
        k = untuned.n_steps[i] + 1
        y = untuned.y[i, :k]
        _, J, _ = planar.kinematics_batch(untuned.q[i, :k])
        det = np.linalg.det(J @ np.swapaxes(J, 1, 2))
        inner = np.linalg.norm(y, axis=1) < 1.0  # before the stretched end
        if i in (12, 34):
            j = int(np.argmin(np.where(inner, det, np.inf)))
            assert det[j] < 1e-3
            assert np.linalg.norm(y[j]) == pytest.approx(0.4, abs=0.01)
            dy = np.diff(y, axis=0)
            cos = dy @ untuned.directions[i] / np.linalg.norm(dy, axis=1)
            worst_step = int(np.argmin(cos))
            assert np.linalg.norm(y[worst_step + 1]) == pytest.approx(0.4, abs=0.01)
        else:
            assert det[inner].min() > 2e-3


def test_a_setting_stuck_at_a_singularity_gets_the_penalty(planar):
    """From the folded q = (0, π, π) the command +x is exactly radial: the pseudo-inverse and the
    EKF without κ cannot move (penalty time, full length, no crash); the κ term escapes."""
    suite = ManeuverSuite(q0=(0.0, np.pi, np.pi), n_directions=4)
    for spec in ("pinv", EKFParams(kappa=False)):
        res = evaluate_open_loop(planar, spec, suite)
        assert not res.reached[0]
        assert res.time_to_saturation[0] == suite.penalty_time
        assert res.n_steps[0] == suite.n_steps_max
        assert res.deviation_deg[0] == 0.0  # it never moved
        assert res.feasible
        assert res.mean_time_to_saturation > 0.25 * suite.penalty_time
    escaped = evaluate_open_loop(planar, EKFParams(), suite)
    assert escaped.reached.all() and escaped.time_to_saturation[0] < 2.0


# ---------------------------------------------------------------------- result contents
def test_result_arrays(planar, untuned):
    suite = untuned.suite
    N, K = 36, suite.n_steps_max
    assert untuned.t.shape == (K + 1,) and untuned.t[1] == pytest.approx(0.01)
    assert untuned.q.shape == (N, K + 1, 3) and untuned.y.shape == (N, K + 1, 2)
    assert untuned.ydot.shape == (N, K + 1, 2)
    np.testing.assert_array_equal(untuned.ydot_d, suite.speed * untuned.directions)
    np.testing.assert_allclose(untuned.directions, suite.directions(2))
    for i in (0, 12):
        k = untuned.n_steps[i]
        assert np.isfinite(untuned.q[i, : k + 1]).all()
        assert np.isnan(untuned.q[i, k + 1 :]).all() and np.isnan(untuned.ydot[i, k + 1 :]).all()
        np.testing.assert_array_equal(untuned.ydot[i, 0], [0.0, 0.0])
        np.testing.assert_allclose(untuned.ydot[i, 1 : k + 1],
                                   np.diff(untuned.y[i, : k + 1], axis=0) / suite.ts)
        np.testing.assert_allclose(untuned.y[i, : k + 1], planar.kinematics_batch(
            untuned.q[i, : k + 1])[0], atol=1e-14)
        radius = np.linalg.norm(untuned.y[i, k])
        assert radius >= 0.995 * 1.2 > np.linalg.norm(untuned.y[i, k - 1])
        assert untuned.time_to_saturation[i] == pytest.approx(k * suite.ts, abs=1e-12)
    # deviation from its definition (spec §3)
    dy = np.diff(untuned.y[5, : untuned.n_steps[5] + 1], axis=0)
    cos = dy @ untuned.directions[5] / np.linalg.norm(dy, axis=1)
    assert untuned.deviation_deg[5] == pytest.approx(np.degrees(np.arccos(cos.min())), abs=1e-9)
    assert untuned.allocator == "ekf" and untuned.params["rd"][-1] == 2.5e-3
    assert untuned.p_eig_min.min() > 0 and untuned.p_eig_max.max() < 1e-3


def test_save_load_roundtrip(tmp_path, untuned):
    untuned.save(tmp_path / "ol")
    back = OpenLoopResult.load(tmp_path / "ol")
    for f in dataclasses.fields(OpenLoopResult):
        a, b = getattr(untuned, f.name), getattr(back, f.name)
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b, err_msg=f.name)
            assert a.dtype == b.dtype, f.name
        else:
            assert a == b, f.name
    assert back.max_deviation_deg == untuned.max_deviation_deg and back.feasible


def test_a_result_saved_before_the_end_reasons_loads_with_the_radius_rules(tmp_path, untuned):
    import json

    untuned.save(tmp_path / "ol")
    meta = json.loads((tmp_path / "ol.json").read_text(encoding="utf-8"))
    for key in ("end_reason", "saturation_distance", "saturation_rule"):
        del meta["fields"][key]
    (tmp_path / "ol.json").write_text(json.dumps(meta), encoding="utf-8")
    back = OpenLoopResult.load(tmp_path / "ol")
    assert back.end_reason.tolist() == untuned.end_reason.tolist() == ["envelope"] * 36
    assert back.saturation_rule == "radius"
    np.testing.assert_allclose(back.saturation_distance, untuned.saturation_distance, rtol=1e-12)


def test_load_corrupted_is_detected(tmp_path, untuned):
    untuned.save(tmp_path / "ol")
    (tmp_path / "ol.npz").write_bytes(b"not a zip")
    with pytest.raises(CheckpointError, match="corrupted"):
        OpenLoopResult.load(tmp_path / "ol")


def test_plot(untuned):
    fig = untuned.plot()
    assert len(fig.axes) == 3
    assert fig.axes[0].get_ylabel() == "max deviation [deg]"
    assert len(fig.axes[2].lines) >= 36  # one path per direction


# ---------------------------------------------------------------------- stability monitor
def test_unstable_covariance_is_infeasible(planar):
    """Rd = 1e-200: the posterior P is singular at working precision (condition number
    ≫ P_COND_LIMIT) from the first step, in both implementations."""
    p = EKFParams(qd=(1e-4,) * 8, rd=(1e-200,) * 8)
    suite = ManeuverSuite(n_directions=4)
    for method in ("batched", "reference"):
        res = evaluate_open_loop(planar, p, suite, method=method)
        assert not res.feasible and not res.stable.any() and res.finite.all()
        np.testing.assert_array_equal(res.time_to_saturation, suite.penalty_time)
        assert (res.p_eig_min < res.p_eig_max / P_COND_LIMIT).all()
    ev = evaluate_batch(planar, [EKFParams(), p], suite)
    assert ev.feasible.tolist() == [True, False]


@dataclasses.dataclass(frozen=True)
class _FaultyParams(AllocatorParams):
    nan_at: int = -1  # step from which the rates are NaN (-1: never)
    bad_p_at: int = -1  # step from which the monitor reports λ_min < 0


class _FaultyBatch(BatchAllocator):
    def _reset(self, Q0):
        self._k = np.zeros(self.size, dtype=int)
        self._nan = np.array([p.nan_at for p in self.params])
        self._bad = np.array([p.bad_p_at for p in self.params])

    def step(self, Q, Ydot_d, kin):
        J = kin[1]
        out = (np.swapaxes(J, 1, 2) @ np.linalg.solve(J @ np.swapaxes(J, 1, 2),
                                                       Ydot_d[..., None]))[..., 0]
        out[(self._nan >= 0) & (self._k >= self._nan)] = np.nan
        self._k += 1
        return out

    def _keep(self, mask):
        self._k, self._nan, self._bad = self._k[mask], self._nan[mask], self._bad[mask]

    def monitor(self):
        bad = (self._bad >= 0) & (self._k - 1 >= self._bad)
        return {"p_eig_min": np.where(bad, -1.0, 1e-6), "p_eig_max": np.full(self.size, 1e-3),
                "finite": np.ones(self.size, dtype=bool)}


class _Faulty(Allocator):
    name: ClassVar[str] = "faulty"
    Params: ClassVar[type[AllocatorParams]] = _FaultyParams

    def _reset(self, q0):
        self._k = 0
        self._lo: list[float] = []

    def _step(self, q, ydot_d):
        J = self.robot.jacobian(q)
        out = J.T @ np.linalg.solve(J @ J.T, ydot_d)
        p = self.params
        self._lo.append(-1.0 if 0 <= p.bad_p_at <= self._k else 1e-6)
        if 0 <= p.nan_at <= self._k:
            out = out * np.nan
        self._k += 1
        return out

    def monitor(self):
        k = len(self._lo)
        return {"p_eig_min": np.array(self._lo), "p_eig_max": np.full(k, 1e-3),
                "finite": np.ones(k, dtype=bool)}

    def _make_batch(self, params):
        return _FaultyBatch(self.robot, self.ts, params)


@pytest.mark.parametrize("method", ["batched", "reference"])
@pytest.mark.parametrize(("params", "finite", "stable"), [
    (_FaultyParams(nan_at=20), False, True),
    (_FaultyParams(bad_p_at=20), True, False),
])
def test_failing_rows_end_with_the_penalty(planar, method, params, finite, stable):
    alloc = _Faulty(planar, params=params)
    suite = ManeuverSuite(n_directions=3)
    res = evaluate_open_loop(planar, alloc, suite, method=method)
    assert not res.feasible
    assert res.finite.tolist() == [finite] * 3 and res.stable.tolist() == [stable] * 3
    np.testing.assert_array_equal(res.n_steps, 20)  # the failing step is not applied
    np.testing.assert_array_equal(res.time_to_saturation, suite.penalty_time)
    assert not res.reached.any() and np.isfinite(res.q[:, :21]).all()
    assert np.isnan(res.q[:, 21:]).all() and (res.deviation_deg < 5.0).all()


# ---------------------------------------------------------------------- batches of settings
def test_evaluate_batch_rows_do_not_depend_on_neighbours(planar):
    """Each individual's criteria are bit-identical alone, in a batch, in any chunk (numpy
    backend: the compiled manoeuvre kernel and the compiled single step agree to ~1e-14, which
    tests/kernels/test_backend_wiring.py bounds)."""
    suite = ManeuverSuite(n_directions=12, t_max=2.0)
    rng = np.random.default_rng(3)
    base = EKFParams.default(3, 2)
    params = [EKFParams(qd=tuple(np.array(base.qd) * 10 ** rng.uniform(-2, 2, 8)),
                        rd=tuple(np.array(base.rd) * 10 ** rng.uniform(-2, 2, 8)))
              for _ in range(7)]
    whole = evaluate_batch(planar, params, suite, backend="numpy")
    assert whole.criteria.shape == (7, 2) and whole.deviation_deg.shape == (7, 12)
    parts = [evaluate_batch(planar, params[a:b], suite, backend="numpy")
             for a, b in ((0, 1), (1, 4), (4, 7))]
    np.testing.assert_array_equal(np.concatenate([p.criteria for p in parts]), whole.criteria)
    np.testing.assert_array_equal(np.concatenate([p.feasible for p in parts]), whole.feasible)
    for i in (0, 5):
        single = evaluate_open_loop(planar, params[i], suite, backend="numpy")
        np.testing.assert_array_equal(single.criteria, whole.criteria[i])
        np.testing.assert_array_equal(single.deviation_deg, whole.deviation_deg[i])
        np.testing.assert_array_equal(single.time_to_saturation, whole.time_to_saturation[i])
        assert single.feasible == whole.feasible[i]


# ---------------------------------------------------------------------- inputs
def test_allocator_specifications(planar):
    suite = ManeuverSuite(n_directions=4, t_max=0.5)
    by_name = evaluate_open_loop(planar, "dls", suite)
    by_params = evaluate_open_loop(planar, DLSParams(), suite)
    by_object = evaluate_open_loop(planar, make_allocator("dls", planar), suite)
    for res in (by_params, by_object):
        assert res.allocator == "dls"
        np.testing.assert_array_equal(res.q, by_name.q)
    default_suite = evaluate_open_loop(planar, "pinv")
    assert default_suite.suite == ManeuverSuite(q0=PAPER_Q0)  # for_robot: q0 recorded
    bare = evaluate_open_loop(planar, "pinv", ManeuverSuite())  # q0 = None: the robot's
    np.testing.assert_array_equal(bare.q, default_suite.q)


@pytest.mark.parametrize(("spec", "err", "match"), [
    ("nope", UnknownName, r"unknown allocator 'nope'; valid names: dls, ekf"),
    (3.0, InvalidInput, r"allocator_or_params = 3.0, expected an Allocator, an allocator name"),
    (_FaultyParams(), UnknownName, r"no allocator takes parameters of type _FaultyParams"),
])
def test_invalid_allocator_specification(planar, spec, err, match):
    with pytest.raises(err, match=match):
        evaluate_open_loop(planar, spec, ManeuverSuite(n_directions=2))


def test_invalid_inputs(planar, panda):
    suite = ManeuverSuite(n_directions=2)
    with pytest.raises(InvalidInput, match=r"allocator ts = 0.02 s differs from the suite's"):
        evaluate_open_loop(planar, make_allocator("pinv", planar, ts=0.02), suite)
    with pytest.raises(InvalidInput, match=r"allocator_or_params is built for a robot with "
                       r"n = 7, m = 3; robot 'planar_3r' has n = 3, m = 2"):
        evaluate_open_loop(planar, make_allocator("pinv", panda), suite)
    with pytest.raises(InvalidInput, match=r"suite q0 has 3 entries, robot 'panda' has n = 7"):
        evaluate_open_loop(panda, "pinv", ManeuverSuite(q0=PAPER_Q0, n_directions=2))
    with pytest.raises(UnknownName, match=r"unknown method 'fast'"):
        evaluate_open_loop(planar, "pinv", suite, method="fast")  # type: ignore[arg-type]
    with pytest.raises(InvalidInput, match=r"params_list is empty"):
        evaluate_batch(planar, [], suite)
    with pytest.raises(InvalidInput, match=r"params_list\[1\] is a DLSParams, expected EKFParams"):
        evaluate_batch(planar, [EKFParams(), DLSParams()], suite)


def test_another_robot_four_joint_arm(four_joint_urdf):
    """A user's 4-joint planar arm (n = 4, m = 2): default q0, both paths agree."""
    from overact_pin import Robot

    robot = Robot.from_urdf(four_joint_urdf, "tip", output="xy")
    suite = ManeuverSuite.for_robot(robot, n_directions=8, t_max=2.0)
    assert len(suite.q0) == 4 and suite.saturation_radius(robot) == pytest.approx(0.995 * 1.2)
    fast = evaluate_open_loop(robot, "ekf", suite)
    ref = evaluate_open_loop(robot, "ekf", suite, method="reference")
    _compare(fast, ref, atol_q=1e-9)
    assert fast.q.shape == (8, suite.n_steps_max + 1, 4) and fast.feasible


def test_manoeuvres_starting_saturated(planar):
    """Started beyond the saturation radius (q = 0, |y| = 1.2 m): time 0, no step, no crash."""
    suite = ManeuverSuite(q0=(0.0, 0.0, 0.0), n_directions=3)
    for method in ("batched", "reference"):
        res = evaluate_open_loop(planar, "ekf", suite, method=method)
        assert res.reached.all() and res.feasible
        np.testing.assert_array_equal(res.time_to_saturation, 0.0)
        np.testing.assert_array_equal(res.n_steps, 0)
        np.testing.assert_array_equal(res.deviation_deg, 0.0)
        assert np.isnan(res.p_eig_min).all() and np.isnan(res.q[:, 1:]).all()


def test_evaluate_batch_screened_monitor_gives_the_eigenvalue_verdict(planar, monkeypatch):
    """evaluate_batch's screened monitor (eigenvalues only for the rows a sufficient test does
    not clear) gives the numbers of the exact eigenvalue monitor, bit for bit, also for
    settings far outside the search space whose covariance fails the monitor."""
    from overact_pin.allocators import Health, ekf

    rng = np.random.default_rng(5)
    params = [EKFParams(qd=10.0 ** rng.uniform(-13, 1, 8), rd=10.0 ** rng.uniform(-15, 1, 8))
              for _ in range(12)]
    suite = ManeuverSuite(n_directions=6)
    calls = []
    real = ekf.BatchEKF.screened_monitor

    def counted(self, bound, cond_limit):
        out = real(self, bound, cond_limit)
        calls.append(int(out["certified"].sum()))
        return out

    monkeypatch.setattr(ekf.BatchEKF, "screened_monitor", counted)
    fast = evaluate_batch(planar, params, suite, backend="numpy")
    # the exact monitor: health ignores the bound, so every row gets its eigenvalues
    monkeypatch.setattr(ekf.BatchEKF, "health",
                        lambda self, **_: Health.from_record(self.monitor()))
    exact = evaluate_batch(planar, params, suite, backend="numpy")
    assert sum(calls) > 0  # the screen was used and cleared rows
    assert 0 < fast.feasible.sum() < len(params)  # both verdicts occur
    for f in dataclasses.fields(fast):
        np.testing.assert_array_equal(getattr(fast, f.name), getattr(exact, f.name),
                                      err_msg=f.name)
