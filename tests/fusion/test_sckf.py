"""SC-KF baseline: consistent (NEES) on its own model; batched propagation equals per-sample."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.fusion.sckf import StochasticCloningKF
from scipy.stats import chi2


def _simulate_own_model(runs: int, frames: int, N: int, dt: float, seed: int):
    """Data drawn from exactly the filter's model: white Gaussian input noise, constant
    bias from the prior, Gaussian relative-position noise."""
    rng = np.random.default_rng(seed)
    L = np.array([[0.3, 0.0, 0.0], [0.1, 0.25, 0.0], [-0.05, 0.08, 0.35]])
    Q = L @ L.T
    bias_mean, bias_std, vel_std = np.array([3e-4, -1e-4, 2e-4]), 5e-4, 0.05
    t = np.arange(frames * N) * dt
    acc_meas = np.stack([np.sin(t), np.cos(0.5 * t), 0.3 * t / t[-1]], axis=-1)
    acc_meas = np.broadcast_to(acc_meas, (runs,) + acc_meas.shape)
    acc_true = acc_meas - rng.standard_normal(acc_meas.shape) @ L.T
    bias = bias_mean + bias_std * rng.standard_normal((runs, 3))
    v = vel_std * rng.standard_normal((runs, 3))
    p = np.zeros((runs, 3))
    v0 = v.copy()
    R = np.array([1e-6, 4e-6, 2.5e-6])
    truth_p, truth_v, z = [], [], []
    for m in range(frames):
        p_prev = p.copy()
        for j in range(m * N, (m + 1) * N):
            p = p + dt * v + 0.5 * dt * dt * acc_true[:, j]
            v = v + dt * acc_true[:, j]
        truth_p.append(p)
        truth_v.append(v)
        z.append(p - p_prev + bias + np.sqrt(R) * rng.standard_normal((runs, 3)))
    return (
        acc_meas,
        Q,
        bias_mean,
        bias_std,
        vel_std,
        R,
        bias,
        v0,
        np.array(truth_p),
        np.array(truth_v),
        np.array(z),
    )


def test_sckf_is_consistent_on_its_own_model() -> None:
    runs, frames, N, dt = 400, 60, 10, 0.01
    acc, Q, bmean, bstd, vstd, R, bias, _, tp, tv, z = _simulate_own_model(
        runs, frames, N, dt, seed=5
    )
    kf = StochasticCloningKF(dt, bias_prior_mean=bmean, bias_prior_std=bstd, velocity_std=vstd)
    kf.reset(runs)
    Qs = np.broadcast_to(Q, (runs, N, 3, 3))
    lo, hi = chi2.ppf([0.0005, 0.9995], 9 * runs) / runs
    for m in range(frames):
        kf.propagate(acc[:, m * N : (m + 1) * N], Qs)
        kf.update(z[m], R)
        if m % 10 == 9:
            e = np.concatenate([kf.position - tp[m], kf.velocity - tv[m], kf.bias - bias], axis=1)
            P = kf.P[:, :9, :9]
            nees = np.einsum("bi,bi->b", e, np.linalg.solve(P, e[..., None])[..., 0])
            assert lo < nees.mean() < hi, (m, nees.mean(), lo, hi)


def test_batched_propagation_equals_sequential_steps() -> None:
    rng = np.random.default_rng(2)
    runs, N, dt = 3, 7, 0.01
    acc = rng.normal(size=(runs, N, 3))
    A = rng.normal(size=(runs, N, 3, 3))
    cov = A @ np.swapaxes(A, -1, -2)
    a, b = StochasticCloningKF(dt, 1e-4, 1e-3, 0.1), StochasticCloningKF(dt, 1e-4, 1e-3, 0.1)
    a.reset(runs, velocity=rng.normal(size=(runs, 3)))
    b.reset(runs, velocity=a.velocity.copy())
    a.propagate(acc, cov)
    for j in range(N):
        b.propagate(acc[:, j : j + 1], cov[:, j : j + 1])
    np.testing.assert_allclose(a.x, b.x, atol=1e-13)
    np.testing.assert_allclose(a.P, b.P, atol=1e-13)


def test_update_reclones_position() -> None:
    kf = StochasticCloningKF(0.01)
    kf.reset(2)
    kf.propagate(np.ones((2, 10, 3)), np.broadcast_to(0.01 * np.eye(3), (2, 10, 3, 3)))
    kf.update(np.full((2, 3), 0.005), 1e-6)
    np.testing.assert_array_equal(kf.x[:, 9:12], kf.position)
    np.testing.assert_array_equal(kf.P[:, 9:12, :], kf.P[:, 0:3, :])
    assert np.all(np.linalg.eigvalsh(kf.P) > -1e-15)


def test_bad_parameters_raise() -> None:
    with pytest.raises(ValueError, match="positive"):
        StochasticCloningKF(0.0)
    with pytest.raises(ValueError, match="non-negative"):
        StochasticCloningKF(0.01, bias_prior_std=-1.0)
