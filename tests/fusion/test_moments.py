"""Closed-form moments of the gravity-compensated acceleration under noisy Euler angles."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.fusion import moments as mo
from mavcore.geometry import euler_zyx_to_rotation
from numpy.polynomial.hermite_e import hermegauss

# Gauss-Hermite (probabilists') nodes: E{f(w)} for w ~ N(0, 1), exact for smooth f to 1e-15
_NODES, _WEIGHTS = hermegauss(60)
_WEIGHTS = _WEIGHTS / _WEIGHTS.sum()


def _gauss_expect(f, x: float, sigma: float) -> float:
    return float(np.sum(_WEIGHTS * f(x + sigma * _NODES)))


@pytest.mark.parametrize("x,sigma", [(0.3, 0.02), (-np.pi / 4, 0.3), (2.5, 1.0)])
def test_trig_expectations_match_quadrature(x: float, sigma: float) -> None:
    assert mo.expected_cos(x, sigma) == pytest.approx(_gauss_expect(np.cos, x, sigma), abs=1e-13)
    assert mo.expected_sin(x, sigma) == pytest.approx(_gauss_expect(np.sin, x, sigma), abs=1e-13)
    assert mo.expected_cos2(x, sigma) == pytest.approx(
        _gauss_expect(lambda a: np.cos(a) ** 2, x, sigma), abs=1e-13
    )
    assert mo.expected_sin2(x, sigma) == pytest.approx(
        _gauss_expect(lambda a: np.sin(a) ** 2, x, sigma), abs=1e-13
    )
    sc = _gauss_expect(lambda a: np.sin(a) * np.cos(a), x, sigma)
    assert mo.expected_sincos(x, sigma) == pytest.approx(sc, abs=1e-13)


def test_thesis_lemma_a22_as_printed_is_wrong() -> None:
    # printed: sigma_a^2 (1/2 - 1/2 cos 2phi) e^{-2 sigma^2}
    # true:    E{a~^2} (1/2 - 1/2 cos 2phi e^{-2 sigma^2})
    a, sa, phi, sp = 1.2, 0.3, 0.4, 0.5
    true = (a * a + sa * sa) * mo.expected_sin2(phi, sp)
    printed = sa**2 * (0.5 - 0.5 * np.cos(2 * phi)) * np.exp(-2 * sp**2)
    assert abs(true - printed) > 0.1 * true


def test_rotation_matches_geometry_convention() -> None:
    rng = np.random.default_rng(3)
    euler = rng.uniform(-np.pi, np.pi, (20, 3))
    R = mo.rotation_zyx(euler)
    for e, Ri in zip(euler, R):
        np.testing.assert_allclose(Ri, euler_zyx_to_rotation(*e), atol=1e-14)


def test_printed_thesis_matrix_is_zyx_with_phi_about_z() -> None:
    # documents the convention: the 4.1 matrix R(phi, theta, psi) as printed equals
    # Rz(phi) Ry(theta) Rx(psi), i.e. rotation_zyx with roll = psi and yaw = phi
    f, t, p = 0.3, -0.4, 0.7
    c, s = np.cos, np.sin
    printed = np.array(
        [
            [c(f) * c(t), c(f) * s(t) * s(p) - s(f) * c(p), s(f) * s(p) + c(f) * s(t) * c(p)],
            [s(f) * c(t), s(f) * s(t) * s(p) + c(f) * c(p), s(f) * s(t) * c(p) - c(f) * s(p)],
            [-s(t), c(t) * s(p), c(t) * c(p)],
        ]
    )
    np.testing.assert_allclose(printed, mo.rotation_zyx([p, t, f]), atol=1e-15)
    assert not np.allclose(printed, mo.rotation_zyx([f, t, p]))


def test_zero_attitude_noise_gives_rotated_accelerometer_covariance() -> None:
    euler = np.array([-np.pi / 4, np.pi / 8, -np.pi / 6])
    a = np.array([0.2, -0.1, 9.9])
    sig = np.array([0.1, 0.2, 0.3])
    m = mo.acceleration_error_moments(a, euler, sig, 0.0)
    R = mo.rotation_zyx(euler)
    np.testing.assert_allclose(m.mean, 0.0, atol=1e-14)
    np.testing.assert_allclose(m.cov, R @ np.diag(sig**2) @ R.T, atol=1e-14)


def test_moments_match_monte_carlo() -> None:
    rng = np.random.default_rng(0)
    euler = np.array([-np.pi / 4, np.pi / 8, -np.pi / 6])
    a = np.array([0.3, -0.2, 9.9])
    sa, se = np.array([0.3, 0.3, 0.3]), np.array([0.2, 0.3, 0.1])
    n = 400_000
    w = (
        np.einsum(
            "nij,nj->ni",
            mo.rotation_zyx(euler + rng.standard_normal((n, 3)) * se),
            a + rng.standard_normal((n, 3)) * sa,
        )
        - mo.rotation_zyx(euler) @ a
    )
    m = mo.acceleration_error_moments(a, euler, sa, se)
    std = np.sqrt(np.diag(m.cov))
    assert np.all(np.abs(w.mean(0) - m.mean) < 5 * std / np.sqrt(n))
    np.testing.assert_allclose(np.cov(w.T), m.cov, atol=0.02 * np.max(m.cov))
    assert m.var.shape == (3,)


def test_moments_vectorize_over_leading_axes() -> None:
    rng = np.random.default_rng(1)
    a = rng.normal(size=(4, 5, 3))
    e = rng.normal(size=(4, 5, 3))
    m = mo.acceleration_error_moments(a, e, 0.2, [0.02, 0.03, 0.01])
    single = mo.acceleration_error_moments(a[2, 3], e[2, 3], 0.2, [0.02, 0.03, 0.01])
    np.testing.assert_allclose(m.mean[2, 3], single.mean, atol=1e-15)
    np.testing.assert_allclose(m.cov[2, 3], single.cov, atol=1e-15)


def test_world_acceleration_inverts_specific_force() -> None:
    e = np.array([[0.1, -0.2, 0.3]])
    acc = np.array([[0.5, -0.4, 0.2]])
    np.testing.assert_allclose(mo.world_acceleration(mo.specific_force(acc, e), e), acc, atol=1e-14)
