"""Path planners on the grown cube grid (PP of Fig 3.14): geometric waypoint paths from
a start to a goal position, with the time they took.

- :class:`GridPlanner`: D* Lite in C++ (``cpp/planning/dstar_lite.h``), 26-connected,
  shortest in the grid metric (or within ``epsilon`` x the shortest), then line-of-sight
  shortcuts. It keeps its search between calls: replanning towards the same goal after
  the map changed repairs the previous search (thesis 3.6.4's continuous replanning).
- :class:`SamplingPlanner`: OMPL's RRT-Connect in the workspace box, the grown grid as
  the validity checker, then OMPL's path simplification (shortcutting and smoothing).
  Fast in open 3-D space, not optimal; seeded for repeatable runs.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore import _core
from mavcore.planning.config import PlannerConfig
from mavcore.planning.grid import PlanningGrid

FloatArray = NDArray[np.float64]
_OMPL_SEEDED = False


class PlanningError(RuntimeError):
    """No collision-free path (start or goal blocked, or disconnected)."""


@dataclass
class PlannedPath:
    """Waypoints (n, 3) from the start to the goal, world frame."""

    waypoints: FloatArray
    method: str
    planning_ms: float
    # grid length of the cell path before shortcuts (GridPlanner only): the shortest at
    # epsilon 1, at most epsilon x the shortest otherwise
    grid_cost_m: float = float("nan")
    expansions: int = 0
    incremental: bool = False  # repaired a previous search
    extra: dict = field(default_factory=dict)

    @property
    def length(self) -> float:
        return float(np.linalg.norm(np.diff(self.waypoints, axis=0), axis=1).sum())


def _endpoints_free(grid: PlanningGrid, start: FloatArray, goal: FloatArray) -> None:
    free = grid.is_free(np.stack([start, goal]))
    if not free[0]:
        raise PlanningError(f"start {np.round(start, 3).tolist()} is inside a grown obstacle")
    if not free[1]:
        raise PlanningError(f"goal {np.round(goal, 3).tolist()} is inside a grown obstacle")


def _shortcut_centres(
    grid: PlanningGrid, cells: NDArray[np.int32], planner: _core.DStarLite
) -> FloatArray:
    """Centres of the shortcut path's cells. The shortcut joins cube centres; with the
    boundary margin an edge cube's centre is that of its part inside the inner box, so
    those lines are checked again and a blocked one gives way to the cells it skipped."""
    short = planner.shortcut(cells)
    if grid.edge is None or not grid.edge.any():
        return grid.centre_of(short)
    at = [0]  # positions of the shortcut's cells along the cell path (a subsequence)
    for c in short[1:]:
        at.append(next(i for i in range(at[-1] + 1, len(cells)) if np.array_equal(cells[i], c)))
    centres = grid.centre_of(cells)
    keep = [0]
    for i, j in zip(at[:-1], at[1:]):
        keep += [j] if grid.segment_free(centres[i], centres[j]) else list(range(i + 1, j + 1))
    return centres[keep]


def _exact_ends(
    grid: PlanningGrid, centres: FloatArray, start: FloatArray, goal: FloatArray
) -> FloatArray:
    """The shortcut path's cell centres with the exact start and goal in place of their
    cells' centres. The shortcut saw the lines between centres only: a line from the
    exact start (goal) can cross a blocked cell that the line from its cell's centre
    misses (the start 5 cm off its centre, the next waypoint diagonally past a grown
    corner), and a trajectory refined onto a blocked line never frees itself. Such an
    end keeps its cell's centre as a waypoint: inside one free cell the line is free."""
    if len(centres) == 1:  # start and goal in one cell
        return np.stack([start, goal])
    inner = list(centres[1:-1])
    head = [start] if grid.segment_free(start, (inner or [goal])[0]) else [start, centres[0]]
    tail = [goal] if grid.segment_free((inner or head)[-1], goal) else [centres[-1], goal]
    return np.stack(head + inner + tail)


class GridPlanner:
    """D* Lite on the grown grid; see the module docstring."""

    method = "dstar_lite"

    def __init__(self, epsilon: float = 1.0) -> None:
        if not 1.0 <= epsilon:
            raise ValueError(f"epsilon must be >= 1 (the suboptimality bound), got {epsilon}")
        self.epsilon = float(epsilon)
        self._planner: _core.DStarLite | None = None
        self._goal_cell: tuple[int, ...] | None = None
        self._shape: tuple[int, ...] | None = None
        self._lo: FloatArray | None = None

    def plan(self, grid: PlanningGrid, start: ArrayLike, goal: ArrayLike) -> PlannedPath:
        t0 = time.perf_counter()
        start = np.asarray(start, float).reshape(3)
        goal = np.asarray(goal, float).reshape(3)
        _endpoints_free(grid, start, goal)
        s_cell, g_cell = (tuple(int(v) for v in c) for c in grid.cell_of(np.stack([start, goal])))
        mask = grid.blocked.view(np.uint8)
        same_grid = (
            self._planner is not None
            and self._shape == grid.shape
            and self._lo is not None
            and np.allclose(self._lo, grid.lo)
        )
        incremental = same_grid and self._goal_cell == g_cell
        if incremental:
            self._planner.update_grid(mask)  # type: ignore[union-attr]
        else:
            self._planner = _core.DStarLite(mask, self.epsilon)
            self._planner.set_goal(g_cell)
            self._goal_cell, self._shape, self._lo = g_cell, grid.shape, grid.lo.copy()
        planner = self._planner
        assert planner is not None
        cells = planner.plan(s_cell)
        if len(cells) == 0:
            raise PlanningError("no collision-free path from start to goal in the grown grid")
        waypoints = _exact_ends(grid, _shortcut_centres(grid, cells, planner), start, goal)
        return PlannedPath(
            waypoints,
            self.method,
            1e3 * (time.perf_counter() - t0),
            grid_cost_m=float(planner.last_cost) * grid.cube_size,
            expansions=int(planner.last_expansions),
            incremental=incremental,
        )


class SamplingPlanner:
    """OMPL RRT-Connect + simplification; see the module docstring."""

    method = "rrt_connect"

    def __init__(self, time_limit: float = 1.0, seed: int = 0) -> None:
        self.time_limit = time_limit
        self.seed = seed

    def plan(self, grid: PlanningGrid, start: ArrayLike, goal: ArrayLike) -> PlannedPath:
        try:
            from ompl import base as ob
            from ompl import geometric as og
            from ompl import util as ou
        except ImportError as exc:  # the wheels need Python >= 3.10
            raise PlanningError(
                f"RRT-Connect needs OMPL (pip install ompl): {exc}; use method dstar_lite"
            ) from None

        t0 = time.perf_counter()
        start = np.asarray(start, float).reshape(3)
        goal = np.asarray(goal, float).reshape(3)
        _endpoints_free(grid, start, goal)
        global _OMPL_SEEDED
        if not _OMPL_SEEDED:
            # OMPL takes one global seed, before its first random number: a process then
            # repeats its sequence of plans exactly (a later seed would be ignored).
            ou.setLogLevel(ou.LogLevel.LOG_WARN)
            ou.RNG.setSeed(self.seed + 1)
            _OMPL_SEEDED = True
        space = ob.RealVectorStateSpace(3)
        bounds = ob.RealVectorBounds(3)
        lo, hi = grid.lo, grid.hi
        for k in range(3):
            bounds.setLow(k, float(lo[k]))
            bounds.setHigh(k, float(hi[k]) - 1e-9)
        space.setBounds(bounds)
        setup = og.SimpleSetup(space)
        blocked, cs, origin, edge = grid.blocked, grid.cube_size, grid.lo, grid.edge
        shape = np.array(grid.shape)

        def valid(state) -> bool:
            i = int((state[0] - origin[0]) // cs)
            j = int((state[1] - origin[1]) // cs)
            k = int((state[2] - origin[2]) // cs)
            if i < 0 or j < 0 or k < 0 or i >= shape[0] or j >= shape[1] or k >= shape[2]:
                return False
            if edge is not None and edge[i, j, k]:  # boundary margin: inside the inner box
                return bool(grid.is_free(np.array([[state[0], state[1], state[2]]]))[0])
            return not blocked[i, j, k]

        setup.setStateValidityChecker(valid)
        info = setup.getSpaceInformation()
        extent = float(np.linalg.norm(hi - lo))
        info.setStateValidityCheckingResolution(0.25 * cs / extent)  # motions at 1/4 cube
        s, g = space.allocState(), space.allocState()
        for k in range(3):
            s[k], g[k] = float(start[k]), float(goal[k])
        setup.setStartAndGoalStates(s, g)
        setup.setPlanner(og.RRTConnect(info))
        solved = setup.solve(self.time_limit)
        if not setup.haveExactSolutionPath():
            raise PlanningError(f"RRT-Connect found no path within {self.time_limit} s ({solved})")
        setup.simplifySolution()
        path = setup.getSolutionPath()
        waypoints = np.array(
            [[path.getState(i)[k] for k in range(3)] for i in range(path.getStateCount())]
        )
        waypoints[0], waypoints[-1] = start, goal
        return PlannedPath(waypoints, self.method, 1e3 * (time.perf_counter() - t0))


def make_planner(config: PlannerConfig) -> GridPlanner | SamplingPlanner:
    if config.method == "dstar_lite":
        return GridPlanner(config.epsilon)
    return SamplingPlanner(config.rrt_time_limit, config.seed)
