"""Path + trajectory planning in one call, as the plan supervisor uses it (the thesis'
T_p and T_r are path plus trajectory planning, 3.6.2)."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from mavcore.planning.config import PlannerConfig
from mavcore.planning.grid import PlanningGrid
from mavcore.planning.planners import (
    GridPlanner,
    PlannedPath,
    PlanningError,
    SamplingPlanner,
    make_planner,
)
from mavcore.planning.quintic import QuinticTrajectory


@dataclass
class Plan:
    path: PlannedPath
    trajectory: QuinticTrajectory
    total_ms: float  # path + trajectory


def free_trajectory(
    waypoints: ArrayLike,
    grid: PlanningGrid,
    config: PlannerConfig,
    start_velocity: ArrayLike = (0.0, 0.0, 0.0),
    start_acceleration: ArrayLike = (0.0, 0.0, 0.0),
    t0: float = 0.0,
    rounds: int = 6,
) -> QuinticTrajectory:
    """Quintic trajectory through the waypoints whose samples (every quarter cube) all lie
    in free cells: a segment whose curve leaves the free space gets its midpoint as an
    extra waypoint, then the trajectory is fitted again. The refined curve approaches
    the straight segments between the waypoints, so those must be free: a waypoint or
    segment that is not (waypoints planned on an older map, or not planned at all)
    raises at once, naming it. The first segment keeps the start velocity, which may
    carry it off the path: that overshoot is checked like the rest."""
    P = np.asarray(waypoints, float)
    v0 = np.asarray(start_velocity, float).reshape(3)
    if np.linalg.norm(v0) > 0.05 and len(P) >= 2:
        # Replanning in flight: carry on along the current velocity for half a second
        # before turning onto the new path. Without it a first waypoint off to the side
        # makes the first segment loop out (its start velocity points elsewhere and the
        # speed limit stretches it in time).
        q = P[0] + 0.5 * v0
        if grid.segment_free(P[0], q) and grid.segment_free(q, P[1]):
            P = np.insert(P, 1, q, axis=0)
    _check_polyline(P, grid)
    for _ in range(rounds):
        traj = QuinticTrajectory.through(
            P, config.v_max, config.v_min, start_velocity, start_acceleration, t0
        )
        ts = traj.times(0.25 * grid.cube_size / config.v_max)
        bad = ~grid.is_free(traj.sample(ts))
        if not bad.any():
            return traj
        segs = np.unique(
            np.clip(np.searchsorted(traj.knots, ts[bad], side="right") - 1, 0, len(P) - 2)
        )
        mids = 0.5 * (traj.waypoints[segs] + traj.waypoints[segs + 1])
        P = np.insert(traj.waypoints, segs + 1, mids, axis=0)
    raise PlanningError(f"trajectory still leaves the free space after {rounds} refinements")


def route_through(
    start: ArrayLike,
    points: ArrayLike,
    grid: PlanningGrid,
    planner: GridPlanner | SamplingPlanner | None = None,
) -> np.ndarray:
    """A waypoint route from ``start`` through ``points`` (n, 3) whose straight segments
    are all free on ``grid``, as :func:`free_trajectory` needs: points in blocked cells
    are left out, and a blocked segment between two kept points is replaced by a path
    of ``planner`` (D* Lite by default) around what blocks it; a point no path reaches
    is left out too. Routes (scan serpentines, the rest of a route being replanned) are
    made on the map of one moment: pass them through this on the map of the moment they
    are flown, which has grown (or lost obstacles cleared round the vehicle's position).
    Raises PlanningError when ``start`` itself is blocked."""
    planner = planner or GridPlanner()
    route = [np.asarray(start, float).reshape(3)]
    if not grid.is_free(route[0][None])[0]:
        raise PlanningError(f"route start {np.round(route[0], 3).tolist()} is blocked")
    pts = np.asarray(points, float).reshape(-1, 3)
    for b in pts[grid.is_free(pts)]:
        if grid.segment_free(route[-1], b):
            route.append(b)
            continue
        try:
            route.extend(planner.plan(grid, route[-1], b).waypoints[1:])
        except PlanningError:
            continue  # unreachable point: leave it out
    return np.array(route)


def _check_polyline(P: np.ndarray, grid: PlanningGrid) -> None:
    """Raise unless every waypoint and every straight segment between two is free."""
    for i, a in enumerate(P):
        if not grid.is_free(a[None])[0]:
            raise PlanningError(
                f"waypoint {i} of {len(P)} {np.round(a, 3).tolist()} is in a blocked cube "
                f"{grid.cell_of(a)[0].tolist()}: no trajectory through it is free"
            )
    for i, (a, b) in enumerate(zip(P[:-1], P[1:])):
        bad = grid.segment_blocked(a, b)
        if len(bad):
            raise PlanningError(
                f"the straight segment from waypoint {i} {np.round(a, 3).tolist()} to "
                f"{i + 1} {np.round(b, 3).tolist()} crosses blocked cubes "
                f"{bad[:4].tolist()}: refining the trajectory onto it cannot free it"
            )


class PathPlanner:
    """Planner (per :class:`PlannerConfig`) + collision-checked quintic trajectory."""

    def __init__(self, config: PlannerConfig | None = None) -> None:
        self.config = config or PlannerConfig()
        self.planner = make_planner(self.config)

    def plan(
        self,
        grid: PlanningGrid,
        start: ArrayLike,
        goal: ArrayLike,
        start_velocity: ArrayLike = (0.0, 0.0, 0.0),
        start_acceleration: ArrayLike = (0.0, 0.0, 0.0),
        t0: float = 0.0,
    ) -> Plan:
        t_begin = time.perf_counter()
        path = self.planner.plan(grid, start, goal)
        traj = free_trajectory(
            path.waypoints, grid, self.config, start_velocity, start_acceleration, t0
        )
        return Plan(path, traj, 1e3 * (time.perf_counter() - t_begin))
