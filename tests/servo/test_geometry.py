"""Γ, Γ^-1, J and J̇ against the geometry and finite differences; the valid set S."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.servo.geometry import (
    CylinderGeometry,
    OutsideValidSetError,
    measured_from_virtual,
    pitch_rotation,
    virtual_from_measured,
)

GEOM = CylinderGeometry(radius=0.05, max_range=3.0, focal=1.0)


def sample_S(n: int, geom: CylinderGeometry = GEOM, seed: int = 0) -> np.ndarray:
    """Uniform-ish samples of S by rejection (including points close to its boundary)."""
    rng = np.random.default_rng(seed)
    pts = rng.uniform([-geom.max_range, 0], [geom.max_range, geom.max_range], (20 * n, 2))
    pts = pts[geom.in_valid_set(pts)][:n]
    near = np.array([[0.0, 2 * geom.radius], [0.07, 0.0707], [0.0, geom.max_range], [2.5, 1.6]])
    return np.vstack([pts, near[geom.in_valid_set(near)]])


def test_tangent_points_are_tangent_and_project_to_gamma():
    r = sample_S(500)
    v = GEOM.gamma(r)
    for i, t in enumerate(GEOM.tangent_points(r)):
        np.testing.assert_allclose(np.linalg.norm(t, axis=1), GEOM.radius, rtol=1e-12)  # (2.24)
        # (2.25): the ray from r_q to r_t is perpendicular to the radius at r_t
        np.testing.assert_allclose(np.sum((r - t) * t, axis=1), 0.0, atol=1e-12)
        np.testing.assert_allclose(GEOM.project(r, t), v[:, i], rtol=1e-10, atol=1e-12)
    assert np.all(v[:, 0] > v[:, 1])


def test_gamma_matches_rays_tangent_to_circle():
    # Independent check: the ray at each v_i passes at exactly R_t from the centre.
    r = sample_S(300, seed=1)
    v = GEOM.gamma(r)
    for i in range(2):
        d = -np.stack([v[:, i], np.ones(len(r))], axis=1)  # direction for v = (x_q - x)/(z_q - z)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        dist = np.abs(r[:, 0] * d[:, 1] - r[:, 1] * d[:, 0])
        np.testing.assert_allclose(dist, GEOM.radius, rtol=1e-10)


def test_gamma_inverse_round_trip_over_S():
    r = sample_S(2000, seed=2)
    np.testing.assert_allclose(GEOM.gamma_inv(GEOM.gamma(r)), r, rtol=1e-9, atol=1e-12)
    geom2 = CylinderGeometry(radius=0.2, max_range=5.0, focal=450.0)
    r2 = sample_S(500, geom2, seed=3)
    np.testing.assert_allclose(geom2.gamma_inv(geom2.gamma(r2)), r2, rtol=1e-9, atol=1e-12)


def test_jacobian_and_its_derivative_match_finite_differences():
    r = sample_S(200, seed=4)
    rho = np.linalg.norm(r, axis=1)
    r = r[(rho > 2.2 * GEOM.radius) & (rho < 0.99 * GEOM.max_range) & (r[:, 1] > 1.5 * GEOM.radius)]
    J = GEOM.jacobian(r)
    h = 1e-6
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        fd = (GEOM.gamma(r + e) - GEOM.gamma(r - e)) / (2 * h)
        np.testing.assert_allclose(J[..., k], fd, rtol=1e-6, atol=1e-6)
    rdot = np.random.default_rng(5).normal(size=r.shape)
    Jd = GEOM.jacobian_dot(r, rdot)
    fd = (GEOM.jacobian(r + h * rdot) - GEOM.jacobian(r - h * rdot)) / (2 * h)
    np.testing.assert_allclose(Jd, fd, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize(
    "r_q",
    [[0.0, 0.09], [0.0, 0.04], [0.2, 0.05], [3.1, 0.5], [0.0, -1.0], [1.0, 0.02]],
)
def test_points_outside_S_raise(r_q):
    with pytest.raises(OutsideValidSetError, match="outside the valid set"):
        GEOM.gamma(r_q)
    with pytest.raises(OutsideValidSetError):
        GEOM.jacobian(r_q)


def test_image_coordinates_outside_V_raise():
    with pytest.raises(OutsideValidSetError, match="v_1 > v_2"):
        GEOM.gamma_inv([0.1, 0.2])
    with pytest.raises(OutsideValidSetError, match="outside S"):
        GEOM.gamma_inv([0.01, -0.01])  # a 0.02 wide cylinder: farther than B_r
    with pytest.raises(ValueError, match="shape"):
        GEOM.gamma([1.0, 2.0, 3.0])
    with pytest.raises(ValueError):
        CylinderGeometry(radius=0.5, max_range=0.8)


def test_measured_to_virtual_mapping_matches_pitched_camera():
    # (2.54): project the tangent points with a camera pitched by θ (body axes R(θ)).
    r = sample_S(100, seed=6)
    theta = np.random.default_rng(7).uniform(-0.4, 0.4, len(r))
    for i, t in enumerate(GEOM.tangent_points(r)):
        d = t - r
        vm = np.empty(len(r))
        for n in range(len(r)):
            R = pitch_rotation(theta[n])
            optical, image_axis = (
                -R[:, 1],
                -R[:, 0],
            )  # camera looks along -body z, image axis -body x
            vm[n] = (d[n] @ image_axis) / (d[n] @ optical)
        np.testing.assert_allclose(
            virtual_from_measured(vm, theta), GEOM.gamma(r)[:, i], rtol=1e-9, atol=1e-12
        )
        np.testing.assert_allclose(
            measured_from_virtual(GEOM.gamma(r)[:, i], theta), vm, rtol=1e-9, atol=1e-12
        )
