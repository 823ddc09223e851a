"""What the supervisors share: the vehicle's state, the map, the planners, the low-level
modules and the records the scenarios report (T_p, T_r, N_r, events)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mavcore.planning.grid import PlanningGrid
from mavcore.planning.monitor import PathMonitor
from mavcore.planning.pipeline import PathPlanner, Plan
from mavcore.supervisor.control import ControlManager
from mavcore.supervisor.trajectory import TrajectorySupervisor

FloatArray = NDArray[np.float64]


@dataclass
class Failure:
    """Why a micro-action failed; the plan supervisor's recovery depends on ``reason``:
    ``path_blocked`` / ``no_path`` (replan the path), ``brake``, ``escape`` (the path
    monitor's verdicts), anything else (ask the task planner for a new plan)."""

    action: str
    reason: str
    t: float


@dataclass
class FlightContext:
    """``state()`` returns the vehicle's (position, velocity) estimate; ``grid()`` the
    current planning grid (rebuilt by its owner when the map changed); ``contact_force()``
    the measured normal force against a surface (0 in free flight)."""

    state: Callable[[], tuple[FloatArray, FloatArray]]
    grid: Callable[[], PlanningGrid]
    planner: PathPlanner
    monitor: PathMonitor
    cm: ControlManager
    ts: TrajectorySupervisor
    contact_force: Callable[[], float] = lambda: 0.0
    t: float = 0.0
    plan: Plan | None = None
    failure: Failure | None = None
    planning_ms: list[float] = field(default_factory=list)
    replanning_ms: list[float] = field(default_factory=list)
    brakes: int = 0
    escapes: int = 0
    events: list[tuple[float, str, str]] = field(default_factory=list)
    notes: dict[str, Any] = field(default_factory=dict)  # results micro-actions leave

    def log(self, action: str, event: str) -> None:
        self.events.append((self.t, action, event))

    @property
    def position(self) -> FloatArray:
        return self.state()[0]

    @property
    def velocity(self) -> FloatArray:
        return self.state()[1]

    def started(self, action: str) -> list[float]:
        return [t for t, a, e in self.events if a == action and e == "start"]
