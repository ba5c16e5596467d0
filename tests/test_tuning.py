import dataclasses
import io
import json
import pickle

import numpy as np
import pytest

from overact_pin.allocators import EKFParams
from overact_pin.cli import main
from overact_pin.exceptions import (
    CheckpointError,
    InfeasibleSpecification,
    InvalidInput,
    UnknownName,
)
from overact_pin.maneuvers import ManeuverSuite
from overact_pin.open_loop import evaluate_open_loop
from overact_pin.tuning import (
    FORMAT_VERSION,
    Individuals,
    SearchSpace,
    TuningResult,
    TuningState,
    gene_names,
    pareto_front,
    read_checkpoint,
    settings_hash,
    tune_allocator,
    write_checkpoint,
)

#: A small budget: 3 generations of 8 individuals on 8 directions of at most 2 s.
# the numpy backend: its runs re-evaluate bit for bit through evaluate_open_loop and through
# every evaluator (processes, dask); the numba backend is compared in tests/kernels
SMALL = {"generations": 3, "population": 8, "rng": 7, "backend": "numpy"}


@pytest.fixture(scope="module")
def small_suite():
    return ManeuverSuite(n_directions=8, t_max=2.0)


@pytest.fixture(scope="module")
def small_run(planar, small_suite):
    return tune_allocator(planar, small_suite, **SMALL)


def _same(a: TuningResult, b: TuningResult) -> None:
    for f in ("genes", "criteria", "feasible", "generation", "index"):
        np.testing.assert_array_equal(getattr(a.individuals, f), getattr(b.individuals, f),
                                      err_msg=f)
    np.testing.assert_array_equal(a.front_index, b.front_index)
    assert a.chosen_index == b.chosen_index and a.seed == b.seed


# ---------------------------------------------------------------------- search space
def test_gene_names():
    full = gene_names(3, 2)
    assert len(full) == 16 == 2 * (2 * 3 + 2)
    assert full[:3] == ("Qd_v1[0]", "Qd_v1[1]", "Qd_v1[2]")
    assert full[6:8] == ("Qd_v3[0]", "Qd_v3[1]") and full[8:10] == ("Rd_m1[0]", "Rd_m1[1]")
    assert full[-1] == "Rd_m3[2]"
    assert gene_names(7, 3, "tied") == ("Qd_v1", "Qd_v2", "Qd_v3", "Rd_m1", "Rd_m2", "Rd_m3")
    assert len(gene_names(7, 3)) == 2 * (2 * 7 + 3)


def test_default_space_is_two_decades_around_the_untuned_default(planar):
    space = SearchSpace.default(planar)
    default = EKFParams.default(3, 2)
    np.testing.assert_allclose(space.center, np.log10(np.concatenate([default.qd, default.rd])),
                               rtol=0, atol=1e-15)
    np.testing.assert_allclose(space.bounds[:, 1] - space.bounds[:, 0], 4.0, atol=1e-14)
    p = space.to_params(space.center)
    np.testing.assert_allclose(p.qd, default.qd, rtol=1e-14)
    np.testing.assert_allclose(p.rd, default.rd, rtol=1e-14)
    assert p.p0 is None and p.kappa and p.kappa_gain == 1000.0
    np.testing.assert_allclose(space.to_genes(p), space.center, atol=1e-15)


def test_tied_space(planar):
    space = SearchSpace.default(planar, form="tied", decades=1.0)
    assert space.size == 6 and space.names[0] == "Qd_v1"
    p = space.to_params([-4.0, -6.0, -6.0, -8.0, -8.0, np.log10(2.5e-3)])
    assert p == space.to_params(space.center)
    assert len(p.qd) == 8 and p.qd[:3] == (1e-4,) * 3 and p.rd[-3:] == pytest.approx((2.5e-3,) * 3)
    with pytest.raises(InvalidInput, match=r"block Qd_v1 of params is not uniform"):
        space.to_genes(dataclasses.replace(p, qd=(1e-4, 2e-4) + p.qd[2:]))


def test_explicit_bounds_and_base(planar):
    base = EKFParams(kappa=False)
    space = SearchSpace.default(planar, bounds={"Rd_m3": (-3.0, -1.0), "Qd_v1[2]": [-5, -4]},
                                base=base)
    assert space.lower[-3:] == (-3.0, -3.0, -3.0) and space.upper[-1] == -1.0
    assert (space.lower[2], space.upper[2]) == (-5.0, -4.0)
    assert space.to_params(space.center).kappa is False


@pytest.mark.parametrize(("kwargs", "err", "match"), [
    ({"bounds": {"Qd_v1[0]": (-2.0, -4.0)}}, InvalidInput,
     r"bounds of gene 'Qd_v1\[0\]': lower = -2.0 >= upper = -4.0 \(log10\), expected lower < "
     r"upper"),
    ({"bounds": {"Qd_vl[0]": (-5.0, -4.0)}}, UnknownName,
     r"unknown gene name 'Qd_vl\[0\]' \(did you mean 'Qd_v\d\[0\]'\?\); valid names \(full "
     r"form\): Qd_v1\[0\], Qd_v1\[1\]"),
    ({"form": "tied", "bounds": {"Qd_v1[0]": (-5.0, -4.0)}}, UnknownName,
     r"unknown gene name 'Qd_v1\[0\]'.*valid names \(tied form\): Qd_v1, Qd_v2"),
    ({"bounds": {"Rd_m1": (-5.0,)}}, InvalidInput, r"bounds\['Rd_m1'\] has shape \(1,\)"),
    ({"form": "diagonal"}, UnknownName, r"unknown search-space form 'diagonal'"),
    ({"decades": 0.0}, InvalidInput, r"decades = 0.0"),
])
def test_invalid_spaces(planar, kwargs, err, match):
    with pytest.raises(err, match=match):
        SearchSpace.default(planar, **kwargs)


def test_space_must_fit_the_robot(planar, panda):
    with pytest.raises(InvalidInput, match=r"search space is for n = 3, m = 2; robot 'panda'"):
        tune_allocator(panda, ManeuverSuite.for_robot(panda), SearchSpace.default(planar))
    with pytest.raises(InvalidInput, match=r"lower has shape \(3,\), expected \(16,\)"):
        SearchSpace(n=3, m=2, lower=(0.0,) * 3, upper=(1.0,) * 16)


# ---------------------------------------------------------------------- Pareto front
def test_pareto_front():
    F = np.array([[1.0, 5.0], [2.0, 2.0], [3.0, 3.0], [0.5, 9.0], [2.0, 2.0], [0.1, 0.1]])
    ok = np.array([True, True, True, True, True, False])
    # the infeasible [0.1, 0.1] would dominate everything: ignored; equal points both stay
    assert pareto_front(F, ok).tolist() == [3, 0, 1, 4]
    assert pareto_front(F, np.zeros(6, dtype=bool)).tolist() == []


# ---------------------------------------------------------------------- a small GA run
def test_small_run_front_individuals_and_choice(planar, small_suite, small_run):
    res = small_run
    ind = res.individuals
    assert len(ind) == 24 and ind.genes.shape == (24, 16)
    assert ind.generation.tolist() == [1] * 8 + [2] * 8 + [3] * 8
    space = res.space
    inside = (ind.genes >= np.array(space.lower)) & (ind.genes <= np.array(space.upper))
    assert inside.all()
    # the front is non-dominated among every feasible individual, and complete
    F, ok = ind.criteria, ind.feasible
    front = set(res.front_index.tolist())
    for i in range(len(ind)):
        if not ok[i]:
            assert i not in front
            continue
        dominated = np.any(np.all(F[ok] <= F[i], axis=1) & np.any(F[ok] < F[i], axis=1))
        assert (i in front) == (not dominated)
    # the chosen point is the feasible individual of minimum deviation
    feas = np.flatnonzero(ok)
    assert res.chosen_index == feas[np.argmin(F[feas, 0])]
    np.testing.assert_array_equal(res.chosen_criteria, F[res.chosen_index])
    assert res.front.criteria[0, 0] == F[feas, 0].min()
    # every individual re-evaluates to its recorded criteria (bit for bit)
    for i in (0, 9, res.chosen_index):
        again = evaluate_open_loop(planar, space.to_params(ind.genes[i]), small_suite,
                                   backend="numpy")
        np.testing.assert_array_equal(again.criteria, F[i])
        assert again.feasible == ok[i]
    assert isinstance(res.chosen, EKFParams)
    assert evaluate_open_loop(planar, res.chosen, small_suite).feasible


def test_same_seed_same_result_serial_and_process_pool(planar, small_suite, small_run):
    again = tune_allocator(planar, small_suite, **SMALL)
    _same(small_run, again)
    pool = tune_allocator(planar, small_suite, **SMALL, workers=2)
    _same(small_run, pool)
    other = tune_allocator(planar, small_suite, **{**SMALL, "rng": 8})
    assert not np.array_equal(other.individuals.genes, small_run.individuals.genes)


def test_same_seed_same_result_on_dask(planar, small_suite, small_run):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        dask_run = tune_allocator(planar, small_suite, **SMALL, dask=cluster.scheduler_address)
        with distributed.Client(cluster) as client:
            client_run = tune_allocator(planar, small_suite, **SMALL, dask=client)
            assert client.status == "running"  # a client we did not open stays open
    _same(small_run, dask_run)
    _same(small_run, client_run)


def test_progress_and_resume_after_a_kill(planar, small_suite, small_run, tmp_path):
    ckpt = tmp_path / "run.ckpt"
    calls = []

    def killer(gen, total, info):
        calls.append((gen, total, info["evaluated"]))
        if gen == 2:
            raise KeyboardInterrupt("killed after generation 2")

    with pytest.raises(KeyboardInterrupt):
        tune_allocator(planar, small_suite, **SMALL, checkpoint=ckpt, progress=killer)
    assert calls == [(1, 3, 8), (2, 3, 16)]
    assert ckpt.exists()
    seen = []
    resumed = tune_allocator(planar, small_suite, **SMALL, checkpoint=ckpt, resume=True,
                             progress=lambda g, t, info: seen.append((g, info)))
    assert [g for g, _ in seen] == [3]
    assert seen[0][1]["evaluated"] == 24 and seen[0][1]["front_size"] == len(resumed.front_index)
    _same(small_run, resumed)
    # a finished checkpoint resumes to the same result without evaluating anything
    _same(small_run, tune_allocator(planar, small_suite, **SMALL, checkpoint=ckpt, resume=True,
                                    progress=lambda *a: pytest.fail("nothing left to do")))


def test_checkpoint_of_another_run_is_rejected(planar, small_suite, tmp_path):
    ckpt = tmp_path / "run.ckpt"
    kw = {"generations": 1, "population": 4, "rng": 1}
    tune_allocator(planar, small_suite, **kw, checkpoint=ckpt)
    with pytest.raises(CheckpointError, match=r"belongs to another run"):
        tune_allocator(planar, small_suite, **{**kw, "rng": 2}, checkpoint=ckpt, resume=True)
    with pytest.raises(CheckpointError, match=r"belongs to another run"):
        tune_allocator(planar, dataclasses.replace(small_suite, speed=0.5), **kw,
                       checkpoint=ckpt, resume=True)


def _state(generation=1):
    s = TuningState.empty(genes=3, seed=5)
    for g in range(generation):
        s = s.append(np.full((2, 3), -2.0 - g), np.ones((2, 2)), np.array([True, False]),
                     rng_state={"bit_generator": "PCG64", "g": g})
    return s


def test_checkpoint_round_trip_holds_typed_arrays_not_pickles(tmp_path):
    path = tmp_path / "c.ckpt"
    state = _state(2)
    write_checkpoint(path, "abc", state)
    data = path.read_bytes()
    assert data.startswith(b"overact_pin tuning checkpoint v2\n")
    header = json.loads(data.split(b"\n", 2)[1])
    assert header["format"] == FORMAT_VERSION == 2 and header["generation"] == 2
    assert header["seed"] == 5 and header["rng_state"] == {"bit_generator": "PCG64", "g": 1}
    # the payload is a plain NPZ: readable by numpy alone, with pickles refused
    payload = data.split(b"\n", 2)[2]
    with np.load(io.BytesIO(payload), allow_pickle=False) as npz:
        assert sorted(npz.files) == ["criteria", "feasible", "generation", "genes"]
        assert npz["generation"].tolist() == [1, 1, 2, 2]
    back = read_checkpoint(path, "abc")
    assert back.generation == 2 and back.seed == 5 and back.rng_state == state.rng_state
    for name in ("genes", "criteria", "feasible", "born"):
        np.testing.assert_array_equal(getattr(back, name), getattr(state, name))
        assert getattr(back, name).dtype == getattr(state, name).dtype


def test_corrupted_checkpoints_are_detected(tmp_path):
    path = tmp_path / "c.ckpt"
    write_checkpoint(path, "abc", _state())
    data = bytearray(path.read_bytes())
    data[-3] ^= 0xFF  # flip a byte inside the payload
    path.write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match=r"corrupted \(checksum mismatch\)"):
        read_checkpoint(path, "abc")
    path.write_bytes(bytes(data[:60]))  # truncated inside the header
    with pytest.raises(CheckpointError, match=r"corrupted \(unreadable header\)"):
        read_checkpoint(path, "abc")
    path.write_bytes(pickle.dumps({"generation": 1}))
    with pytest.raises(CheckpointError, match=r"is not an overact_pin tuning checkpoint"):
        read_checkpoint(path, "abc")
    path.write_bytes(b"overact_pin tuning checkpoint v1\n{}\n" + pickle.dumps({}))
    with pytest.raises(CheckpointError, match=r"has format 1 .*reads format 2"):
        read_checkpoint(path, "abc")
    with pytest.raises(CheckpointError, match=r"cannot read checkpoint"):
        read_checkpoint(tmp_path / "missing.ckpt", "abc")
    write_checkpoint(path, "abc", _state())
    with pytest.raises(CheckpointError, match=r"belongs to another run"):
        read_checkpoint(path, "xyz")
    with pytest.raises(CheckpointError, match=r"expected a TuningState"):
        write_checkpoint(path, "abc", {"generation": 1})


def test_a_checkpoint_the_algorithm_does_not_replay_is_rejected(planar, small_suite, tmp_path):
    ckpt = tmp_path / "run.ckpt"
    kw = {"generations": 2, "population": 4, "rng": 1}
    space = SearchSpace.default(planar)
    seed = int(np.random.default_rng(1).integers(0, 2**31 - 1))
    settings = settings_hash(planar, small_suite, space, generations=2, population=4, seed=seed)
    # same settings hash but other genes: not what NSGA-II asks for when replayed
    forged = TuningState.empty(genes=space.size, seed=seed).append(
        np.zeros((4, space.size)), np.ones((4, 2)), np.ones(4, dtype=bool), rng_state={})
    write_checkpoint(ckpt, settings, forged)
    with pytest.raises(CheckpointError, match=r"does not ask for the stored genes"):
        tune_allocator(planar, small_suite, space, **kw, checkpoint=ckpt, resume=True)
    tune_allocator(planar, small_suite, space, **kw, checkpoint=tmp_path / "b")
    honest = read_checkpoint(tmp_path / "b", settings)
    first = honest.rows(1)
    state1 = TuningState.empty(genes=space.size, seed=seed).append(
        honest.genes[first], honest.criteria[first], honest.feasible[first],
        rng_state={"x": 1})
    write_checkpoint(ckpt, settings, state1)
    with pytest.raises(CheckpointError, match=r"does not end in the stored generator state"):
        tune_allocator(planar, small_suite, space, **kw, checkpoint=ckpt, resume=True)


def test_corrupted_checkpoint_stops_a_resume(planar, small_suite, tmp_path):
    ckpt = tmp_path / "run.ckpt"
    kw = {"generations": 2, "population": 4, "rng": 1}
    tune_allocator(planar, small_suite, **kw, checkpoint=ckpt)
    ckpt.write_bytes(ckpt.read_bytes()[:-10])
    with pytest.raises(CheckpointError, match=r"checksum mismatch"):
        tune_allocator(planar, small_suite, **kw, checkpoint=ckpt, resume=True)


def test_settings_hash_ignores_the_evaluator_only(planar, small_suite):
    B = {"generations": 3, "population": 8, "seed": 1}
    space = SearchSpace.default(planar)
    h = settings_hash(planar, small_suite, space, **B)
    assert h == settings_hash(planar, small_suite, space, **B)
    assert h != settings_hash(planar, small_suite, space, **{**B, "generations": 4})
    assert h != settings_hash(planar, small_suite, SearchSpace.default(planar, decades=1.0),
                              **B)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"generations": 0}, r"generations = 0, expected an integer >= 1"),
    ({"population": 1}, r"population = 1, expected an integer >= 2"),
    ({"workers": 0}, r"workers = 0, expected an integer >= 1"),
    ({"workers": 2, "dask": "tcp://127.0.0.1:1"}, r"give either workers = 2"),
    ({"resume": True}, r"resume=True needs the checkpoint file"),
    ({"progress": 3}, r"progress = 3, expected a callable"),
])
def test_invalid_tuning_inputs(planar, small_suite, kwargs, match):
    with pytest.raises(InvalidInput, match=match):
        tune_allocator(planar, small_suite, **kwargs)


# ---------------------------------------------------------------------- the result object
def test_pick_another_point(small_run):
    res = small_run
    assert res.pick(index=0) == res.chosen
    fastest = res.front_index[np.argmin(res.individuals.criteria[res.front_index, 1])]
    assert res.pick_index(weights=(0.0, 1.0)) == fastest
    assert res.pick_index(index=-1) == res.front_index[-1]
    assert res.pick_index(weights=(1.0, 0.0)) == res.chosen_index
    with pytest.raises(InvalidInput, match=r"give exactly one of index"):
        res.pick()
    with pytest.raises(InvalidInput, match=r"give exactly one of index"):
        res.pick(index=0, weights=(1.0, 1.0))
    with pytest.raises(InvalidInput, match=r"index = 99, expected an integer in \[0, "):
        res.pick(index=99)
    with pytest.raises(InvalidInput, match=r"weights = \[-1.0, 1.0\], expected two values >= 0"):
        res.pick(weights=(-1.0, 1.0))


def test_no_feasible_individual(small_run):
    ind = small_run.individuals
    none_ok = Individuals(ind.genes, ind.criteria, np.zeros(len(ind), dtype=bool),
                          ind.generation, ind.index)
    res = dataclasses.replace(small_run, individuals=none_ok, front_index=np.empty(0, int),
                              chosen_index=-1)
    with pytest.raises(InfeasibleSpecification, match=r"no feasible individual among the 24"):
        res.chosen  # noqa: B018
    with pytest.raises(InfeasibleSpecification):
        res.pick(index=0)
    fig = res.plot()
    assert fig.axes[0].get_xlabel() == "max deviation [deg]"


def test_result_save_load_and_plot(tmp_path, small_run):
    small_run.save(tmp_path / "tuning")
    back = TuningResult.load(tmp_path / "tuning")
    _same(small_run, back)
    assert back.space == small_run.space and back.suite == small_run.suite
    assert back.chosen == small_run.chosen
    assert (back.robot, back.generations, back.population) == ("planar_3r", 3, 8)
    fig = back.plot()
    assert "Pareto front" in " ".join(t.get_text() for t in fig.axes[0].get_legend().texts)


# ---------------------------------------------------------------------- command line
def test_cli_tune(tmp_path, capsys):
    cfg = tmp_path / "tuning.toml"
    cfg.write_text('[suite]\nn_directions = 4\nt_max = 2.0\n\n[search]\nform = "tied"\n')
    out = tmp_path / "out"
    code = main(["tune", "--config", str(cfg), "--out", str(out), "--generations", "2",
                 "--population", "4", "--seed", "3", "--no-progress"])
    assert code == 0
    text = capsys.readouterr().out
    assert "chosen design point: max deviation" in text and "untuned default" in text
    for name in ("tuning.json", "tuning.npz", "pareto.png", "chosen_directions.png",
                 "open_loop.json", "open_loop.npz", "tuning.toml", "checkpoint.ckpt"):
        assert (out / name).exists(), name
    res = TuningResult.load(out / "tuning")
    assert (res.generations, res.population, res.space.form, res.suite.n_directions) == (
        2, 4, "tied", 4)
    # the copied config reproduces the run; --resume continues it (nothing left to do)
    assert main(["tune", "--config", str(out / "tuning.toml"), "--out", str(out), "--resume",
                 "--no-progress"]) == 0
    _same(res, TuningResult.load(out / "tuning"))


def test_cli_tune_config_typo(tmp_path, capsys):
    cfg = tmp_path / "tuning.toml"
    cfg.write_text("[ga]\ngenerationz = 3\n")
    assert main(["tune", "--config", str(cfg), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "unknown key 'ga.generationz' (did you mean 'generations'?)" in err


@pytest.mark.slow
def test_paper_budget_beats_the_untuned_default(planar):
    """10 generations of 40 individuals (paper §3.2) on the paper's suite (N = 36)."""
    suite = ManeuverSuite()
    res = tune_allocator(planar, suite, generations=10, population=40, rng=0, workers=2,
                         backend="numpy")
    chosen = evaluate_open_loop(planar, res.chosen, suite, backend="numpy")
    untuned = evaluate_open_loop(planar, EKFParams(), suite)
    assert chosen.feasible and chosen.reached.all()
    assert chosen.max_deviation_deg < untuned.max_deviation_deg
    assert chosen.max_deviation_deg < 10.0  # vs 122° untuned
    np.testing.assert_array_equal(chosen.criteria, res.chosen_criteria)


def test_tuning_another_robot(four_joint_urdf):
    from overact_pin import Robot

    robot = Robot.from_urdf(four_joint_urdf, "tip", output="xy")
    suite = ManeuverSuite.for_robot(robot, n_directions=4, t_max=1.5)
    res = tune_allocator(robot, suite, generations=1, population=4, rng=0, workers=2,
                         backend="numpy")
    assert res.space.size == 2 * (2 * 4 + 2) and res.individuals.genes.shape == (4, 20)
    assert len(res.chosen.qd) == 10 and len(res.chosen.rd) == 10
    again = evaluate_open_loop(robot, res.chosen, suite, backend="numpy")
    np.testing.assert_array_equal(again.criteria, res.chosen_criteria)
