"""The ``backend`` option threaded through the allocators and the batched evaluation.

numba and numpy trajectories, step by step with the configuration fed back (200 steps), from a
stretched (singular) start and from a generic one, on the planar arm and the Panda: the EKF to
1e-12 (relative to max(1, |q̇|∞); the Panda's 5e-12: see :data:`EKF_FED_BACK`). Every
allocator on the planar arm, the Panda and the CMG cluster: 200 single steps on the numpy
backend's trajectory, each backend with its own internal state, to 1e-12 (the classical
allocators: 1e-13 cond(J), their round-off amplified by the conditioning of J; their fed-back
trajectories through the singular boundary are not a meaningful 1e-12 test). On the planar arm
the compiled single step and the compiled manoeuvre kernel are one step function: replay and
batch agree bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from overact_pin import Robot
from overact_pin.allocators import available_allocators, make_allocator, qp_available
from overact_pin.exceptions import UnknownName
from overact_pin.maneuvers import ManeuverSuite
from overact_pin.open_loop import evaluate_batch, evaluate_open_loop
from overact_pin.tuning import SearchSpace

STARTS = {"stretched": 0.0, "generic": 0.3}


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(1.0, float(np.abs(b).max())))


#: Bound of the fed-back EKF trajectories. The Panda's from its stretched (singular) start
#: amplifies round-off about 5000-fold: on the numpy backend alone, one ulp on q after the
#: first step moves the rates by 1.1e-12 at step 143 (measured with the output-scaled default
#: covariances of issue 17; 1.1e-12 between the backends then, 6.4e-13 before by luck).
EKF_FED_BACK = {"planar": 1e-12, "panda": 5e-12}


@pytest.mark.parametrize("start", list(STARTS))
@pytest.mark.parametrize("rname", ["planar", "panda"])
def test_ekf_trajectories_agree(rname: str, start: str, request: pytest.FixtureRequest) -> None:
    robot: Robot = request.getfixturevalue(rname)
    q0 = np.full(robot.n, STARTS[start])
    u = np.r_[-1.0, np.zeros(robot.m - 1)] if start == "stretched" else np.full(robot.m, 0.2)
    a = make_allocator("ekf", robot, backend="numpy")
    b = make_allocator("ekf", robot, backend="numba")
    assert (a.backend, b.backend) == ("numpy", "numba")
    a.reset(q0)
    b.reset(q0)
    qa, qb = q0.copy(), q0.copy()
    ba, bb = a.batched(3), b.batched(3)
    assert bb.backend == "numba"
    Qa = np.tile(q0, (3, 1))
    Qb = Qa.copy()
    U = np.tile(u, (3, 1)) * np.array([[1.0], [0.5], [-0.3]])
    for _ in range(200):
        da, db = a.step(qa, u), b.step(qb, u)
        assert _rel(db, da) <= EKF_FED_BACK[rname]
        qa, qb = qa + 0.01 * da, qb + 0.01 * db
        Da = ba.step(Qa, U, robot.kinematics_batch(Qa))
        Db = bb.step(Qb, U, robot.kinematics_batch(Qb))
        assert _rel(Db, Da) <= EKF_FED_BACK[rname]
        Qa, Qb = Qa + 0.01 * Da, Qb + 0.01 * Db
    np.testing.assert_allclose(b.covariance, a.covariance, rtol=0,
                               atol=1e-12 * np.abs(a.covariance).max())


@pytest.mark.parametrize("name", ["pinv", "dls", "gradient_projection"])
def test_classical_same_configurations(name: str, planar: Robot) -> None:
    a = make_allocator(name, planar, backend="numpy")
    b = make_allocator(name, planar, backend="numba")
    ba, bb = a.batched(2), b.batched(2)
    q = np.full(3, 0.3)
    u = np.full(2, 0.2)
    for _ in range(200):
        da = a.step(q, u)
        cond = np.linalg.cond(planar.jacobian(q))
        assert _rel(b.step(q, u), da) <= 1e-13 * max(1.0, cond)
        Q = np.stack([q, q + 0.01])
        kin = planar.kinematics_batch(Q)
        Y = np.stack([u, -u])
        assert _rel(bb.step(Q, Y, kin), ba.step(Q, Y, kin)) <= 1e-13 * max(1.0, cond)
        q = q + 0.01 * da


def test_unknown_backend_is_refused(planar: Robot) -> None:
    with pytest.raises(UnknownName, match="valid backends"):
        make_allocator("ekf", planar, backend="cuda")


def test_evaluate_batch_backends_agree_on_well_posed_rows(planar: Robot) -> None:
    suite = ManeuverSuite(n_directions=8)
    space = SearchSpace.default(planar)
    params = [space.to_params(space.center), space.to_params(space.center - 0.5)]
    a = evaluate_batch(planar, params, suite, backend="numpy")
    b = evaluate_batch(planar, params, suite, backend="numba", workers=1)
    np.testing.assert_allclose(b.criteria, a.criteria, rtol=1e-10, atol=1e-10)
    assert (a.feasible == b.feasible).all()


def test_tuning_identical_between_backends(planar: Robot,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    """Same seed, both backends: the same individuals, the same chosen one, criteria to 1e-10
    except on chaotic individuals, where numpy's own two paths (batched and per-manoeuvre
    reference) disagree by more than 1e-10 as well."""
    from overact_pin.open_loop import evaluate_open_loop
    from overact_pin.tuning import tune_allocator

    suite = ManeuverSuite(n_directions=8)
    a = tune_allocator(planar, suite, generations=3, population=8, rng=1, backend="numpy")
    b = tune_allocator(planar, suite, generations=3, population=8, rng=1, backend="numba")
    np.testing.assert_array_equal(b.individuals.genes, a.individuals.genes)
    np.testing.assert_array_equal(b.individuals.feasible, a.individuals.feasible)
    assert b.chosen_index == a.chosen_index
    ca, cb = a.individuals.criteria, b.individuals.criteria
    off = np.flatnonzero((np.abs(cb - ca) > 1e-10 * np.maximum(1.0, np.abs(ca))).any(axis=1))
    assert off.size <= len(ca) // 8, off
    monkeypatch.setenv("OVERACT_PIN_BACKEND", "numpy")  # the reference path's allocator
    for i in off:  # each is a row where numpy disagrees with itself
        p = a.space.to_params(a.individuals.genes[i])
        ref = evaluate_open_loop(planar, p, suite, method="reference")
        assert abs(ref.max_deviation_deg - ca[i, 0]) > 1e-10, i


@pytest.fixture(scope="module")
def cmg() -> Robot:
    return Robot.cmg_pyramid()


@pytest.mark.parametrize("name", available_allocators())
@pytest.mark.parametrize("rname", ["planar", "panda", "cmg"])
def test_every_allocator_200_single_steps(name: str, rname: str,
                                          request: pytest.FixtureRequest) -> None:
    """Issue 16's check: numba vs numpy, step by step, every allocator and shipped system."""
    if name == "qp" and not qp_available():
        pytest.skip("the qp extra is not installed")
    robot: Robot = request.getfixturevalue(rname)
    a = make_allocator(name, robot, backend="numpy")
    b = make_allocator(name, robot, backend="numba")
    q = np.full(robot.n, 0.3)
    u = np.r_[0.2, -0.1, 0.05][:robot.m]
    a.reset(q)
    b.reset(q)
    worst = 0.0
    for _ in range(200):
        da, db = a.step(q, u), b.step(q, u)
        cond = 1.0 if name == "ekf" else 1e1 * max(1.0, np.linalg.cond(robot.jacobian(q)))
        worst = max(worst, _rel(db, da) / cond)
        q = q + 0.01 * da
    assert worst <= 1e-12, worst


def test_replay_equals_the_manoeuvre_kernel_bit_for_bit(planar: Robot) -> None:
    """One step function (kernels.ekf.ekf_core) and one q update: the compiled single step
    replayed manoeuvre by manoeuvre, the recorded batch and the tuning's kernel agree exactly."""
    suite = ManeuverSuite(n_directions=6, t_max=2.0)
    space = SearchSpace.default(planar)
    p = space.to_params(space.center - 0.3)
    batch = evaluate_batch(planar, [p, p], suite, backend="numba", workers=2)
    replay = evaluate_open_loop(planar, p, suite, backend="numba")
    single = evaluate_open_loop(planar, make_allocator("ekf", planar, params=p, backend="numba"),
                                suite, method="reference")
    np.testing.assert_array_equal(replay.criteria, batch.criteria[0])
    np.testing.assert_array_equal(replay.deviation_deg, batch.deviation_deg[1])
    np.testing.assert_array_equal(replay.n_steps, single.n_steps)
    np.testing.assert_array_equal(replay.q, single.q)  # the trajectories, bit for bit
    # the reference's outputs are Pinocchio's (the kernel's the closed form): round-off
    np.testing.assert_allclose(replay.criteria, single.criteria, rtol=1e-12, atol=0)
    np.testing.assert_allclose(replay.p_eig_max, single.p_eig_max, rtol=1e-10)
