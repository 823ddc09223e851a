"""Straight segments on the grown grid: the exact cell traversal, the planner's paths
between exact (off-centre) endpoints, and the trajectory refinement's precondition."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.planning import (
    GridPlanner,
    PlannerConfig,
    PlanningError,
    PlanningGrid,
    VehicleShape,
    free_trajectory,
    route_through,
)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_segment_cells_are_every_cell_the_segment_passes_through(seed):
    rng = np.random.default_rng(seed)
    grid = PlanningGrid.from_mask(np.zeros((12, 12, 6), bool), [-0.3, 0.2, 0.0], 0.1)
    for _ in range(50):
        a, b = rng.uniform([-0.3, 0.2, 0.0], [0.9, 1.4, 0.6], (2, 3))
        if rng.random() < 0.3:  # through cell edges and corners: between cell centres
            a, b = grid.centre_of(grid.cell_of(np.stack([a, b])))
        cells = grid.segment_cells(a, b)
        lo = grid.lo + cells * grid.cube_size  # (m, 3) lower corners
        u = np.linspace(0.0, 1.0, 20001)[:, None]
        dense = a + u * (b - a)
        # every point of the segment lies in (the closed volume of) a cell returned
        inside = np.all(
            (dense[:, None] >= lo[None] - 1e-9) & (dense[:, None] <= lo[None] + 0.1 + 1e-9),
            axis=2,
        )
        assert inside.any(axis=1).all()
        # and every cell returned holds more than a point of it: a stretch of the segment
        strictly = np.all((dense[:, None] > lo[None]) & (dense[:, None] < lo[None] + 0.1), axis=2)
        assert strictly.any(axis=0).all() or len(cells) == 1


def test_segment_cells_leave_out_the_cells_a_diagonal_only_touches_at_a_corner():
    grid = PlanningGrid(np.zeros(3), 1.0, np.zeros((3, 3, 1), bool), np.zeros((3, 3, 1), bool))
    cells = grid.segment_cells([0.5, 1.5, 0.5], [1.5, 0.5, 0.5])  # through the corner (1, 1)
    assert cells.tolist() == [[0, 1, 0], [1, 0, 0]]
    blocked = np.zeros((3, 3, 1), bool)
    blocked[1, 1, 0] = blocked[0, 0, 0] = True
    grid = PlanningGrid(np.zeros(3), 1.0, blocked, blocked)
    assert grid.segment_free([0.5, 1.5, 0.5], [1.5, 0.5, 0.5])
    assert not grid.segment_free([0.5, 1.5, 0.5], [1.5, 0.6, 0.5])  # through (1, 1)


def test_segment_free_sees_a_corner_that_quarter_cube_samples_step_over():
    blocked = np.zeros((4, 4, 1), bool)
    blocked[2, 1, 0] = True
    grid = PlanningGrid(np.zeros(3), 1.0, blocked, blocked)
    # slope 1, 0.01 cube below the blocked cell's corner (2, 2): clips a 0.01 triangle
    a, b = np.array([0.5, 0.49, 0.5]), np.array([3.5, 3.49, 0.5])
    samples = a + np.linspace(0.0, 1.0, 18)[:, None] * (b - a)  # every quarter cube
    assert grid.is_free(samples).all()
    assert not grid.segment_free(a, b)
    assert grid.segment_blocked(a, b).tolist() == [[2, 1, 0]]
    assert grid.segment_free(a + [0.0, 0.02, 0.0], b + [0.0, 0.02, 0.0])  # 0.01 above


@pytest.mark.parametrize("growth", ["box", "cylinder"])
def test_grid_paths_between_off_centre_endpoints_are_free_segments(growth):
    # The shortcut sees lines between cell centres; the path's ends are the exact start
    # and goal. Before, the segment from the exact start (goal) to its neighbour was not
    # checked and crossed blocked cubes (first in world 10 with the box growth, world 11
    # with the cylinder), and a trajectory refined onto such a segment never became free
    # ("trajectory still leaves the free space after 6 refinements", the inspection
    # scenario's failure).
    plans = 0
    for seed in range(40):
        rng = np.random.default_rng(seed)
        obstacles = np.zeros((30, 30, 3), bool)
        for _ in range(3):
            c = rng.integers(5, 25, 2)
            obstacles[c[0] : c[0] + rng.integers(1, 5), c[1] : c[1] + rng.integers(1, 5), :] = True
        grid = PlanningGrid.from_mask(obstacles, [0, 0, 0], 0.1, VehicleShape(), growth=growth)
        for _ in range(10):
            start, goal = rng.uniform([0.05, 0.05, 0.1], [2.95, 2.95, 0.2], (2, 3))
            try:
                path = GridPlanner().plan(grid, start, goal)
            except PlanningError:
                continue
            plans += 1
            w = path.waypoints
            assert np.array_equal(w[0], start) and np.array_equal(w[-1], goal)
            assert all(grid.segment_free(a, b) for a, b in zip(w[:-1], w[1:])), seed
            free_trajectory(w, grid, PlannerConfig(v_max=0.4))  # refines onto free lines
    assert plans > 150


def test_free_trajectory_names_a_blocked_segment_instead_of_refining_it():
    obstacles = np.zeros((30, 30, 3), bool)
    obstacles[14:16, 10:20, :] = True
    grid = PlanningGrid.from_mask(obstacles, [0, 0, 0], 0.1)
    through = [[0.55, 1.45, 0.15], [2.55, 1.45, 0.15]]  # straight through the pillar
    with pytest.raises(PlanningError, match=r"segment from waypoint 0 .* crosses blocked cubes"):
        free_trajectory(through, grid, PlannerConfig())
    with pytest.raises(PlanningError, match=r"waypoint 1 of 2 .* is in a blocked cube"):
        free_trajectory([[0.55, 1.45, 0.15], [1.45, 1.45, 0.15]], grid, PlannerConfig())


def test_route_through_leaves_out_blocked_points_and_detours_blocked_segments():
    obstacles = np.zeros((30, 30, 3), bool)
    obstacles[14:16, 8:22, :] = True  # a pillar
    obstacles[0:13, 17, :] = obstacles[12, 17:30, :] = True  # walls round a free pocket
    grid = PlanningGrid.from_mask(obstacles, [0, 0, 0], 0.1, growth="cylinder")
    start = [0.47, 0.43, 0.15]
    points = [
        [2.52, 1.53, 0.15],  # behind the pillar: detour
        [1.49, 1.53, 0.15],  # inside the grown pillar: left out
        [0.31, 2.81, 0.15],  # free, in the pocket no path reaches: left out
        [2.52, 0.47, 0.15],  # from the last point kept, not from the unreachable one
    ]
    assert grid.is_free(points).tolist() == [True, False, True, True]
    route = route_through(start, points, grid)
    assert np.array_equal(route[0], start) and np.array_equal(route[-1], points[3])
    kept = [p for p in points if any(np.array_equal(p, r) for r in route)]
    assert kept == [points[0], points[3]]
    assert len(route) > 3  # the detour's waypoints
    assert all(grid.segment_free(a, b) for a, b in zip(route[:-1], route[1:]))
    free_trajectory(route, grid, PlannerConfig(v_max=0.4))
    with pytest.raises(PlanningError, match="route start"):
        route_through(points[1], points, grid)
