"""Pareto fusion: (4.28) against brute force, the knee against a dense search, the derived
recursions (4.25)/(4.27) against Monte-Carlo, exactness without noise, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.fusion import pareto as pa
from mavcore.fusion.models import (
    GroundTruth,
    ImuNoise,
    VisionNoise,
    simulate_measurements,
)
from mavcore.fusion.montecarlo import check_recursions
from mavcore.fusion.runner import run_pareto, run_sckf


def _random_problems(n: int, seed: int = 0) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    s = rng.uniform(1e-8, 2e-5, n)  # visual variance
    b = rng.uniform(-5e-4, 5e-4, n)  # visual bias
    h = rng.uniform(1e-8, 3e-5, n)  # inertial variance eta_a
    g = rng.uniform(-2e-3, 2e-3, n)  # gamma
    return s, b, h, g


def test_optimal_beta_minimises_pareto_objective_by_brute_force() -> None:
    s, b, h, g = _random_problems(200)
    rho = np.random.default_rng(1).uniform(0, 1, 200)
    grid = np.linspace(-1, 1, 200_001)
    beta = pa.optimal_beta(rho, s, b, h, g)
    for i in range(200):
        p1, p2 = pa.bias_and_variance(grid, s[i], b[i], h[i], g[i])
        J = (1 - rho[i]) * p2 + rho[i] * p1**2
        j_star = (1 - rho[i]) * pa.bias_and_variance(beta[i], s[i], b[i], h[i], g[i])[1] + rho[
            i
        ] * (pa.bias_and_variance(beta[i], s[i], b[i], h[i], g[i])[0] ** 2)
        assert -1 <= beta[i] <= 1
        assert j_star <= J.min() + 1e-18
        assert abs(beta[i] - grid[np.argmin(J)]) < 2e-5


def test_optimal_beta_is_clipped_to_stability_interval() -> None:
    # rho = 1 and a tiny gamma put the bias zero far outside (-1, 1)
    beta = pa.optimal_beta(1.0, 1e-6, 3e-4, 1e-6, 1e-6)
    assert beta == -1.0


def test_exact_knee_matches_dense_rho_search() -> None:
    s, b, h, g = _random_problems(100, seed=2)
    exact = pa.knee_beta_exact(s, b, h, g)
    dense, _ = pa.knee_beta_grid(s, b, h, g, rho_step=2e-5)
    p1e, p2e = pa.bias_and_variance(exact, s, b, h, g)
    p1d, p2d = pa.bias_and_variance(dense, s, b, h, g)
    gap_exact, gap_dense = np.abs(p2e - p1e**2), np.abs(p2d - p1d**2)
    scale = np.maximum(p2d, p1d**2)
    # the closed form is never worse than the dense search and lands on the same point
    assert np.all(gap_exact <= gap_dense + 1e-6 * scale)
    assert np.all(np.abs(exact - dense) < 1e-3)
    # and it lies on the Pareto set: some rho in [0, 1] maps to it
    rho = pa.rho_of_beta(exact, s, b, h, g)
    inside = np.abs(exact) < 1
    np.testing.assert_allclose(pa.optimal_beta(rho, s, b, h, g)[inside], exact[inside], atol=1e-9)


def test_exact_knee_when_the_gap_is_linear_in_beta() -> None:
    # s + eta_a = gamma^2 makes P2 - P1^2 linear in beta (no quadratic term): the knee is
    # its root, where P2 = P1^2, as the dense search finds
    s, b, h, g = 1.0, 0.5, 3.0, 2.0
    exact = pa.knee_beta_exact(s, b, h, g)
    dense, _ = pa.knee_beta_grid(s, b, h, g, rho_step=1e-5)
    p1, p2 = pa.bias_and_variance(exact, s, b, h, g)
    assert p2 == pytest.approx(p1 * p1, abs=1e-12)
    assert float(exact) == pytest.approx(float(dense), abs=1e-4)


def test_exact_knee_covers_every_branch() -> None:
    # The scenarios' problems mostly end at the variance minimiser; draw problems over
    # decades so that the quadratic root and the clipped bias end are both exercised, and
    # compare with a dense search along the Pareto path beta_v -> beta_b (4.29).
    rng = np.random.default_rng(11)
    n = 400

    def log_uniform(lo: float, hi: float) -> np.ndarray:
        return 10 ** rng.uniform(lo, hi, n)

    s, h = log_uniform(-9, -5), log_uniform(-9, -5)
    b = rng.choice([-1.0, 1.0], n) * log_uniform(-4.5, -2.5)
    g = rng.choice([-1.0, 1.0], n) * log_uniform(-4, -2)

    def gap(beta: np.ndarray) -> np.ndarray:
        p1, p2 = pa.bias_and_variance(beta, s, b, h, g)
        return p2 - p1 * p1

    beta_v, beta_b = s / (s + h), np.clip(-b / g, -1.0, 1.0)
    branch = np.where(gap(beta_v) >= 0, 0, np.where(gap(beta_b) <= 0, 2, 1))
    assert np.all(np.bincount(branch, minlength=3) >= 30)  # variance end, root, bias end
    path = beta_v[:, None] + (beta_b - beta_v)[:, None] * np.linspace(0.0, 1.0, 4001)
    p1, p2 = pa.bias_and_variance(path, s[:, None], b[:, None], h[:, None], g[:, None])
    dense = path[np.arange(n), np.argmin(np.abs(p2 - p1 * p1), axis=1)]
    exact = pa.knee_beta_exact(s, b, h, g)
    spacing = np.abs(beta_b - beta_v) / 4000
    assert np.all(np.abs(exact - dense) <= spacing + 1e-12)
    scale = np.maximum(p2.max(axis=1), (p1 * p1).max(axis=1))
    assert np.all(np.abs(gap(exact)) <= np.abs(gap(dense)) + 1e-9 * scale)


def test_kernels_integrate_constant_and_linear_acceleration() -> None:
    N, T = 7, 0.01
    for kind in ("triangular", "zoh"):
        c = pa.displacement_kernel(N, T, kind)
        assert c.shape == (2 * N,)
        assert c.sum() == pytest.approx((N * T) ** 2)  # constant a: second difference h^2 a
    # triangular is exact for a cubic position: x(k) - 2x(k-N) + x(k-2N) = sum c_j a(j)
    c = pa.displacement_kernel(N, T, "triangular")
    t = np.arange(2 * N + 1) * T
    x = 0.3 * t**3 - 0.7 * t**2 + 0.2 * t
    a = 1.8 * t - 1.4
    assert x[-1] - 2 * x[N] + x[0] == pytest.approx(np.dot(c, a[:-1]), abs=1e-15)


def test_bad_input_raises() -> None:
    with pytest.raises(ValueError, match=">= 1"):
        pa.displacement_kernel(0, 0.01)
    with pytest.raises(ValueError, match="unknown kernel"):
        pa.displacement_kernel(2, 0.01, "simpson")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="rho step"):
        pa.rho_grid(0.0)
    est = pa.ParetoFusion(3, 0.01)
    z3 = np.zeros((1, 3, 3))
    with pytest.raises(RuntimeError, match="reset"):
        est.step(z3, z3, z3, np.zeros((1, 3)), 1e-6, 0.0)
    est.reset(1)
    with pytest.raises(ValueError, match="first period"):
        est.step(z3, z3, z3, None, 1e-6, 0.0)
    with pytest.raises(ValueError, match="expected 3 accelerations"):
        est.step(np.zeros((1, 4, 3)), z3, z3, np.zeros((1, 3)), 1e-6, 0.0)
    with pytest.raises(ValueError, match="unknown knee"):
        pa.ParetoFusion(3, 0.01, knee="golden")  # type: ignore[arg-type]


def _polynomial_truth(
    frames: int, N: int, dt: float, degree3: bool, euler: tuple[float, float, float]
) -> GroundTruth:
    t = np.arange(frames * N + 1) * dt
    k3 = np.array([0.02, -0.01, 0.015]) if degree3 else np.zeros(3)
    k2 = np.array([0.1, 0.05, -0.08])
    pos = k3 * t[:, None] ** 3 + k2 * t[:, None] ** 2
    acc = 6 * k3 * t[:, None] + 2 * k2
    return GroundTruth(t, pos, acc, np.broadcast_to(np.asarray(euler), pos.shape).copy())


@pytest.mark.parametrize(
    "N,kernel,cubic", [(1, "triangular", True), (4, "triangular", True), (4, "zoh", False)]
)
def test_recursions_match_monte_carlo(N: int, kernel: str, cubic: bool) -> None:
    # The derived (4.25)/(4.27) predict the bias and variance of every fused displacement;
    # 20000 runs estimate them to ~1 % (variance) and ~0.5 % (mean); the bar is 5 %.
    # Polynomial motions on which each kernel is exact (cubic: triangular; quadratic: zoh).
    truth = _polynomial_truth(14, N, 0.1 / N, cubic, (-np.pi / 4, np.pi / 8, -np.pi / 6))
    # visual noise comparable to the inertial prediction's, so that beta is far from 0
    vis = (
        VisionNoise(1e-3, 4e-3, 3e-4, 0.0, 10.0)
        if N == 1
        else VisionNoise(2e-4, 6e-4, 3e-4, 0.0, 10.0)
    )
    imu = ImuNoise(0.3, [0.02, 0.03, 0.01])
    chk = check_recursions(truth, N, imu, vis, [5.0, 0.0, 0.0], 20_000, seed=7, kernel=kernel)  # type: ignore[arg-type]
    assert np.any(np.abs(chk.beta[2:]) > 0.05)  # the inertial branch really contributes
    assert np.all(np.abs(chk.variance_ratio - 1) < 0.05), chk.variance_ratio
    assert np.all(chk.mean_gap < 0.05 + 4 * chk.mean_sampling_error), chk.mean_gap


@pytest.mark.parametrize("N", [1, 4])
def test_bias_recursion_carries_the_acceleration_error_mean(N: int) -> None:
    # With the scenarios' small attitude noise the E{w_a} term of (4.25) is below the
    # Monte-Carlo resolution of P1, so a wrong sign or a dropped E{cos}/E{sin} factor
    # (Lemma A.2.1) would pass the 5 % test above. Large attitude noise makes that term
    # many sampling errors wide; the empirical mean must still sit on P1.
    truth = _polynomial_truth(14, N, 0.1 / N, True, (-np.pi / 4, np.pi / 8, -np.pi / 6))
    bias = 3e-4
    vis = (
        VisionNoise(1e-3, 4e-3, bias, 0.0, 10.0)
        if N == 1
        else VisionNoise(2e-4, 6e-4, bias, 0.0, 10.0)
    )
    imu = ImuNoise(0.3, [0.15, 0.2, 0.1])
    chk = check_recursions(truth, N, imu, vis, [5.0, 0.0, 0.0], 4000, seed=9)
    standard_error = np.sqrt(chk.p2 / chk.runs)
    # the acceleration term is visible: the error mean is far from the visual bias alone
    assert np.max(np.abs(chk.mean - bias) / standard_error) > 15
    assert np.max(np.abs(chk.mean - chk.p1) / standard_error) < 4.5


def test_recursion_check_pools_batches() -> None:
    # many runs go in memory-bounded batches; pooled moments are those of one big batch
    truth = _polynomial_truth(10, 2, 0.05, True, (-np.pi / 4, np.pi / 8, -np.pi / 6))
    imu, vis = ImuNoise(0.3, [0.02, 0.03, 0.01]), VisionNoise(1e-3, 4e-3, 3e-4, 0.0, 10.0)
    one = check_recursions(truth, 2, imu, vis, [5.0, 0.0, 0.0], 3000, seed=3)
    pooled = check_recursions(truth, 2, imu, vis, [5.0, 0.0, 0.0], 3000, seed=3, chunk=700)
    np.testing.assert_array_equal(pooled.p1, one.p1)
    np.testing.assert_array_equal(pooled.p2, one.p2)
    assert pooled.runs == 3000
    standard_error = np.sqrt(2 * one.p2 / 3000)  # of the difference of two independent means
    assert np.all(np.abs(pooled.mean - one.mean) < 4.5 * standard_error)
    assert np.all(np.abs(pooled.var / one.var - 1) < 0.25)
    with pytest.raises(ValueError, match=">= 1"):
        check_recursions(truth, 2, imu, vis, [5.0, 0.0, 0.0], 0)


def test_thesis_independence_assumption_mispredicts_async_variance() -> None:
    # The thesis treats w(m-1) and this period's acceleration noise as independent
    # (before (4.27)); with N > 1 the kernels overlap and that variance is off.
    truth = _polynomial_truth(14, 4, 0.025, True, (-np.pi / 4, np.pi / 8, -np.pi / 6))
    imu = ImuNoise(0.3, [0.02, 0.03, 0.01])
    vis = VisionNoise(3e-3, 6e-3, 3e-4, 0.0, 10.0)  # noisy vision: beta ~ 0.6, the term matters
    worst = {}
    for overlap in (True, False):
        chk = check_recursions(
            truth, 4, imu, vis, [5.0, 0.0, 0.0], 20_000, seed=8, overlap_covariance=overlap
        )
        worst[overlap] = np.max(np.abs(chk.variance_ratio - 1))
    assert worst[True] < 0.05 and worst[False] > 0.10, worst


def test_estimators_exact_without_noise() -> None:
    N, dt = 5, 0.02
    for cubic in (True, False):
        truth = _polynomial_truth(30, N, dt, cubic, (0.2, -0.1, 0.4))
        imu = ImuNoise(0.0, 0.0)
        vis = VisionNoise(0.0, 0.0, 0.0, 0.0, 1.0)
        meas = simulate_measurements(
            truth, N, imu, vis, [0.0, 0.0, 0.0], 2, np.random.default_rng(0)
        )
        # the estimators believe in noise that the data do not have: any beta is exact
        meas.imu_noise = ImuNoise(0.2, [0.02, 0.03, 0.01])
        meas.vision_var = np.full_like(meas.vision_var, 1e-6)
        meas.vision_bias = np.full(3, 3e-4)
        frames = truth.position[::N]
        for knee in ("exact", "grid"):
            est = run_pareto(meas, knee=knee)  # type: ignore[arg-type]
            assert np.max(np.abs(est.extras["beta"])) > 0.01
            np.testing.assert_allclose(
                est.positions, np.broadcast_to(frames, est.positions.shape), atol=1e-12
            )
        if not cubic:  # Euler propagation of the SC-KF is exact for constant acceleration
            # no attitude noise in its belief: it would subtract a non-zero mean error
            meas.imu_noise = ImuNoise(0.2, 0.0)
            meas.vision_bias = np.zeros(3)
            kf = run_sckf(meas, bias_prior_mean=0.0, bias_prior_std=1e-4)
            np.testing.assert_allclose(
                kf.positions, np.broadcast_to(frames, kf.positions.shape), atol=1e-12
            )
