"""Path planning on the thesis' cube map (3.5.2-3.5.3, 3.6).

- :class:`PlanningGrid`: the cube map as a dense grid over the workspace, obstacles grown
  by the 50 x 50 x 20 cm vehicle, unknown cubes optionally blocked;
- :class:`GridPlanner` (D* Lite, C++, incremental) and :class:`SamplingPlanner` (OMPL
  RRT-Connect + simplification): waypoint paths;
- :class:`QuinticTrajectory`: concatenated fifth-order polynomials through the
  waypoints, C2 at the joins, within v_max;
- :class:`PathPlanner`: both in one call, the trajectory checked against the grid;
  :func:`route_through`: a waypoint route made free on the current grid (detours);
- :class:`PathMonitor`: the trajectory against the updated map within a visibility
  horizon: clear, replan, brake or escape.
"""

from __future__ import annotations

from mavcore.planning.config import MonitorConfig, PlannerConfig, VehicleShape
from mavcore.planning.grid import PlanningGrid, inflation_cells
from mavcore.planning.monitor import MonitorReport, PathMonitor, Verdict
from mavcore.planning.pipeline import PathPlanner, Plan, free_trajectory, route_through
from mavcore.planning.planners import (
    GridPlanner,
    PlannedPath,
    PlanningError,
    SamplingPlanner,
    make_planner,
)
from mavcore.planning.quintic import QuinticTrajectory

__all__ = [
    "GridPlanner",
    "MonitorConfig",
    "MonitorReport",
    "PathMonitor",
    "PathPlanner",
    "Plan",
    "PlannedPath",
    "PlannerConfig",
    "PlanningError",
    "PlanningGrid",
    "QuinticTrajectory",
    "SamplingPlanner",
    "Verdict",
    "VehicleShape",
    "free_trajectory",
    "inflation_cells",
    "make_planner",
    "route_through",
]
