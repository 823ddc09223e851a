"""Quintic trajectories (C2 joins, speed limits) and the path monitor's verdicts."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.planning import (
    MonitorConfig,
    PathMonitor,
    PathPlanner,
    PlannerConfig,
    PlanningGrid,
    QuinticTrajectory,
    Verdict,
    free_trajectory,
)


def _random_walk(n=50, seed=0):
    return np.cumsum(np.random.default_rng(seed).uniform(-1, 1, (n, 3)), axis=0)


@pytest.mark.parametrize("seed", [0, 1])
def test_quintic_joins_are_c2_and_pass_the_waypoints(seed):
    P = _random_walk(seed=seed)
    traj = QuinticTrajectory.through(P, v_max=0.5, v_min=0.1)
    assert np.abs(traj.sample(traj.knots) - traj.waypoints).max() < 1e-9
    inner = traj.knots[1:-1]
    for order in range(3):  # position, velocity, acceleration continuous at every join
        left = traj.sample(inner - 1e-9, order)
        right = traj.sample(inner + 1e-9, order)
        assert np.abs(left - right).max() < 1e-6, order
    # each piece is a true quintic: the coefficients per segment reproduce the end states
    assert traj.coeffs.shape == (len(P) - 1, 6, 3)
    assert np.allclose(traj.sample(traj.end_time, 1), 0) and np.allclose(traj.sample(0.0, 1), 0)


def test_quintic_respects_v_max_and_v_min():
    P = _random_walk()
    traj = QuinticTrajectory.through(P, v_max=0.5, v_min=0.1)
    speed = np.linalg.norm(traj.sample(np.linspace(traj.t0, traj.end_time, 100_000), 1), axis=1)
    assert speed.max() <= 0.5
    assert speed.max() > 0.45  # the limit is used, not just respected
    assert traj.min_cruise >= 0.1
    # sharp turns slow inner segments to about half of v_max: a v_min above that is refused
    assert traj.min_cruise < 0.3
    with pytest.raises(ValueError, match="within v_min"):
        QuinticTrajectory.through(P, v_max=0.5, v_min=0.3)
    straight = QuinticTrajectory.through([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]], 0.3)
    # on a straight line the inner segment cruises at 0.95 v_max exactly
    v_mid = straight.sample(0.5 * (straight.knots[1] + straight.knots[2]), 1)
    assert v_mid == pytest.approx([0.285, 0, 0], abs=1e-12)


def test_quintic_continues_from_a_moving_state():
    v0, a0 = np.array([0.2, 0.1, 0.0]), np.array([0.05, 0.0, 0.01])
    traj = QuinticTrajectory.through(
        [[1, 1, 1], [2, 1, 1], [2, 2, 1]], 0.3, start_velocity=v0, start_acceleration=a0, t0=7.0
    )
    p, v, a = traj.state(7.0)
    assert np.allclose(p, [1, 1, 1]) and np.allclose(v, v0) and np.allclose(a, a0)


def test_quintic_rejects_bad_input():
    with pytest.raises(ValueError, match="waypoints"):
        QuinticTrajectory.through([[0, 0, 0]], 0.3)
    with pytest.raises(ValueError, match="span"):
        QuinticTrajectory.through([[0, 0, 0], [0, 0, 0]], 0.3)
    with pytest.raises(ValueError, match="v_min"):
        QuinticTrajectory.through([[0, 0, 0], [1, 0, 0]], 0.3, v_min=0.3)
    with pytest.raises(ValueError, match="finite"):
        QuinticTrajectory.through([[0, 0, 0], [np.nan, 0, 0]], 0.3)


def test_planned_trajectory_stays_in_free_cells():
    obstacles = np.zeros((40, 40, 30), bool)
    obstacles[12:16, 5:25, 0:20] = True
    obstacles[24:28, 15:40, 0:20] = True
    grid = PlanningGrid.from_mask(obstacles, [0, 0, 0], 0.1)
    planner = PathPlanner(PlannerConfig(v_max=0.3))
    plan = planner.plan(grid, [0.5, 1.5, 0.5], [3.5, 3.0, 0.75])
    ts = plan.trajectory.times(0.005)
    assert grid.is_free(plan.trajectory.sample(ts)).all()
    assert np.linalg.norm(plan.trajectory.sample(ts, 1), axis=1).max() <= 0.3
    # midpoints are added where the curve would cut a grown corner
    tight = free_trajectory(plan.path.waypoints, grid, PlannerConfig(v_max=0.3))
    assert len(tight.waypoints) >= len(plan.path.waypoints)


def _straight(v_max=0.3):
    return QuinticTrajectory.through([[0.05, 0.55, 0.55], [3.95, 0.55, 0.55]], v_max)


def test_monitor_verdicts_follow_distance_and_speed():
    obstacles = np.zeros((40, 12, 12), bool)
    monitor = PathMonitor(MonitorConfig(horizon=3.0, brake_deceleration=1.0, reaction_time=0.3))
    traj = _straight()
    free_grid = PlanningGrid.from_mask(obstacles, [0, 0, 0], 0.1)
    t = traj.t0 + 2.0
    p, v, _ = traj.state(t)
    assert monitor.check(traj, t, free_grid, p, v).verdict is Verdict.CLEAR

    def verdict_with_obstacle_at(x: float, speed: float) -> Verdict:
        obst = obstacles.copy()
        obst[int(x / 0.1), :, :] = True
        grid = PlanningGrid.from_mask(obst, [0, 0, 0], 0.1)
        return monitor.check(traj, traj.t0, grid, [0.05, 0.55, 0.55], [speed, 0, 0]).verdict

    # grown by 4 cubes: an obstacle at x blocks the path from x - 0.4 m on
    assert verdict_with_obstacle_at(2.5, 0.3) is Verdict.REPLAN  # 2.1 m ahead
    assert verdict_with_obstacle_at(3.9, 0.3) is Verdict.CLEAR  # beyond the 3 m horizon
    d_stop, d_replan = monitor.distances(2.0)
    assert (d_stop, d_replan) == pytest.approx((2.6, 3.2))
    assert verdict_with_obstacle_at(3.3, 2.0) is Verdict.BRAKE  # 2.85 m: between the two
    assert verdict_with_obstacle_at(2.5, 2.0) is Verdict.ESCAPE  # 2.05 m < d_stop
    inside = obstacles.copy()
    inside[0:3, :, :] = True
    grid = PlanningGrid.from_mask(inside, [0, 0, 0], 0.1)
    report = monitor.check(traj, traj.t0, grid, [0.05, 0.55, 0.55], [0, 0, 0])
    assert report.verdict is Verdict.ESCAPE and report.blocked_distance == 0.0
