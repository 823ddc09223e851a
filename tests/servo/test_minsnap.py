"""Minimum snap (2.42): waypoints, continuity, optimality, and the constrained planner."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate
from mavcore.servo.dynamics import PlanarQuadrotor
from mavcore.servo.flatness import flat_to_inputs
from mavcore.servo.geometry import CylinderGeometry
from mavcore.servo.minsnap import PiecewisePolynomial, min_snap, snap_cost_matrix
from mavcore.servo.planning import PlanLimits, plan_image_trajectory

GEOM = CylinderGeometry()
VEH = PlanarQuadrotor()
SWOOP = [[-0.25, 1.6], [0.0, 0.6], [0.25, 1.6]]  # 0.5 m of x, 1 m of z (Figs 2.17-2.18)
TIMES = [0.0, 2.0, 4.0]


def test_min_snap_meets_waypoints_boundaries_and_c4():
    W = GEOM.gamma(np.array(SWOOP))
    traj = min_snap(W, TIMES)
    np.testing.assert_allclose(traj.evaluate(TIMES), W, atol=1e-12)
    for t_end in (0.0, 4.0):  # rest to rest
        np.testing.assert_allclose(traj.derivatives(t_end, 3)[0, 1:], 0.0, atol=1e-12)
    # C4 at the pickup: each derivative continuous across the segment boundary
    for order in range(5):
        left = traj.evaluate(2.0 - 1e-7, order)
        right = traj.evaluate(2.0 + 1e-7, order)
        np.testing.assert_allclose(left, right, atol=1e-4 * max(1.0, np.abs(left).max()))


def test_snap_cost_matrix_is_the_integral():
    rng = np.random.default_rng(0)
    c = rng.normal(size=8)
    T = 1.7
    Q = snap_cost_matrix(7, T)
    tt = np.linspace(0, T, 20001)
    tau = tt / T
    snap = sum(c[k] * k * (k - 1) * (k - 2) * (k - 3) * tau ** (k - 4) for k in range(4, 8)) / T**4
    assert c @ Q @ c == pytest.approx(scipy.integrate.simpson(snap**2, x=tt), rel=1e-6)


def _naive_baselines(W: np.ndarray) -> list[PiecewisePolynomial]:
    """Same waypoints and boundary conditions: (a) the single degree-8 interpolant,
    (b) piecewise degree 7 that stops (zero derivatives 1..3) at the pickup."""
    A = []
    b = []
    for t, order, val in [
        (0, 0, W[0]),
        (0, 1, 0),
        (0, 2, 0),
        (0, 3, 0),
        (4, 0, W[2]),
        (4, 1, 0),
        (4, 2, 0),
        (4, 3, 0),
        (2, 0, W[1]),
    ]:
        tau = t / 4.0
        row = [
            (np.prod(range(k, k - order, -1)) if k >= order else 0)
            * tau ** max(k - order, 0)
            / 4.0**order
            for k in range(9)
        ]
        A.append(row)
        b.append(np.broadcast_to(val, (2,)))
    coeffs = np.linalg.solve(np.array(A, float), np.array(b, float))
    single = PiecewisePolynomial(np.array([0.0, 4.0]), coeffs[None])
    stop = [min_snap(W[i : i + 2], TIMES[i : i + 2]) for i in range(2)]
    stopping = PiecewisePolynomial(np.array(TIMES), np.concatenate([s.coeffs for s in stop]))
    return [single, stopping]


def test_min_snap_has_lower_cost_than_naive_polynomials():
    W = GEOM.gamma(np.array(SWOOP))
    best = min_snap(W, TIMES)
    for naive in _naive_baselines(W):
        np.testing.assert_allclose(naive.evaluate(TIMES), W, atol=1e-10)  # same constraints
        assert best.snap_cost() < naive.snap_cost()


def test_min_snap_rejects_bad_input():
    with pytest.raises(ValueError, match="increase"):
        min_snap([[0.0], [1.0]], [0.0, 0.0])
    with pytest.raises(ValueError, match="one entry per waypoint"):
        min_snap([[0.0], [1.0]], [0.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="degree"):
        min_snap([[0.0], [1.0], [2.0]], [0.0, 1.0, 2.0], degree=4)


def test_attitude_and_visibility_limits_are_met():
    free = plan_image_trajectory(GEOM, VEH, SWOOP, TIMES)
    ts = np.linspace(0, 4, 2001)
    free_pitch = np.abs(flat_to_inputs(GEOM, VEH, free.derivatives(ts)).theta).max()
    limit = 0.8 * free_pitch
    lim = PlanLimits(max_pitch=limit, half_fov=np.radians(30))
    traj = plan_image_trajectory(GEOM, VEH, SWOOP, TIMES, lim)
    d = traj.derivatives(ts)
    pitch = np.abs(flat_to_inputs(GEOM, VEH, d).theta).max()
    assert pitch <= limit * 1.01  # sampled constraint: 1 % between samples
    assert pitch >= limit * 0.97  # the limit is active: the plan is not pushed needlessly below it
    assert np.abs(d[:, 0]).max() <= np.tan(lim.half_fov - limit) + 1e-6
    np.testing.assert_allclose(traj.evaluate(TIMES), GEOM.gamma(np.array(SWOOP)), atol=1e-6)
    assert traj.snap_cost() >= free.snap_cost() * (1 - 1e-6)  # constraints cannot lower the optimum
    with pytest.raises(ValueError, match="below half_fov"):
        plan_image_trajectory(GEOM, VEH, SWOOP, TIMES, PlanLimits(max_pitch=0.6, half_fov=0.5))


def test_waypoint_outside_visibility_bound_is_a_clear_error():
    with pytest.raises(RuntimeError, match="fixed waypoint"):
        plan_image_trajectory(
            GEOM, VEH, SWOOP, TIMES, PlanLimits(max_pitch=0.02, half_fov=np.radians(10))
        )


def test_active_visibility_bound_clips_an_overshooting_plan():
    # This plan overshoots its waypoints in v (free max |v| 0.40 > 0.35 at the waypoints), so a
    # bound of 0.37 must be active (the swoop above never leaves its waypoints' range).
    wp = [(-0.3, 1.0), (-0.1, 0.5), (0.3, 1.0)]
    ts = np.linspace(0, 4, 2001)
    free = plan_image_trajectory(GEOM, VEH, wp, TIMES)
    assert np.abs(free.derivatives(ts, 0)[:, 0]).max() > 0.39
    traj = plan_image_trajectory(GEOM, VEH, wp, TIMES, PlanLimits(half_fov=np.arctan(0.37)))
    v = traj.derivatives(ts, 0)[:, 0]
    assert np.abs(v).max() <= 0.37 * (1 + 1e-3)
    assert np.abs(v).max() >= 0.37 * (1 - 1e-3)  # active, not merely satisfied
    np.testing.assert_allclose(traj.evaluate(TIMES), GEOM.gamma(np.array(wp)), atol=1e-6)
    assert traj.snap_cost() > free.snap_cost()
