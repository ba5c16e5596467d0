"""Tuning any allocator (issue 15): its declared space, improvement, replay, resume, checks."""

import numpy as np
import pytest

from overact_pin.allocators import DLSParams, available_allocators, make_allocator
from overact_pin.exceptions import InvalidInput, UnknownName
from overact_pin.maneuvers import ManeuverSuite
from overact_pin.open_loop import evaluate_open_loop
from overact_pin.tuning import (
    ParameterSpace,
    SearchSpace,
    TuningResult,
    space_for,
    tune_allocator,
)

#: A small budget on the default suite of the planar arm (36 directions).
BUDGET = {"generations": 3, "population": 8, "rng": 0}

#: (label, allocator, base parameters) of every tuned classical allocator.
CASES = [
    ("dls", "dls", None),
    ("dls_nakamura", "dls", DLSParams(variant="nakamura")),
    ("gradient_projection", "gradient_projection", None),
    pytest.param("qp", "qp", None, marks=pytest.mark.slow),
    ("sr_dither", "sr_dither", None),
    pytest.param("ekf", "ekf", None, marks=pytest.mark.slow),
]


def test_every_registered_allocator_with_a_space_is_a_case():
    """No case is skipped or forgotten: the cases are the registry's tunable allocators."""
    tunable = set(available_allocators()) - {"pinv"}  # pinv declares no parameter
    assert {(c.values if hasattr(c, "values") else c)[1] for c in CASES} == tunable


@pytest.fixture(scope="module")
def suite(planar):
    return ManeuverSuite.for_robot(planar)


@pytest.fixture(scope="module")
def runs():
    return {}


def _run(runs, planar, suite, label, allocator, base):
    if label not in runs:
        space = space_for(planar, allocator, base=base)
        runs[label] = tune_allocator(planar, suite, space, **BUDGET)
    return runs[label]


@pytest.mark.parametrize("label, allocator, base", CASES)
def test_tuning_improves_on_the_untuned_default(planar, suite, runs, label, allocator, base):
    res = _run(runs, planar, suite, label, allocator, base)
    untuned = evaluate_open_loop(planar, res.space.base, suite).criteria
    front = res.individuals.criteria[res.front_index]
    better = [bool(np.all(f <= untuned) and np.any(f < untuned)) for f in front]
    assert any(better), (front, untuned)


@pytest.mark.parametrize("label, allocator, base", CASES)
def test_chosen_parameters_replay_through_make_allocator(planar, suite, runs, label, allocator,
                                                          base):
    res = _run(runs, planar, suite, label, allocator, base)
    assert res.allocator == allocator
    alloc = make_allocator(allocator, planar, **res.chosen_overrides)
    replay = evaluate_open_loop(planar, alloc, suite)
    # bit for bit on either backend: with numba the replay runs the tuning's manoeuvre kernel
    np.testing.assert_array_equal(replay.criteria, res.chosen_criteria)
    assert replay.feasible


def test_first_generation_holds_the_untuned_default(planar, suite, runs):
    res = _run(runs, planar, suite, "dls", "dls", None)
    np.testing.assert_array_equal(res.individuals.genes[0], [-2.0])  # log10(0.01 m)
    first = res.individuals.genes[res.individuals.generation == 1]
    assert np.all((first >= -4.0) & (first <= 0.0)) and len(np.unique(first)) == len(first)


@pytest.mark.parametrize("allocator", ["gradient_projection", "sr_dither"])
def test_resume_after_interruption_gives_the_same_front(planar, tmp_path, allocator):
    suite = ManeuverSuite(n_directions=8, t_max=2.0)
    budget = {"generations": 3, "population": 6, "rng": 3, "allocator": allocator}
    whole = tune_allocator(planar, suite, **budget)
    ckpt = tmp_path / f"{allocator}.ckpt"

    def killer(gen, total, info):
        if gen == 2:
            raise KeyboardInterrupt("killed after generation 2")

    with pytest.raises(KeyboardInterrupt):
        tune_allocator(planar, suite, **budget, checkpoint=ckpt, progress=killer)
    resumed = tune_allocator(planar, suite, **budget, checkpoint=ckpt, resume=True)
    np.testing.assert_array_equal(resumed.individuals.genes, whole.individuals.genes)
    np.testing.assert_array_equal(resumed.individuals.criteria, whole.individuals.criteria)
    np.testing.assert_array_equal(resumed.front_index, whole.front_index)
    assert resumed.chosen == whole.chosen


def test_process_pool_gives_the_same_result(planar):
    suite = ManeuverSuite(n_directions=6, t_max=1.5)
    kw = {"generations": 2, "population": 6, "rng": 1, "allocator": "dls"}
    a, b = tune_allocator(planar, suite, **kw), tune_allocator(planar, suite, **kw, workers=2)
    np.testing.assert_array_equal(a.individuals.criteria, b.individuals.criteria)


def test_result_of_a_classical_allocator_saves_and_loads(planar, tmp_path):
    suite = ManeuverSuite(n_directions=4, t_max=1.5)
    res = tune_allocator(planar, suite, space_for(planar, "dls", base=DLSParams(
        variant="nakamura")), generations=1, population=4, rng=0)
    back = TuningResult.load(res.save(tmp_path / "dls"))
    assert isinstance(back.space, ParameterSpace) and back.space == res.space
    assert back.chosen == res.chosen and back.chosen.variant == "nakamura"
    np.testing.assert_array_equal(back.individuals.criteria, res.individuals.criteria)


def test_parameter_space_genes(planar):
    space = space_for(planar, "dls", base=DLSParams(variant="nakamura", w0=0.1))
    assert space.names == ("damping", "w0") and space.allocator == "dls"
    np.testing.assert_allclose(space.default_genes, [-2.0, -1.0])
    p = space.to_params([-3.0, -2.0])
    assert (p.damping, p.variant) == (pytest.approx(1e-3), "nakamura")
    np.testing.assert_allclose(space.to_genes(p), [-3.0, -2.0])
    qp = space_for(planar, "qp")
    assert qp.base.qdot_max == tuple(planar.velocity_limits)  # fixed by the robot
    assert isinstance(space_for(planar), SearchSpace)


@pytest.mark.parametrize("call, err, match", [
    (lambda r: space_for(r, "pinv"), InvalidInput, "declares no tunable parameter"),
    (lambda r: space_for(r, "dsl"), UnknownName, "valid names"),
    (lambda r: space_for(r, "dls", base=DLSParams()).to_genes(object()), InvalidInput,
     "expected DLSParams"),
    (lambda r: ParameterSpace.for_allocator(r, "qp", DLSParams()), InvalidInput,
     "expected QPParams"),
    (lambda r: tune_allocator(r, ManeuverSuite(n_directions=4), space_for(r, "dls"),
                              allocator="qp", generations=1, population=2), InvalidInput,
     "space is of the 'dls' allocator"),
])
def test_invalid_spaces(planar, call, err, match):
    with pytest.raises(err, match=match):
        call(planar)
