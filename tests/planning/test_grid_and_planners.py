"""Planning grid from the cube map, D* Lite against brute-force Dijkstra, RRT-Connect."""

from __future__ import annotations

import itertools
import sys

import numpy as np
import pytest
from mavcore.mapping import CubeConfig, CubeMap, PointCloud
from mavcore.planning import (
    GridPlanner,
    PathPlanner,
    PlannerConfig,
    PlanningError,
    PlanningGrid,
    SamplingPlanner,
    VehicleShape,
    inflation_cells,
)
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

# mavcore depends on OMPL from Python 3.10 on (its wheels start there), so RRT-Connect is
# there on every supported Python but 3.9; a missing OMPL elsewhere fails these tests.
NEEDS_OMPL = pytest.mark.skipif(
    sys.version_info < (3, 10),
    reason="OMPL has no wheels below Python 3.10 (mavcore needs it from 3.10)",
)


def _cube_map_with_obstacle(centre, n_points=20) -> CubeMap:
    cubes = CubeMap(CubeConfig(cube_size=0.1, obstacle_threshold=10, mark_free=False))
    pts = np.repeat(np.asarray(centre, np.float32)[None], n_points, axis=0)
    cubes.insert(PointCloud(pts, None, np.array([0.0, 0.0, 0.0])), 0.0)
    return cubes


def test_inflation_is_the_vehicle_half_size_in_cubes():
    # 50 x 50 cm footprint: circumscribed radius 0.354 m -> 4 cubes of 10 cm; 20 cm high: 1.
    assert inflation_cells(VehicleShape(), 0.1) == (4, 4, 1)
    assert inflation_cells(VehicleShape(), 1.0) == (1, 1, 1)


def test_grid_from_cube_map_grows_obstacles_and_blocks_unknown_on_request():
    cubes = _cube_map_with_obstacle([1.05, 1.05, 1.05])
    grid = PlanningGrid.from_cube_map(cubes, [0, 0, 0], [2, 2, 2])
    assert grid.shape == (20, 20, 20)
    assert grid.obstacles.sum() == 1 and grid.obstacles[10, 10, 10]
    blocked = np.argwhere(grid.blocked)
    assert blocked.min(axis=0).tolist() == [6, 6, 9]
    assert blocked.max(axis=0).tolist() == [14, 14, 11]
    assert grid.blocked.sum() == 9 * 9 * 3
    # the cylinder growth leaves out the box's x-y corners, (4, 4), (4, 3), (3, 4) cubes
    # off: their volumes are >= 0.36 m from the obstacle's, beyond the 0.354 m radius
    cylinder = PlanningGrid.from_cube_map(cubes, [0, 0, 0], [2, 2, 2], growth="cylinder")
    assert cylinder.blocked.sum() == (9 * 9 - 4 * 3) * 3
    assert not (cylinder.blocked & ~grid.blocked).any()
    # Every free cell centre keeps the vehicle's half-size from the obstacle cube's volume.
    free_centres = grid.centre_of(np.argwhere(~grid.blocked))
    box_lo, box_hi = np.array([1.0] * 3), np.array([1.1] * 3)
    gap = np.maximum(np.maximum(box_lo - free_centres, free_centres - box_hi), 0)
    horizontal = np.linalg.norm(gap[:, :2], axis=1)
    assert np.all((horizontal >= 0.35) | (gap[:, 2] >= 0.1))
    unknown = PlanningGrid.from_cube_map(
        cubes, [0, 0, 0], [2, 2, 2], block_unknown=True, free_around=[[0.5, 0.5, 0.5]]
    )
    assert not unknown.is_free([[1.5, 1.5, 1.5]])[0]  # never observed
    assert unknown.obstacles[1:10, 1:10, 4:7].sum() == 0  # the vehicle's own volume


@pytest.mark.parametrize(("cube", "seed"), [(0.1, 0), (0.05, 1), (0.2, 2), (1.0, 3)])
def test_growth_blocks_exactly_the_cubes_the_vehicle_cylinder_reaches(cube, seed):
    # Brute force: a cube is blocked iff some obstacle cube's volume is closer than the
    # horizontal radius in x-y (Euclidean gap between the squares) and closer than the
    # half-height in z.
    vehicle = VehicleShape()
    obstacles = np.random.default_rng(seed).random((14, 13, 6)) < 0.01
    obstacles[3, 4, 2] = True
    grid = PlanningGrid.from_mask(obstacles, [0, 0, 0], cube, vehicle, growth="cylinder")
    cells = np.argwhere(np.ones(obstacles.shape, bool))
    occ = np.argwhere(obstacles)
    gap = np.maximum(np.abs(cells[:, None, :] - occ[None, :, :]) - 1, 0) * cube
    near = (np.hypot(gap[..., 0], gap[..., 1]) < vehicle.horizontal_radius - 1e-9) & (
        gap[..., 2] < vehicle.half_height - 1e-9
    )
    expected = near.any(axis=1).reshape(obstacles.shape)
    np.testing.assert_array_equal(grid.blocked, expected)


def test_boundary_margin_keeps_the_centre_exactly_the_radius_inside_the_faces():
    vehicle = VehicleShape()  # radius 0.354 m = 3.54 cubes of 10 cm, half-height 1 cube
    empty = np.zeros((20, 16, 10), bool)
    assert not PlanningGrid.from_mask(empty, [0, 0, 0], 0.1, vehicle).blocked.any()
    grid = PlanningGrid.from_mask(empty, [0, 0, 0], 0.1, vehicle, boundary_margin=True)
    # blocked: the cubes wholly within the margin (3 along x and y, 1 at floor and
    # ceiling); the 4th cube from a side face is partly inside (an edge cube): a whole-
    # cube margin blocked it, which closed the docking scenario's way along its wall
    free = np.argwhere(~grid.blocked)
    assert free.min(axis=0).tolist() == [3, 3, 1]
    assert free.max(axis=0).tolist() == [16, 12, 8]
    assert len(free) == 14 * 10 * 8
    edge = np.argwhere(grid.edge)
    assert len(edge) == 14 * 10 * 8 - 12 * 8 * 8
    assert np.all((edge[:, 0] % 13 == 3) | (edge[:, 1] % 9 == 3))
    # a point is free exactly when its centre is the radius (half-height) from the faces
    rng = np.random.default_rng(0)
    p = rng.uniform([0, 0, 0], [2.0, 1.6, 1.0], (20000, 3))
    wall = np.minimum(p, np.array([2.0, 1.6, 1.0]) - p)
    inside = (wall[:, :2] >= vehicle.horizontal_radius).all(axis=1) & (wall[:, 2] >= 0.1)
    np.testing.assert_array_equal(grid.is_free(p), inside)
    # an edge cube's waypoint is the centre of its part inside: 0.377 m, not 0.35 m
    r = vehicle.horizontal_radius
    assert grid.centre_of([[3, 5, 5]])[0] == pytest.approx([0.5 * (0.4 + r), 0.55, 0.55])
    # segments: inside the inner box only, also through edge cubes
    assert grid.segment_free([r + 1e-6, 0.5, 0.5], [r + 1e-6, 1.1, 0.5])
    assert not grid.segment_free([r + 0.04, 0.5, 0.5], [r - 0.01, 1.1, 0.5])
    # a vehicle inside the margin (0.25 m from the x = 0 wall) can plan its way out
    here = [0.25, 0.8, 0.5]
    grid = PlanningGrid.from_mask(
        empty, [0, 0, 0], 0.1, vehicle, free_around=[here], boundary_margin=True
    )
    assert grid.is_free([here])[0] and not grid.is_free([[0.25, 0.2, 0.5]])[0]
    path = GridPlanner().plan(grid, here, [1.0, 0.8, 0.5])
    assert all(grid.segment_free(a, b) for a, b in zip(path.waypoints[:-1], path.waypoints[1:]))


@pytest.mark.parametrize("growth", ["box", "cylinder"])
def test_boundary_margin_leaves_the_way_between_a_box_and_a_wall_that_the_vehicle_fits(growth):
    # The docking scenario's geometry: a box whose cubes start at y = 0.8 m beside the
    # y = 0 face; the centre must keep y in [0.354, 0.446] m (the radius from both): a
    # 9.2 cm band across the cube boundary y = 0.4, so no whole cube is free in it and
    # the whole-cube margin had no path. The exact margin flies it at 0.377 m.
    obstacles = np.zeros((40, 40, 20), bool)
    obstacles[6:10, 8:12, :] = True  # x 0.6-1.0, y 0.8-1.2
    start, goal = np.array([0.3, 0.3, 0.5]), np.array([1.6, 0.6, 0.5])
    grid = PlanningGrid.from_mask(
        obstacles, [0, 0, 0], 0.1, free_around=[start], boundary_margin=True, growth=growth
    )
    plan = PathPlanner(PlannerConfig(growth=growth, boundary_margin=True)).plan(grid, start, goal)
    p = plan.trajectory.sample(plan.trajectory.times(0.01))
    # beside the box, beyond the cubes cleared round the start (4 from its cube, x < 0.8)
    passing = (p[:, 0] > 0.8) & (p[:, 0] < 1.0 + 0.354)
    assert passing.any()
    r = VehicleShape().horizontal_radius
    assert p[passing, 1].min() >= r - 1e-9 and p[passing, 1].max() <= 0.8 - r + 1e-9


def _brute_force_cost(blocked: np.ndarray, start, goal) -> float:
    """Dijkstra over every 26-connected move whose 2x2x2 block is free."""
    shape = blocked.shape
    index = np.arange(blocked.size).reshape(shape)
    rows, cols, costs = [], [], []
    for c in itertools.product(*(range(n) for n in shape)):
        if blocked[c]:
            continue
        for d in itertools.product((-1, 0, 1), repeat=3):
            n = tuple(np.add(c, d))
            if d == (0, 0, 0) or min(n) < 0 or any(n[k] >= shape[k] for k in range(3)):
                continue
            lo = np.minimum(c, n)
            hi = np.maximum(c, n) + 1
            if blocked[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]].any():
                continue
            rows.append(index[c])
            cols.append(index[n])
            costs.append(np.linalg.norm(d))
    graph = csr_matrix((costs, (rows, cols)), shape=(blocked.size, blocked.size))
    return float(dijkstra(graph, indices=index[tuple(start)])[index[tuple(goal)]])


def _assert_optimal_and_free(grid, planner, start, goal, brute):
    path = planner.plan(grid, start, goal)
    if planner.epsilon == 1.0:
        assert path.grid_cost_m == pytest.approx(brute, abs=1e-9)
    else:  # bounded suboptimal
        assert brute - 1e-9 <= path.grid_cost_m <= planner.epsilon * brute + 1e-9
    assert path.length <= path.grid_cost_m + 1e-9  # shortcuts only shorten
    for a, b in zip(path.waypoints[:-1], path.waypoints[1:]):
        assert grid.segment_free(a, b)
    return path


@pytest.mark.parametrize("epsilon", [1.0, 1.1])
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_grid_planner_is_optimal_against_brute_force_and_collision_free(seed, epsilon):
    # Raw masks (no growth) dense enough that the obstacles lengthen every path: the
    # planner must match Dijkstra, first from scratch, then repairing its search after
    # cells changed and the start moved.
    rng = np.random.default_rng(seed)
    obstacles = rng.random((12, 12, 4)) < 0.3
    obstacles[0, 0, 0] = obstacles[-1, -1, 0] = obstacles[1, 1, 0] = False
    grid = PlanningGrid(np.zeros(3), 1.0, obstacles, obstacles.copy())
    start, goal = np.array([0.5, 0.5, 0.5]), np.array([11.5, 11.5, 0.5])
    brute = _brute_force_cost(grid.blocked, (0, 0, 0), (11, 11, 0))
    assert 11 * np.sqrt(2) + 1.0 < brute < np.inf  # a path exists and it detours
    planner = GridPlanner(epsilon)
    _assert_optimal_and_free(grid, planner, start, goal, brute)
    changed = obstacles ^ (rng.random(obstacles.shape) < 0.1)
    changed[0, 0, 0] = changed[-1, -1, 0] = changed[1, 1, 0] = False
    grid = PlanningGrid(np.zeros(3), 1.0, changed, changed.copy())
    brute = _brute_force_cost(grid.blocked, (1, 1, 0), (11, 11, 0))
    assert brute < np.inf
    repaired = _assert_optimal_and_free(grid, planner, [1.5, 1.5, 0.5], goal, brute)
    assert repaired.incremental


@pytest.mark.parametrize("seed", [0, 1])
def test_grid_planner_is_optimal_on_the_grown_grid(seed):
    rng = np.random.default_rng(seed)
    obstacles = rng.random((14, 14, 5)) < 0.03
    obstacles[:2, :2], obstacles[-2:, -2:] = False, False
    grid = PlanningGrid.from_mask(obstacles, [0, 0, 0], 1.0, VehicleShape(length=0.1, width=0.1))
    assert inflation_cells(VehicleShape(length=0.1, width=0.1), 1.0) == (1, 1, 1)
    start, goal = np.array([0.5, 0.5, 0.5]), np.array([13.5, 13.5, 0.5])
    # The cleared 2x2 corners outlast the one-cell growth: both endpoints stay free.
    assert grid.is_free(np.stack([start, goal])).all()
    brute = _brute_force_cost(grid.blocked, (0, 0, 0), (13, 13, 0))
    assert 13 * np.sqrt(2) < brute < np.inf
    _assert_optimal_and_free(grid, GridPlanner(), start, goal, brute)


def test_grid_planner_reports_a_disconnected_grid():
    obstacles = np.zeros((6, 6, 3), bool)
    obstacles[3] = True  # a wall across the whole grid
    grid = PlanningGrid(np.zeros(3), 1.0, obstacles, obstacles.copy())
    with pytest.raises(PlanningError, match="no collision-free path"):
        GridPlanner().plan(grid, [0.5, 0.5, 0.5], [5.5, 5.5, 0.5])


def test_grid_planner_repairs_its_search_when_an_obstacle_appears():
    obstacles = np.zeros((30, 24, 6), bool)
    grid = PlanningGrid.from_mask(obstacles, [0, 0, 0], 0.1)
    planner = GridPlanner()
    start, goal = [0.25, 0.65, 0.35], [2.75, 0.65, 0.35]
    first = planner.plan(grid, start, goal)
    assert len(first.waypoints) == 2 and not first.incremental
    obstacles[14:16, 3:9, :] = True  # a pillar appears on the straight path
    grid = PlanningGrid.from_mask(obstacles, [0, 0, 0], 0.1)
    second = planner.plan(grid, [0.55, 0.65, 0.35], goal)
    assert second.incremental and len(second.waypoints) > 2
    fresh = GridPlanner().plan(grid, [0.55, 0.65, 0.35], goal)
    assert second.grid_cost_m == pytest.approx(fresh.grid_cost_m, abs=1e-9)
    for a, b in zip(second.waypoints[:-1], second.waypoints[1:]):
        assert grid.segment_free(a, b)


@NEEDS_OMPL
def test_planners_refuse_blocked_endpoints():
    obstacles = np.zeros((10, 10, 10), bool)
    obstacles[5, 5, 5] = True
    grid = PlanningGrid.from_mask(obstacles, [0, 0, 0], 0.1)
    for planner in (GridPlanner(), SamplingPlanner()):
        with pytest.raises(PlanningError, match="goal"):
            planner.plan(grid, [0.05, 0.05, 0.05], [0.55, 0.55, 0.55])
        with pytest.raises(PlanningError, match="start"):
            planner.plan(grid, [0.55, 0.55, 0.55], [0.05, 0.05, 0.05])


@NEEDS_OMPL
def test_rrt_connect_path_is_collision_free_around_a_wall():
    obstacles = np.zeros((40, 40, 30), bool)
    obstacles[12:16, 0:30, 0:25] = True  # a wall with a gap at large y and above
    grid = PlanningGrid.from_mask(obstacles, [0, 0, 0], 0.1)
    path = SamplingPlanner(time_limit=2.0, seed=0).plan(grid, [0.5, 1.0, 0.5], [3.0, 1.0, 0.75])
    assert np.allclose(path.waypoints[0], [0.5, 1.0, 0.5])
    assert np.allclose(path.waypoints[-1], [3.0, 1.0, 0.75])
    for a, b in zip(path.waypoints[:-1], path.waypoints[1:]):
        assert grid.segment_free(a, b)
