"""Flatness (2.35)-(2.41): exact round trip against the forward model (2.30)/(2.33)."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.servo import jets
from mavcore.servo.dynamics import PlanarQuadrotor
from mavcore.servo.flatness import cartesian_jet, flat_to_inputs, image_jet
from mavcore.servo.geometry import CylinderGeometry, OutsideValidSetError

GEOM = CylinderGeometry()
VEH = PlanarQuadrotor()


def circle_path(t: np.ndarray) -> np.ndarray:
    """r(t) = (0.3 sin 1.3t, 1 + 0.25 cos 2t) and derivatives up to 4: (N, 5, 2)."""
    d = np.zeros((len(t), 5, 2))
    for k in range(5):
        d[:, k, 0] = 0.3 * 1.3**k * np.sin(1.3 * t + k * np.pi / 2)
        d[:, k, 1] = 0.25 * 2.0**k * np.cos(2 * t + k * np.pi / 2)
    d[:, 0, 1] += 1.0
    return d


def test_jets_are_exact_taylor_coefficients():
    t0 = 0.37
    tj = np.array([t0, 1.0, 0, 0, 0])
    s, c = jets.sincos(tj)
    one = np.array([1.0, 0, 0, 0, 0])
    tt = jets.mul(tj, tj)
    jet = jets.atan2(jets.mul(s, jets.sqrt(one + tt)), c + jets.div(2 * one, one + tt)) + jets.atan(
        jets.mul(tt, tj)
    )

    def f(t):
        return np.arctan2(np.sin(t) * np.sqrt(1 + t * t), np.cos(t) + 2 / (1 + t * t)) + np.arctan(
            t**3
        )

    errs = [abs(f(t0 + h) - sum(jet[k] * h**k for k in range(5))) for h in (1e-2, 5e-3)]
    assert errs[0] < 1e-9 and errs[0] / errs[1] > 25  # O(h^5) remainder


def test_image_and_cartesian_jets_invert_each_other_and_match_J():
    t = np.linspace(0, 5, 50)
    rd = circle_path(t)
    vd = image_jet(GEOM, rd)
    np.testing.assert_allclose(cartesian_jet(GEOM, vd), rd, rtol=1e-9, atol=1e-10)
    J = GEOM.jacobian(rd[:, 0])
    Jd = GEOM.jacobian_dot(rd[:, 0], rd[:, 1])
    np.testing.assert_allclose(vd[:, 1], np.einsum("nij,nj->ni", J, rd[:, 1]), atol=1e-12)  # (2.29)
    np.testing.assert_allclose(  # (2.32) rearranged: v̈ = J r̈ + J̇ ṙ
        vd[:, 2],
        np.einsum("nij,nj->ni", J, rd[:, 2]) + np.einsum("nij,nj->ni", Jd, rd[:, 1]),
        atol=1e-10,
    )


def test_flat_inputs_satisfy_forward_dynamics():
    t = np.linspace(0, 5, 60)
    rd = circle_path(t)
    fs = flat_to_inputs(GEOM, VEH, image_jet(GEOM, rd))
    # (2.30): m r̈ = f R e2 - G at the recovered (f, θ)
    np.testing.assert_allclose(
        VEH.cartesian_acceleration(fs.theta, fs.thrust), rd[:, 2], atol=1e-10
    )
    # (2.38)-(2.40) against jet derivatives of θ = atan2(F1, F2), computed independently
    Fj = jets.from_derivatives(
        np.swapaxes(VEH.mass * rd[:, 2:5] + np.array([[0, 0], [0, 0], [0, 0]]), 1, 2)
    )
    Fj[:, 1, 0] += VEH.mass * VEH.gravity
    th = jets.to_derivatives(jets.atan2(Fj[:, 0], Fj[:, 1]))
    np.testing.assert_allclose(fs.theta, th[:, 0], atol=1e-12)
    np.testing.assert_allclose(fs.theta_dot, th[:, 1], atol=1e-10)
    np.testing.assert_allclose(fs.theta_ddot, th[:, 2], atol=1e-9)
    np.testing.assert_allclose(fs.moment, VEH.inertia * th[:, 2], atol=1e-12)  # (2.41)
    # (2.33) image-plane dynamics reproduce v̈ at the flat inputs
    vd = image_jet(GEOM, rd)
    for n in range(0, len(t), 7):
        acc = VEH.image_acceleration(GEOM, vd[n, 0], vd[n, 1], fs.theta[n], fs.thrust[n])
        np.testing.assert_allclose(acc, vd[n, 2], atol=1e-10)


def test_flat_inputs_integrated_open_loop_reproduce_the_trajectory():
    # Integrate (2.30) with (f, M) from flatness, exactly re-evaluated at each RK4 stage.
    T, h = 1.0, 1e-3

    def inputs(tq):
        fs = flat_to_inputs(GEOM, VEH, image_jet(GEOM, circle_path(np.array([tq]))))
        return fs.thrust[0], fs.moment[0]

    rd0 = circle_path(np.array([0.0]))[0]
    fs0 = flat_to_inputs(GEOM, VEH, image_jet(GEOM, rd0[None]))
    s = np.array([*rd0[0], fs0.theta[0], *rd0[1], fs0.theta_dot[0]])
    tq = 0.0
    for _ in range(int(T / h)):
        k1 = VEH.derivative(s, *inputs(tq))
        k2 = VEH.derivative(s + h / 2 * k1, *inputs(tq + h / 2))
        k3 = VEH.derivative(s + h / 2 * k2, *inputs(tq + h / 2))
        k4 = VEH.derivative(s + h * k3, *inputs(tq + h))
        s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        tq += h
    np.testing.assert_allclose(s[:2], circle_path(np.array([T]))[0, 0], atol=1e-8)


def test_flatness_rejects_bad_input():
    with pytest.raises(ValueError, match="4 derivatives"):
        flat_to_inputs(GEOM, VEH, np.zeros((3, 4, 2)))
    bad = np.zeros((1, 5, 2))
    bad[0, 0] = [0.1, 0.2]
    with pytest.raises(OutsideValidSetError):
        flat_to_inputs(GEOM, VEH, bad)
