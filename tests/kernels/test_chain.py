"""The compiled serial-chain kinematics (kernels/chain.py) against the numpy pass it transcribes.

References: :func:`overact_pin.robot.batch._batch_pass` (what ``Robot.kinematics_batch`` runs) on
the planar arm, the Panda (random configurations and the stretched singular one) and a
revolute / continuous / prismatic chain with unaligned axes; central finite differences for J
and H once.

Bounds: the kernel performs the numpy pass's operations in the same order, so with the same
``tan`` the results are bit-equal (``test_bit_equal_with_the_same_tan``: the pass run with the C
library's ``tan``, the one the kernel calls). Against the pass as it is (numpy's vectorised
``tan``, which differs from the C library's by an ulp on some CPUs, e.g. AVX-512 builds) the
bound is 1e-15 times the array's scale (max(1, max |entry|)); measured: ≤ 3.4e-16.
"""

from __future__ import annotations

import math
import types
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import overact_pin.kernels.chain as chain
import overact_pin.robot.batch as batch_module
from overact_pin import Robot
from overact_pin.kernels.chain import chain_kinematics
from overact_pin.robot.batch import _batch_pass

# a revolute / continuous / prismatic / revolute chain with offsets, rpy and unaligned axes (the
# mixed arm of tests/test_robot.py, tests/data/mixed_4.urdf)
MIXED_URDF = (Path(__file__).parents[1] / "data" / "mixed_4.urdf").read_text(encoding="utf-8")

#: The Panda stretched: q4 and q6 put the wrist centre and the tool on the shoulder's line.
PANDA_STRETCHED = np.array([0.0, 0.0, 0.0,
                            -(math.atan(0.0825 / 0.316) + math.atan(0.0825 / 0.384)), 0.0,
                            math.pi - math.atan(0.088 / 0.2104) + math.atan(0.0825 / 0.384),
                            0.0])

BOUND = 1e-15  # times max(1, max |entry|), see the module docstring


@pytest.fixture(scope="module")
def mixed() -> Robot:
    return Robot.from_urdf(MIXED_URDF, "tip")


@pytest.fixture(params=["planar", "panda", "mixed", "panda_stretched"])
def case(request: pytest.FixtureRequest) -> tuple[Robot, np.ndarray]:
    """A robot and ~300 configurations (seeded)."""
    rng = np.random.default_rng(11)
    if request.param == "panda_stretched":
        robot = request.getfixturevalue("panda")
        Q = np.vstack([PANDA_STRETCHED,
                       PANDA_STRETCHED + rng.normal(0.0, 1e-6, (100, 7)),
                       PANDA_STRETCHED + rng.normal(0.0, 1e-2, (199, 7))])
        return robot, Q
    robot = request.getfixturevalue(request.param)
    lim = np.clip(robot.q_limits, -np.pi, np.pi)
    return robot, rng.uniform(lim[:, 0], lim[:, 1], (300, robot.n))


def _kernel(robot: Robot, Q: np.ndarray, workers: int = 1) -> Any:
    return chain_kinematics(robot._batch_plan, robot.rows, Q, workers=workers)


def _scaled_error(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(1.0, float(np.abs(b).max())))


def test_matches_the_numpy_pass(case: tuple[Robot, np.ndarray]) -> None:
    robot, Q = case
    ref = _batch_pass(robot._batch_plan, robot.rows, Q, True, True)
    got = _kernel(robot, Q)
    for a, b in zip(got, ref, strict=True):
        assert a.shape == b.shape and a.flags.c_contiguous
        assert _scaled_error(a, b) <= BOUND


class _LibmTan(types.ModuleType):
    """numpy, but with ``tan`` element by element from the C library (as the kernel's)."""

    def __getattr__(self, name: str) -> Any:
        return getattr(np, name)

    @staticmethod
    def tan(x: np.ndarray) -> np.ndarray:
        return np.vectorize(math.tan, otypes=[float])(x)


def test_bit_equal_with_the_same_tan(case: tuple[Robot, np.ndarray],
                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """Same operations in the same order: equal bit for bit (up to the sign of zeros)."""
    robot, Q = case
    monkeypatch.setattr(batch_module, "np", _LibmTan("numpy_libm_tan"))
    ref = _batch_pass(robot._batch_plan, robot.rows, Q, True, True)
    monkeypatch.undo()
    for a, b in zip(_kernel(robot, Q), ref, strict=True):
        np.testing.assert_array_equal(a, b)


def test_rows_do_not_depend_on_the_split(case: tuple[Robot, np.ndarray],
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    robot, Q = case
    one = _kernel(robot, Q, workers=1)
    monkeypatch.setattr(chain, "THREAD_MIN_ROWS", 1)  # force the split at this size
    two = _kernel(robot, Q, workers=2)
    for a, b in zip(one, two, strict=True):
        np.testing.assert_array_equal(a, b)
    for i in (0, 7, len(Q) - 1):  # a row alone: the same numbers
        for a, b in zip(_kernel(robot, Q[i:i + 1]), one, strict=True):
            np.testing.assert_array_equal(a[0], b[i])


def test_finite_differences(mixed: Robot) -> None:
    """J = ∂y/∂q and H[:, j, k] = ∂J[:, j]/∂q_k, central differences (error O(ε²) ≈ 1e-10)."""
    q = np.array([0.4, -0.9, 0.07, 1.3])
    eps = 1e-6
    E = np.eye(4) * eps
    Y, J, H = _kernel(mixed, np.vstack([q, q + E, q - E]))
    n = mixed.n
    fd_J = (Y[1:n + 1] - Y[n + 1:]).T / (2 * eps)
    fd_H = np.moveaxis((J[1:n + 1] - J[n + 1:]) / (2 * eps), 0, -1)
    assert np.abs(J[0] - fd_J).max() <= 1e-8
    assert np.abs(H[0] - fd_H).max() <= 1e-8
    assert np.abs(J[0]).max() > 0.1 and np.abs(H[0]).max() > 0.1  # not trivially zero


def test_tables_are_cached_per_plan(panda: Robot) -> None:
    plan = panda._batch_plan
    assert chain.chain_tables(plan) is chain.chain_tables(plan)


def test_simulate_batch_takes_the_kernel_for_numba_batches(panda: Robot) -> None:
    """The open-loop driver's kinematics: the kernel for a numba batch, numpy's otherwise."""
    from overact_pin import make_allocator
    from overact_pin.open_loop.batched import batch_kinematics

    Q = np.vstack([PANDA_STRETCHED, np.full(7, 0.3)])
    numpy_batch = make_allocator("ekf", panda, backend="numpy").batched(2)
    assert batch_kinematics(panda, numpy_batch) == panda.kinematics_batch
    fn = batch_kinematics(panda, make_allocator("ekf", panda, backend="numba").batched(2))
    assert fn != panda.kinematics_batch
    for a, b in zip(fn(Q), _kernel(panda, Q), strict=True):
        np.testing.assert_array_equal(a, b)
