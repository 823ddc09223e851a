"""Closed-form absolute-scale velocity (2.5)-(2.15) on exact and noisy synthetic motion."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.flow.imu_sim import simulate_imu_trajectory, smooth_test_motion
from mavcore.flow.velocity import (
    acceleration_moments,
    build_system,
    integrate_gyro,
    propagate_velocity,
    relative_displacement,
    solve_velocity,
    station_terms,
)

T, N = 0.01, 10


@pytest.fixture(scope="module")
def motion():
    accel, omega = smooth_test_motion(3)
    return simulate_imu_trajectory(4.0, T, accel, omega, v0=np.array([0.6, -0.3, 0.2]))


def window(tr, k, n):
    """Exact R_{k-j}^k (j = 0..n) and a_{k-j} (j = 1..n) at IMU sample k."""
    R = np.stack([tr.R[k].T @ tr.R[k - j] for j in range(n + 1)])
    acc = np.stack([tr.acc[k - j] for j in range(1, n + 1)])
    return R, acc


def problem(tr, k, n_s, points):
    R, acc = window(tr, k, n_s * N)
    R_s, a_bar, st = station_terms(R, acc, N, n_s)
    fk, dk = tr.bearings(k, points)
    fs = np.stack([tr.bearings(k - int(s) * N, points)[0] for s in st])
    return fk, dk, fs, R_s, a_bar, st


POINTS = np.array(
    [
        [5.0, 1.0, -0.5],
        [4.0, -2.0, 1.0],
        [6.0, 0.5, 2.0],
        [3.5, 2.5, -1.0],
        [7.0, -1.5, -2.0],
        [5.5, 3.0, 0.5],
        [4.5, -3.0, 0.0],
        [6.5, 0.0, -1.5],
        [5.0, 2.0, 2.5],
        [3.0, -1.0, -2.5],
        [8.0, 1.5, 1.0],
        [4.2, 0.2, 3.0],
    ]
)


@pytest.mark.parametrize("n_s,n_f", [(2, 1), (2, 2), (3, 1), (3, 4), (4, 3), (2, 12)])
@pytest.mark.parametrize("formulation", ["bearing", "image_plane"])
def test_exact_on_noise_free_data(motion, n_s, n_f, formulation):
    # The image-plane rows (2.13)-(2.14) need the points in front of the camera (z > 0).
    points = POINTS[:n_f] if formulation == "bearing" else POINTS[:n_f, [1, 2, 0]]
    for k in (120, 250, 390):
        fk, dk, fs, R_s, a_bar, st = problem(motion, k, n_s, points)
        est = solve_velocity(fk, fs, R_s, a_bar, st, N, T, formulation=formulation)
        assert est.ok, est.reason
        np.testing.assert_allclose(est.velocity, motion.velocity_body(k), atol=1e-9)
        np.testing.assert_allclose(est.depths, dk, atol=1e-9)


def test_minimal_case_is_square(motion):
    fk, _, fs, R_s, a_bar, st = problem(motion, 200, 2, POINTS[:1])
    A, b = build_system(fk, fs, R_s, a_bar, st, N, T)
    assert A.shape == (4, 4) and b.shape == (4,)


def test_schur_matches_dense(motion):
    fk, _, fs, R_s, a_bar, st = problem(motion, 300, 3, POINTS)
    rng = np.random.default_rng(0)
    fk_noisy = fk + rng.normal(0, 1e-3, fk.shape)
    dense = solve_velocity(fk_noisy, fs, R_s, a_bar, st, N, T, method="dense")
    schur = solve_velocity(fk_noisy, fs, R_s, a_bar, st, N, T, method="schur")
    np.testing.assert_allclose(schur.velocity, dense.velocity, atol=1e-10)
    np.testing.assert_allclose(schur.depths, dense.depths, atol=1e-9)


def test_imu_integration_matches_positions(motion):
    """(2.11)-(2.12) reproduce the displacement of the exact sampled motion."""
    k, n = 300, 30
    R, acc = window(motion, k, n)
    r = relative_displacement(motion.velocity_body(k), acceleration_moments(acc, R, n), n, T)
    true = motion.R[k].T @ (motion.p[k - n] - motion.p[k])
    np.testing.assert_allclose(r, true, atol=1e-12)


def test_gyro_integration_and_propagation(motion):
    k, n = 350, 20
    R_true, acc = window(motion, k, n)
    R = integrate_gyro(np.stack([motion.gyro[k - j] for j in range(1, n + 1)]), T)
    np.testing.assert_allclose(R, R_true, atol=1e-12)
    v = propagate_velocity(motion.velocity_body(k - n), R, acc, n, T)
    np.testing.assert_allclose(v, motion.velocity_body(k), atol=1e-12)


def test_constant_velocity_is_reported_unobservable():
    tr = simulate_imu_trajectory(
        1.0,
        T,
        lambda t: np.zeros(3),
        lambda t: np.array([0.0, 0.1, 0.2]),
        v0=np.array([1.0, 0.2, 0.0]),
    )
    fk, _, fs, R_s, a_bar, st = problem(tr, 60, 2, POINTS[:3])
    est = solve_velocity(fk, fs, R_s, a_bar, st, N, T)
    assert est.status == "unobservable"
    assert np.all(np.isnan(est.velocity)) and "unobservable" in est.reason


def test_acceleration_below_imu_noise_is_unobservable(motion):
    """A tiny acceleration that the accelerometer noise could explain is not trusted."""
    tr = simulate_imu_trajectory(
        1.0,
        T,
        lambda t: np.array([1e-3, 0, 0]),
        lambda t: np.zeros(3),
        v0=np.array([1.0, 0.0, 0.0]),
    )
    fk, _, fs, R_s, a_bar, st = problem(tr, 60, 2, POINTS[:2])
    assert solve_velocity(fk, fs, R_s, a_bar, st, N, T).ok  # noise-free: fine
    assert solve_velocity(fk, fs, R_s, a_bar, st, N, T, sigma_acc=0.02).status == "unobservable"


def test_feature_on_motion_axis_is_degenerate():
    """A single feature straight ahead of a straight-line motion has no parallax."""
    tr = simulate_imu_trajectory(
        1.0, T, lambda t: np.array([0.5, 0, 0]), lambda t: np.zeros(3), v0=np.array([1.0, 0.0, 0.0])
    )
    fk, _, fs, R_s, a_bar, st = problem(tr, 60, 2, np.array([[10.0, 0.0, 0.0]]))
    assert solve_velocity(fk, fs, R_s, a_bar, st, N, T).status == "degenerate"


def test_noisy_estimates_are_bounded_and_covariance_is_consistent(motion):
    """Bearing noise of 0.1 mrad (about 0.05 px at 500 px focal length), 8 features over
    3 stations: the error stays small, and where the motion is well excited (acceleration
    term above 5 cm) the reported covariance has the right size (NEES ~ chi2(3))."""
    rng = np.random.default_rng(1)
    errors, nees = [], []
    for k in range(100, 400, 5):
        fk, _, fs, R_s, a_bar, st = problem(motion, k, 3, POINTS[:8])

        def noisy(f):
            g = f + rng.normal(0, 1e-4, f.shape)
            return g / np.linalg.norm(g, axis=-1, keepdims=True)

        est = solve_velocity(noisy(fk), noisy(fs), R_s, a_bar, st, N, T, sigma_bearing=1e-4)
        assert est.ok, est.reason
        e = est.velocity - motion.velocity_body(k)
        errors.append(np.linalg.norm(e))
        if est.excitation > 0.05:
            nees.append(e @ np.linalg.solve(est.velocity_cov, e))
    assert np.median(errors) < 0.05
    assert len(nees) >= 20
    assert 0.3 < np.mean(nees) / 3 < 3.0


def test_bad_input_raises(motion):
    fk, _, fs, R_s, a_bar, st = problem(motion, 200, 2, POINTS[:2])
    with pytest.raises(ValueError, match="n_s >= 2"):
        solve_velocity(fk, fs[:1], R_s[:1], a_bar[:1], st[:1], N, T)
    with pytest.raises(ValueError, match="bearings_s"):
        solve_velocity(fk, fs[:, :1], R_s, a_bar, st, N, T)
    with pytest.raises(ValueError, match="formulation"):
        solve_velocity(fk, fs, R_s, a_bar, st, N, T, formulation="polar")


def test_bias_terms_match_monte_carlo(motion):
    """The expected noise contribution to the normal equations used to remove the
    errors-in-variables bias equals its Monte-Carlo estimate."""
    from mavcore.flow.velocity import _bias_terms

    fk, _, fs, R_s, a_bar, st = problem(motion, 240, 3, POINTS[:3])
    A, b = build_system(fk, fs, R_s, a_bar, st, N, T)
    sigma, n = 1e-4, 3000
    rng = np.random.default_rng(0)
    E_AA = np.zeros((A.shape[1], A.shape[1]))
    for _ in range(n):

        def noisy(f):
            g = f + rng.normal(0, sigma, f.shape)
            return g / np.linalg.norm(g, axis=-1, keepdims=True)

        dA = build_system(noisy(fk), noisy(fs), R_s, a_bar, st, N, T)[0] - A
        E_AA += dA.T @ dA / n
    m = _bias_terms(fk, fs, R_s, a_bar, st, N, T, np.ones(len(b)), sigma)
    model = np.block([[m.Hvv, m.Hvd], [m.Hvd.T, np.diag(m.hdd)]])
    np.testing.assert_allclose(model, E_AA, atol=0.08 * np.abs(E_AA).max())


def test_robust_solver_ignores_mismatched_tracks(motion):
    """Three of twelve tracks are mismatches (wrong bearing at one station): the plain
    closed form is pulled off, RANSAC keeps the nine consistent tracks and is exact."""
    from mavcore.flow.velocity import solve_velocity_robust

    fk, _, fs, R_s, a_bar, st = problem(motion, 250, 2, POINTS)
    bad = fs.copy()
    rng = np.random.default_rng(4)
    for i in (1, 5, 9):
        bad[0, i] = bad[0, i] + rng.normal(0, 0.05, 3)
        bad[0, i] /= np.linalg.norm(bad[0, i])
    truth = motion.velocity_body(250)
    plain = solve_velocity(fk, bad, R_s, a_bar, st, N, T)
    assert not plain.ok or np.linalg.norm(plain.velocity - truth) > 0.05
    robust = solve_velocity_robust(fk, bad, R_s, a_bar, st, N, T, rng=rng, inlier_angle=1e-4)
    assert robust.ok
    np.testing.assert_allclose(robust.velocity, truth, atol=1e-9)
    assert len(robust.depths) == 9
