"""Navigation controller pieces (2.16)-(2.23) and the vehicle model (1.1), (2.22)."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.flow.control import (
    DiscreteFilter,
    NavigationConfig,
    NavigationController,
    axis_distances,
    cruise_force,
    direction_correction,
    lateral_error,
    min_mean_distance,
    roi_offset,
    select_roi,
)
from mavcore.flow.vehicle import PointMassQuadrotor, attitude_from_force
from scipy import signal

CFG = NavigationConfig()


def test_roi_offset_branches():
    v_m, v_M, th = CFG.v_min, CFG.v_cruise, 30.0
    assert roi_offset(0.0, th, v_m, v_M) == 0.0
    assert roi_offset(v_m, th, v_m, v_M) == 0.0  # boundary belongs to the zero branch
    mid = roi_offset(0.5 * (v_m + v_M), th, v_m, v_M)
    assert mid == pytest.approx(th * (1 - np.exp(-2.0)))
    assert roi_offset(100.0, th, v_m, v_M) == pytest.approx(th)


def test_roi_masks_left_right_and_forward_cone():
    v_hat = np.array([1.0, 0.0, 0.0])
    pts = np.array(
        [
            [0.0, -1.0, 0.0],  # left, abeam (azimuth 90)
            [0.0, 1.0, 0.0],  # right, abeam
            [5.0, 0.2, 0.0],  # almost straight ahead: never in the RoI
            [1.0, -1.0, 0.0],  # left, 45 deg
            [-0.5, 1.0, 0.0],  # right, 117 deg
            [0.0, -1.0, -2.0],  # left but far above the elevation limit
        ]
    )
    left, right = select_roi(pts, v_hat, 0.0)
    assert left.tolist() == [True, False, False, False, False, False]  # [50, 130] deg at rest
    assert right.tolist() == [False, True, False, False, True, False]
    left, right = select_roi(pts, v_hat, 30.0)  # fast: [20, 100] deg
    assert left.tolist() == [True, False, False, True, False, False]
    assert right.tolist() == [False, True, False, False, False, False]


@pytest.mark.parametrize(
    "dL,dR,expected",
    [
        (0.3, 0.5, (0.3 - 0.5) / 1.0),  # narrow: centre in the free space
        (1.7, 0.4, 1 - 0.4),  # right obstacle only: move left
        (0.4, 1.7, 0.4 - 1),  # left obstacle only: move right
        (1.5, 2.0, 0.0),  # free space
        (np.inf, np.inf, 0.0),  # nothing seen
    ],
)
def test_lateral_error_branches(dL, dR, expected):
    assert lateral_error(dL, dR, 1.0) == pytest.approx(expected)


def test_cruise_force_branches_and_equilibria():
    # Free space: pushes from rest, zero at v_c, brakes above.
    assert cruise_force(0.0, np.inf, CFG) == pytest.approx(CFG.f_propulsive * (1 - np.exp(-4)))
    assert cruise_force(CFG.v_cruise, np.inf, CFG) == pytest.approx(0.0, abs=1e-12)
    assert cruise_force(1.2 * CFG.v_cruise, np.inf, CFG) < 0
    # Near an obstacle but slower than v_m: no braking term (f_sM = 0).
    slow = 0.9 * CFG.v_min
    assert cruise_force(slow, 0.3, CFG) == pytest.approx(cruise_force(slow, np.inf, CFG))
    # Near an obstacle and faster than v_m: braking, more the closer the obstacle.
    assert (
        cruise_force(1.5, 0.5, CFG) < cruise_force(1.5, 0.9, CFG) < cruise_force(1.5, np.inf, CFG)
    )
    # The equilibrium speed falls from v_c toward v_m as the distance shrinks.
    speeds = np.linspace(0, CFG.v_cruise, 2001)

    def equilibrium(d):
        f = np.array([cruise_force(s, d, CFG) for s in speeds])
        return speeds[np.argmax(f <= 0)]

    eq = [equilibrium(d) for d in (np.inf, 0.9, 0.7, 0.5, 0.2)]
    assert eq[0] == pytest.approx(CFG.v_cruise, abs=2e-3)
    # gamma_v = 0.25 saturates the braking quickly: strictly slower down to 0.7 m, then flat.
    assert eq[0] > eq[1] > eq[2] >= eq[3] >= eq[4]
    assert CFG.v_min < eq[-1] < 1.2  # about 1 m/s in a 1 m corridor (thesis Fig 2.9)


def test_distances_and_spatial_mean():
    v_hat = np.array([1.0, 0.0, 0.0])
    pts = np.array([[1.0, -0.5, 0.0], [2.0, -0.4, 0.0], [3.0, -0.6, 0.0]])
    s, d = axis_distances(pts, v_hat)
    np.testing.assert_allclose(s, [1, 2, 3])
    np.testing.assert_allclose(d, [0.5, 0.4, 0.6])
    assert min_mean_distance(s, d, window=0) == pytest.approx(0.4)
    assert min_mean_distance(s, d, window=1) == pytest.approx(0.5)
    assert min_mean_distance([], [], 2) == np.inf


def test_direction_correction_turns_toward_free_space():
    v = np.array([1.0, 0.0, 0.0])
    # Corridor ahead shifts to the right (+y): the midpoint of the advanced features is right.
    left = np.array([[3.0, -0.2, 0.0], [2.0, -0.5, 0.0]])
    right = np.array([[3.0, 1.2, 0.0], [2.0, 0.5, 0.0]])
    dpsi = direction_correction(left, right, v, n_advanced=1)
    assert dpsi == pytest.approx(np.arctan2(0.5, 3.0))
    assert direction_correction(left * [1, -1, 1], right * [1, -1, 1], v, 1) == pytest.approx(-dpsi)
    assert direction_correction(left, np.zeros((0, 3)), v) == 0.0
    # Past the end of the walls every feature is behind: no U-turn toward them.
    assert direction_correction(left - [4.0, 0, 0], right - [4.0, 0, 0], v, 1) == 0.0


def test_pd_discretization_matches_the_continuous_controller():
    """C(s) (2.23) discretized at 10 Hz: same DC gain and, at 1 rad/s, within 5 % of the
    continuous frequency response."""
    pd = DiscreteFilter(CFG.pd_num, CFG.pd_den, 0.1)
    dc = np.sum(pd.b) / np.sum(pd.a)
    assert dc == pytest.approx(0.008, rel=1e-9)
    _, h_c = signal.freqs(CFG.pd_num, CFG.pd_den, worN=[1.0])
    _, h_d = signal.freqz(pd.b, pd.a, worN=[0.1])
    assert abs(h_d[0]) == pytest.approx(abs(h_c[0]), rel=0.05)


def test_controller_pushes_away_from_the_near_wall():
    ctrl = NavigationController(NavigationConfig(direction_correction=False), dt=0.1)
    xs = np.linspace(-0.5, 1.0, 20)  # abeam, inside the RoI at 1 m/s
    wall_left = np.column_stack([xs, np.full(20, -0.3), np.zeros(20)])
    wall_right = np.column_stack([xs, np.full(20, 0.9), np.zeros(20)])
    out = ctrl.update(np.vstack([wall_left, wall_right]), [1.0, 0.0, 0.0])
    assert out.e_lateral < 0 and out.force[1] > 0  # move right (+y), away from the left wall
    assert out.d_left == pytest.approx(0.3) and out.d_right == pytest.approx(0.9)


def test_vehicle_step_response_and_attitude():
    quad = PointMassQuadrotor(0.01)
    for _ in range(300):
        gyro, acc = quad.step([1.0, 0.0, 0.0])
    np.testing.assert_allclose(quad.force, [1.0, 0, 0], atol=1e-3)  # lag settled
    # After the lag (delay ~ 2 d / omega), a = F / m.
    assert quad.velocity[0] == pytest.approx(2.0 * (3.0 - 2 * 1.22 / 15.92), rel=1e-3)
    R = attitude_from_force([1.0, 0.0, 0.0], 0.0, 0.5)
    # Thrust -tau R e3 must point along (F - m g e3) (1.1): tilted nose down toward +x.
    thrust = -R[:, 2]
    np.testing.assert_allclose(
        thrust / np.linalg.norm(thrust), np.array([1.0, 0, -0.5 * 9.81]) / np.hypot(1.0, 0.5 * 9.81)
    )


def _straight_walls(half_width: float) -> np.ndarray:
    xs = np.arange(-2.0, 30.0, 0.1)
    return np.vstack(
        [
            np.column_stack([xs, np.full_like(xs, y), np.zeros_like(xs)])
            for y in (-half_width, half_width)
        ]
    )


@pytest.mark.parametrize("carry", [True, False])
def test_pd_centres_the_vehicle_despite_force_saturation(carry):
    """(2.23) is almost a pure derivative: on the double integrator it centres through the
    momentum m v_lat ~ -K_d e. The first depth map steps e from 0 to -1.2, asking for more
    than f_max in one period; if the cut part were dropped the vehicle would stay ~0.45 m
    off the centre line (K_p alone needs ~100 s). Exact depths, exact velocity."""
    cfg = NavigationConfig(direction_correction=False, carry_saturated_impulse=carry)
    ctrl = NavigationController(cfg, dt=0.1)
    quad = PointMassQuadrotor(0.01, position=np.array([0.0, -0.6, 0.0]))
    walls = _straight_walls(0.8)
    ys, forces = [], []
    for _ in range(40):
        rel = walls - quad.position
        out = ctrl.update(rel[np.linalg.norm(rel, axis=1) < 6], quad.velocity)
        forces.append(out.f_lateral)
        for _ in range(10):
            quad.step(out.force)
        ys.append(quad.position[1])
    assert np.max(np.abs(forces)) <= cfg.f_max + 1e-12
    if carry:
        assert np.max(np.abs(ys[-10:])) < 0.02
    else:
        assert np.min(np.abs(ys[-10:])) > 0.3  # the defect the carried impulse removes


def test_a_side_without_depth_keeps_its_last_distance_for_side_hold_s():
    """One period without depth on the left must not read as free space: (2.17) would
    jump to another branch and the derivative of (2.23) kick the vehicle into that wall."""
    walls = _straight_walls(0.8) + [0.0, 0.5, 0.0]  # vehicle 0.3 m from the left wall
    right_only = walls[walls[:, 1] > 0]
    v = [1.0, 0.0, 0.0]
    for hold in (1.0, 0.0):
        ctrl = NavigationController(
            NavigationConfig(direction_correction=False, side_hold_s=hold), 0.1
        )
        first = ctrl.update(walls, v)
        for _ in range(5):  # settle the PD on the constant error
            first = ctrl.update(walls, v)
        blind = ctrl.update(right_only, v)
        if hold:
            assert blind.d_left == pytest.approx(first.d_left)
            assert blind.e_lateral == pytest.approx(first.e_lateral)
            assert blind.force[1] >= first.force[1] - 1e-9  # no push toward the left wall
            for _ in range(10):  # beyond side_hold_s the side reads free again
                late = ctrl.update(right_only, v)
            assert late.d_left == np.inf
        else:
            assert blind.d_left == np.inf
            assert blind.force[1] < 0  # the kick toward the left wall (-y)
