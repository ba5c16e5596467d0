"""The EKF allocator (spec §2): against a dense re-implementation, covariance health, the
singularity escape, parameters, the monitor and the batch."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from overact_pin.allocators import EKF, EKFParams, make_allocator
from overact_pin.allocators.ekf_filter import STACK, Structure, ekf_update
from overact_pin.exceptions import InvalidInput, SolverError


# ---------------------------------------------------------------- dense reference (spec §2)
class DenseEKF:
    """Spec §2 written out with explicit dense matrices A, B, Q, R, C, explicit H'_j and
    the full Joseph form; nothing shared with the library but the robot's J and T."""

    def __init__(self, robot, params: EKFParams, ts=0.01):
        p = params.resolve(robot)
        n, m = robot.n, robot.m
        self.robot, self.n, self.m, self.ts = robot, n, m, ts
        N = 2 * n + m
        self.A = np.zeros((N, N))
        self.A[:n, :n] = 2.0 / 3.0 * np.eye(n)
        self.A[n:2 * n, n:2 * n] = 4.0 / 9.0 * np.eye(n)
        self.A[2 * n:, 2 * n:] = 0.5 * np.eye(m)
        self.B = np.zeros((N, m))
        self.B[2 * n:, :] = 0.5 * np.eye(m)
        self.Q = np.diag(p.qd)
        self.R = np.diag(p.rd)
        self.v = np.zeros(N)
        self.P = np.diag(p.qd if p.p0 is None else p.p0)
        # the scale-free κ: det(J Jᵀ) / d_ref (d_ref = 1 on the planar arm)
        self.gain = p.kappa_gain / robot.kappa_reference
        self.expo, self.use_kappa = p.kappa_exponent, p.kappa

    def step(self, q, u_d):
        n, m = self.n, self.m
        w = u_d * self.ts
        v_ = self.A @ self.v + self.B @ w
        P_ = self.A @ self.P @ self.A.T + self.Q
        _, J, T = self.robot.kinematics(q)
        H = np.zeros((m, n))
        for i in range(n):
            H[:, i] = T[:, i, i]
        Hp = []
        for j in range(n):
            Hj = np.zeros((m, n))
            for k in range(n):
                if k != j:
                    Hj[:, k] = T[:, j, k]
            Hp.append(Hj)
        kappa = (1.0 + self.gain * np.linalg.det(J @ J.T)) ** (-self.expo) \
            if self.use_kappa else 0.0
        v1, v2, v3 = v_[:n], v_[n:2 * n], v_[2 * n:]
        z = np.concatenate([0.5 * sum(v1[j] * (Hp[j] @ v1) for j in range(n)), np.zeros(n),
                            kappa * np.ones(n)])
        h = np.concatenate([-J @ v1 - 0.5 * H @ v2 + v3, v2 - v1 * v1, v1])
        C = np.block([
            [-J, -0.5 * H, np.eye(m)],
            [-2.0 * np.diag(v1), np.eye(n), np.zeros((n, m))],
            [np.eye(n), np.zeros((n, n)), np.zeros((n, m))],
        ])
        S = C @ P_ @ C.T + self.R
        K = np.linalg.solve(S, C @ P_).T  # K = P⁻ Cᵀ S⁻¹ (S symmetric)
        self.v = v_ + K @ (z - h)
        I_KC = np.eye(len(self.v)) - K @ C
        self.P = I_KC @ P_ @ I_KC.T + K @ self.R @ K.T
        return self.v[:n] / self.ts


def _params_cases(n, m):
    return [
        EKFParams(),
        EKFParams(kappa=False),
        EKFParams.tied(3e-4, 2e-6, 5e-7, 3e-8, 2e-8, 1e-3, n=n, m=m),
        EKFParams(qd=np.geomspace(1e-5, 1e-3, 2 * n + m), rd=np.geomspace(1e-8, 1e-3, 2 * n + m),
                  p0=np.full(2 * n + m, 2e-4), kappa_gain=300.0, kappa_exponent=3.0),
    ]


def _q_start(robot):
    if robot.n == 3:
        return np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3])
    return np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8])


@pytest.mark.parametrize("case", range(4))
def test_matches_dense_reimplementation(robots, case):
    """Same numbers as the dense spec §2 filter to 1e-12 over 200 steps (kinematic model,
    q̇ in rad/s; P to 1e-12 relative to its largest entry)."""
    robot = robots
    params = _params_cases(robot.n, robot.m)[case]
    ekf = make_allocator("ekf", robot, params=params)
    ref = DenseEKF(robot, params)
    q = _q_start(robot)
    ekf.reset(q)
    u = 0.4 * np.ones(robot.m) / np.sqrt(robot.m)
    for k in range(200):
        cmd = u * np.cos(0.02 * k)  # a varying command
        a, b = ekf.step(q, cmd), ref.step(q, cmd)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
        np.testing.assert_allclose(ekf.state, ref.v, rtol=0, atol=1e-14)
        np.testing.assert_allclose(ekf.covariance, ref.P, rtol=0,
                                   atol=1e-12 * np.abs(ref.P).max())
        q = q + ekf.ts * a


def test_matches_dense_through_the_singularity(planar):
    """Started exactly stretched (κ → 1): the filter's hardest regime, still the same numbers."""
    ekf = make_allocator("ekf", planar)
    ref = DenseEKF(planar, EKFParams())
    q = np.zeros(3)
    ekf.reset(q)
    for _ in range(200):
        a, b = ekf.step(q, np.array([-1.0, 0.0])), ref.step(q, np.array([-1.0, 0.0]))
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
        q = q + 0.01 * a


def test_single_layout_equals_stack_layout(panda):
    """ekf_update on one filter (SINGLE: np.dot, Cholesky solve) and on a stack of one
    (STACK: matmul, LU solve) agree to round-off."""
    ekf = make_allocator("ekf", panda, kappa_gain=50.0)
    p = ekf.params
    st = Structure(panda.n, panda.m)
    N = st.N
    v, P = np.zeros(N), np.diag(p.p0_diagonal)
    q = _q_start(panda)
    ekf.reset(q)
    rng = np.random.default_rng(3)
    work = st.work((1,), np.array(p.qd)[None], np.array(p.rd)[None])
    kappa = tuple(np.array([[x]]) for x in (p.kappa_gain / panda.kappa_reference,
                                            p.kappa_exponent, 1.0))
    for _ in range(50):
        u = rng.normal(size=3) * 0.3
        _, J, T = panda.kinematics(q)
        v, P, _, info = ekf_update(st, STACK, v[None], P[None], J[None], T[None],
                                   0.5 * (u * ekf.ts)[None], work, kappa)
        assert info is None
        v, P = v[0], P[0]
        qdot = ekf.step(q, u)
        np.testing.assert_allclose(qdot, v[:panda.n] / ekf.ts, rtol=0, atol=1e-12)
        np.testing.assert_allclose(ekf.covariance, P, rtol=0, atol=1e-12 * np.abs(P).max())
        q = q + ekf.ts * qdot


def test_covariance_symmetric_positive_definite_every_step(robots):
    robot = robots
    ekf = make_allocator("ekf", robot)
    q = _q_start(robot)
    ekf.reset(q)
    u = np.zeros(robot.m)
    u[0] = 1.0
    for _ in range(150):
        q = q + ekf.ts * ekf.step(q, u)
        P = ekf.covariance
        assert np.abs(P - P.T).max() <= 1e-15 * np.abs(P).max()
        assert np.linalg.eigvalsh(P)[0] > 0
    rec = ekf.monitor()
    assert rec["p_eig_min"].shape == (150,)
    assert rec["finite"].all()
    assert (rec["p_eig_min"] > 0).all()
    assert (rec["p_eig_max"] >= rec["p_eig_min"]).all()
    np.testing.assert_allclose(rec["p_eig_max"][-1], np.linalg.eigvalsh(ekf.covariance)[-1],
                               rtol=1e-12)


# ---------------------------------------------------------------- singularity escape (spec §2)
def _run(robot, alloc, q, u, steps):
    alloc.reset(q)
    for _ in range(steps):
        q = q + alloc.ts * alloc.step(q, u)
    return robot.output(q)


def test_escapes_the_stretched_singularity(planar):
    """Started exactly stretched with an inward command, the EKF moves in by > 0.2 m in 1 s
    and reaches the spec's y(1 s) ≈ (0.32, 0.01) m (given to 2 decimals: atol 0.01 m)."""
    u = np.array([-1.0, 0.0])
    y_ekf = _run(planar, make_allocator("ekf", planar), np.zeros(3), u, 100)
    assert y_ekf[0] < 1.2 - 0.2
    np.testing.assert_allclose(y_ekf, [0.32, 0.01], atol=0.01)


@pytest.mark.parametrize("name, overrides", [("pinv", {}), ("ekf", {"kappa": False})])
def test_without_kappa_stays_stuck(planar, name, overrides):
    u = np.array([-1.0, 0.0])
    y = _run(planar, make_allocator(name, planar, **overrides), np.zeros(3), u, 100)
    np.testing.assert_allclose(y, [1.2, 0.0], atol=1e-9)


def test_kappa_is_one_at_the_singularity_and_small_away(planar, q0):
    ekf = make_allocator("ekf", planar)
    ekf.reset(np.zeros(3))
    ekf.step(np.zeros(3), np.zeros(2))
    ekf.reset(q0)
    ekf.step(q0, np.zeros(2))
    kappa = ekf.monitor()["kappa"]
    assert kappa.shape == (1,)  # reset cleared the record
    # det(J Jᵀ) at q0 = 0.0192 m⁴ (spec §0): κ = (1 + 19.2)^(−5)
    np.testing.assert_allclose(kappa[0], (1 + 1000 * 0.0192) ** -5, rtol=1e-9)
    ekf.reset(np.zeros(3))
    ekf.step(np.zeros(3), np.zeros(2))
    assert ekf.monitor()["kappa"][0] == pytest.approx(1.0, abs=1e-12)
    ekf_off = make_allocator("ekf", planar, kappa=False)
    ekf_off.step(np.zeros(3), np.zeros(2))
    assert ekf_off.monitor()["kappa"][0] == 0.0


# ---------------------------------------------------------------- parameters
def test_params_default_tied_resolve(planar, panda):
    assert EKFParams().resolve(planar) == EKFParams.default(3, 2)
    p = EKFParams.default(7, 3)
    assert len(p.qd) == 17 and len(p.rd) == 17 and p.p0 is None
    resolved = EKFParams().resolve(panda)
    assert resolved.p0_diagonal == resolved.qd  # P0 = Q (spec §2)
    s2 = panda.output_scale[0] ** 2  # the output blocks are scaled (issue 17)
    assert resolved.qd[:14] == p.qd[:14] and resolved.rd[3:] == p.rd[3:]
    np.testing.assert_allclose(resolved.qd[14:], np.array(p.qd[14:]) * s2, rtol=1e-15)
    np.testing.assert_allclose(resolved.rd[:3], np.array(p.rd[:3]) * s2, rtol=1e-15)
    # P0 = Q follows a variant's Q
    assert EKFParams().resolve(panda).replace(qd=[2e-4] * 17).p0_diagonal == (2e-4,) * 17
    with pytest.raises(InvalidInput, match=r"p0 has 3 entries, expected 2n\+m = 8"):
        EKFParams(p0=[1.0, 1.0, 1.0]).resolve(planar)
    t = EKFParams.tied(1.0, 2.0, 3.0, 4.0, 5.0, 6.0, n=3, m=2)
    assert t.qd == (1.0, 1.0, 1.0, 2.0, 2.0, 2.0, 3.0, 3.0)  # [v1 (n), v2 (n), v3 (m)]
    assert t.rd == (4.0, 4.0, 5.0, 5.0, 5.0, 6.0, 6.0, 6.0)  # [m1 (m), m2 (n), m3 (n)]
    assert dataclasses.replace(t, kappa=False).kappa is False
    assert make_allocator("ekf", planar).params.kappa_gain == 1000.0  # eq 9
    assert make_allocator("ekf", planar).params.kappa_exponent == 5.0
    d = make_allocator("ekf", planar).params.to_dict()
    assert d["qd"] == list(EKFParams.default(3, 2).qd)


def test_params_are_immutable_and_hashable():
    p = EKFParams.default(3, 2)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.kappa = False  # type: ignore[misc]
    assert hash(p) == hash(EKFParams.default(3, 2))


@pytest.mark.parametrize("kwargs, match", [
    ({"qd": [1e-4] * 7 + [0.0]}, r"qd\[7\] = 0\.0, expected every entry > 0"),
    ({"qd": np.eye(8)}, r"qd has shape \(8, 8\), expected \(any,\)"),
    ({"qd": ["a"] * 8}, r"qd = \['a', .* is not numeric"),
    ({"rd": []}, r"rd is empty"),
    ({"rd": [-1e-8] + [1e-8] * 7}, r"rd\[0\] = -1e-08, expected every entry > 0"),
    ({"p0": [1e-4] * 7 + [np.nan]}, r"p0 contains non-finite"),
    ({"kappa_gain": -1.0}, r"kappa_gain = -1\.0, expected a finite value >= 0"),
    ({"kappa_exponent": 0.0}, r"kappa_exponent = 0\.0, expected a finite value > 0"),
    ({"kappa": "yes"}, r"kappa = 'yes', expected True or False"),
])
def test_invalid_params(kwargs, match):
    with pytest.raises(InvalidInput, match=match):
        EKFParams(**kwargs)


def test_params_sizes_checked_against_robot(planar, panda):
    with pytest.raises(InvalidInput, match=r"qd has 5 entries, expected 2n\+m = 8"):
        make_allocator("ekf", planar, qd=[1e-4] * 5)
    with pytest.raises(InvalidInput, match=r"qd has 8 entries, expected 2n\+m = 17 .*panda"):
        EKF(panda, params=EKFParams.default(3, 2))


def test_state_and_covariance_are_read_only_copies(planar, q0):
    ekf = make_allocator("ekf", planar)
    ekf.reset(q0)
    ekf.step(q0, np.array([0.1, 0.0]))
    s = ekf.state
    with pytest.raises(ValueError):
        s[0] = 1.0
    assert s.shape == (8,) and ekf.covariance.shape == (8, 8)
    np.testing.assert_array_equal(ekf.reset(q0) or ekf.state, np.zeros(8))
    np.testing.assert_array_equal(ekf.covariance, np.diag(ekf.params.p0_diagonal))


def test_broken_covariance_raises_solver_error(planar, q0):
    """A covariance that is not positive definite cannot be factorised: the single filter
    raises (the batch returns NaN rows instead, tested below)."""
    ekf = make_allocator("ekf", planar)
    ekf.reset(q0)
    ekf._P = -np.eye(8)  # white box: what a diverged filter would hold
    with pytest.raises(SolverError, match=r"EKF covariance not positive definite at step 1"):
        ekf.step(q0, np.array([1.0, 0.0]))


# ---------------------------------------------------------------- batch
def test_batch_monitor_and_broken_row(planar, q0):
    """A row fed a non-finite Jacobian returns NaN and is flagged; the others are unaffected."""
    B = 4
    ekf = make_allocator("ekf", planar)
    batch = ekf.batched(B)
    ref = ekf.batched(B)
    Q = np.tile(q0, (B, 1))
    batch.reset(Q)
    ref.reset(Q)
    U = np.tile([0.3, 0.1], (B, 1))
    for k in range(5):
        kin = planar.kinematics_batch(Q)
        bad = tuple(a.copy() for a in kin)
        if k == 2:
            bad[1][1, 0, 0] = np.nan
        out = batch.step(Q, U, bad)
        good = ref.step(Q, U, kin)
        np.testing.assert_array_equal(out[[0, 2, 3]], good[[0, 2, 3]])
    mon = batch.monitor()
    assert set(mon) >= {"p_eig_min", "p_eig_max", "finite", "always_finite",
                        "worst_p_eig_min", "worst_p_eig_max", "kappa"}
    assert mon["finite"].tolist() == [True, False, True, True]
    assert mon["always_finite"].tolist() == [True, False, True, True]
    assert np.isnan(out[1]).all()
    assert (mon["p_eig_min"][[0, 2, 3]] > 0).all()
    assert (mon["worst_p_eig_min"][[0, 2, 3]] <= mon["p_eig_min"][[0, 2, 3]]).all()
    batch.keep(np.array([True, False, True, True]))
    assert batch.monitor()["finite"].all() and batch.size == 3


def test_batch_without_per_step_eigenvalues(planar, q0):
    ekf = make_allocator("ekf", planar)
    lazy = ekf.batched(3, eigenvalues_every_step=False)
    eager = ekf.batched(3)
    Q = np.tile(q0, (3, 1))
    for b in (lazy, eager):
        b.reset(Q)
    U = np.tile([0.3, 0.1], (3, 1))
    for _ in range(10):
        kin = planar.kinematics_batch(Q)
        np.testing.assert_array_equal(lazy.step(Q, U, kin), eager.step(Q, U, kin))
    m1, m2 = lazy.monitor(), eager.monitor()
    np.testing.assert_array_equal(m1["p_eig_min"], m2["p_eig_min"])
    assert "worst_p_eig_min" not in m1 and "worst_p_eig_min" in m2


# ---------------------------------------------------------------- certified stability verdict
def _rule(P, bound):
    """The monitor's eigenvalue verdict (Health.verdict) per row of P (B, N, N)."""
    from overact_pin.allocators import Health
    from overact_pin.allocators.ekf_monitor import eig_extremes as _eig_extremes
    from overact_pin.open_loop import P_COND_LIMIT

    lo, hi, fin = _eig_extremes(P)
    return Health(p_eig_min=lo, p_eig_max=hi, finite=fin).verdict(bound, P_COND_LIMIT)


def _spd(rng, eigenvalues):
    """Q diag(λ) Qᵀ for a random orthogonal Q (rows of λ: (B, N))."""
    lam = np.asarray(eigenvalues, dtype=float)
    Q, _ = np.linalg.qr(rng.standard_normal((*lam.shape, lam.shape[-1])))
    return (Q * lam[:, None, :]) @ np.swapaxes(Q, -1, -2)


@pytest.mark.parametrize("N", [8, 17])  # the planar arm's and the Panda's 2n + m
def test_certified_rows_pass_the_eigenvalue_rule(N):
    """certify_covariances is sufficient: a certified row always passes the eigenvalue rule,
    on random, borderline (condition number and growth), non-PD, NaN, inf, huge and tiny P."""
    from overact_pin.allocators.ekf import certify_covariances
    from overact_pin.open_loop import P_COND_LIMIT

    rng = np.random.default_rng(N)
    B = 400
    blocks, bounds = [], []
    # random well-conditioned to nearly singular, eigenvalues spread over 0 … 16 decades
    for top in (2.0, 8.0, 11.0, 11.5, 12.0, 12.5, 16.0):
        lam = 10.0 ** -rng.uniform(0.0, top, (B, N))
        lam[:, 0] = 1.0
        blocks.append(_spd(rng, lam * 10.0 ** rng.uniform(-8, 2, (B, 1))))
    # condition number right at the limit: λ_min = λ_max / cond · (1 ± small)
    lam = np.ones((B, N))
    lam[:, -1] = (1.0 + rng.uniform(-1e-3, 1e-3, B)) / P_COND_LIMIT
    blocks.append(_spd(rng, lam))
    # rank one (trace = λ_max) slightly shifted, and exactly diagonal with a tiny entry
    u = rng.standard_normal((B, N, 1))
    blocks.append(u @ np.swapaxes(u, 1, 2) + (10.0 ** rng.uniform(-14, -9, (B, 1, 1)))
                  * np.sum(u * u, axis=(1, 2))[:, None, None] * np.eye(N))
    d = np.ones((B, N))
    d[:, 3] = 10.0 ** rng.uniform(-13, -10, B)
    blocks.append(d[:, :, None] * np.eye(N))
    # indefinite, and a negative eigenvalue hidden under round-off
    lam = rng.uniform(0.1, 1.0, (B, N))
    lam[:, 0] = -10.0 ** rng.uniform(-17, 0, B)
    blocks.append(_spd(rng, lam))
    stack = np.concatenate(blocks)
    bound = np.full(len(stack), np.inf)
    # growth at the boundary: bound ∈ [λ_max, trace] ± round-off
    tr = np.einsum("bii->b", stack)
    bounds = tr * 10.0 ** rng.uniform(-1.5, 1e-6, len(stack))
    bound = np.where(rng.random(len(stack)) < 0.5, bounds, 1e300)
    bad = stack[:8].copy()
    bad[0, 1, 0] = bad[0, 0, 1] = np.nan
    bad[1, 2, 2] = np.inf
    bad[2, N - 1, 0] = np.inf  # only in the lower triangle
    bad[3] = 1e308 * np.eye(N)  # the trace overflows
    bad[4] *= 1e-305  # subnormal
    bad[5] = 0.0
    bad[6, 0, N - 1] = np.nan  # only in the upper triangle (eigvalsh reads the lower one)
    bad[7] *= -1.0
    stack = np.concatenate([stack, bad])
    bound = np.concatenate([bound, np.full(8, 1e300)])
    with np.errstate(all="ignore"):
        rule = _rule(stack, bound)
    cert = certify_covariances(stack, bound, P_COND_LIMIT)
    assert not (cert & ~rule).any(), np.flatnonzero(cert & ~rule)
    # the test is not vacuous: it clears every well-conditioned row without a tight bound
    easy = np.zeros(len(stack), dtype=bool)
    easy[:B] = bound[:B] == 1e300
    assert easy.any() and cert[easy].all()
    assert cert.sum() > 0.3 * rule.sum()
    assert rule.any() and (~rule).sum() > B
    assert not cert[-8:].any()
    # a condition limit beyond the round-off margin certifies nothing
    assert not certify_covariances(stack, bound, 1e14).any()


def test_screened_monitor_matches_monitor(planar, q0):
    """Rows the screen does not clear get the exact eigenvalues of monitor(), bit for bit."""
    from overact_pin.open_loop import P_COND_LIMIT

    ekf = make_allocator("ekf", planar)
    params = [EKFParams.tied(1e-4, 1e-6, 1e-6, 1e-8, 1e-8, 2.5e-3, n=3, m=2),
              EKFParams.tied(1e2, 1e-12, 1e-6, 1e-14, 1e-8, 2.5e-3, n=3, m=2)] * 2
    lazy = ekf.batched(4, params=params, eigenvalues_every_step=False)
    eager = ekf.batched(4, params=params)
    Q = np.tile(q0, (4, 1))
    for b in (lazy, eager):
        b.reset(Q)
    U = np.tile([0.3, 0.1], (4, 1))
    for _ in range(3):
        kin = planar.kinematics_batch(Q)
        lazy.step(Q, U, kin)
        eager.step(Q, U, kin)
    bound = np.array([1e-1, 1e-1, 1e-9, 1e-1])
    got = lazy.screened_monitor(bound, P_COND_LIMIT)
    ref = eager.monitor()
    assert got["certified"].tolist() == [True, False, False, False]
    for key in ("p_eig_min", "p_eig_max"):
        np.testing.assert_array_equal(got[key][1:], ref[key][1:])
        assert np.isnan(got[key][0])
    np.testing.assert_array_equal(got["finite"], ref["finite"])
    # with eigenvalues at every step: those, nothing certified
    full = eager.screened_monitor(bound, P_COND_LIMIT)
    assert not full["certified"].any()
    np.testing.assert_array_equal(full["p_eig_min"], ref["p_eig_min"])
