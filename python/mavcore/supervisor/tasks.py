"""User module (US) and task planner (TP) of Fig 3.14.

The user gives goals (:class:`InspectGoal`, :class:`ManipulateGoal`,
:class:`WallInspectionGoal`) or single macro-actions (``TakeOff(...)``), or switches to
teleoperation; the task planner expands each into the list of macro-actions the plan
supervisor executes (3.5.2; the manipulation expansion is the one of 3.6.2).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Union

import numpy as np

from mavcore.supervisor.context import FlightContext
from mavcore.supervisor.control import Mode
from mavcore.supervisor.macro import (
    Approach,
    Dock,
    Inspect,
    MacroAction,
    Manipulate,
    MoveTo,
    Scan,
    Surface,
    TakeOff,
    UnDock,
)

Vec = tuple[float, float, float]


@dataclass
class InspectGoal:
    """Inspect(p): reach ``pos`` and observe ``target`` facing ``yaw``."""

    pos: Vec
    yaw: float
    target: str = "target"
    dwell: float = 2.0


@dataclass
class ManipulateGoal:
    """Write on a panel: ``p`` on its surface, ``normal`` into it (3.6.2)."""

    p: Vec
    normal: Vec
    strokes: Sequence = ()
    standoff: float = 0.4
    target: str = "panel"


@dataclass
class WallInspectionGoal:
    """Visual inspection (3.6.3): coarse scan from ``view`` of a wall guessed at
    ``guess``, then fine scans of the wall the map shows (``estimate`` computes it)."""

    view: Vec
    guess: Surface
    estimate: Callable[[FlightContext], Surface]
    coarse_step: float = 0.5
    fine_step: float = 0.25
    standoff: float = 1.0
    speed: float = 0.2


Task = Union[InspectGoal, ManipulateGoal, WallInspectionGoal, MacroAction]


class TaskPlanner:
    """Expands tasks into macro-actions; a grounded vehicle takes off first."""

    def __init__(self, takeoff_height: float = 1.0) -> None:
        self.takeoff_height = takeoff_height

    def expand(self, task: Task, ctx: FlightContext) -> list[MacroAction]:
        plan: list[MacroAction] = []
        if ctx.cm.mode == Mode.GROUNDED and not isinstance(task, TakeOff):
            p = ctx.position
            plan.append(TakeOff((p[0], p[1], p[2] + self.takeoff_height)))
        if isinstance(task, MacroAction):
            return plan + [task]
        if isinstance(task, InspectGoal):
            return plan + [
                MoveTo(task.pos, task.yaw),
                Inspect(task.target, task.pos, task.yaw, task.dwell),
            ]
        if isinstance(task, ManipulateGoal):
            n = np.asarray(task.normal, float) / np.linalg.norm(task.normal)
            approach = tuple(np.asarray(task.p, float) - n * (task.standoff + 0.6))
            return plan + [
                MoveTo(approach, float(np.arctan2(n[1], n[0]))),
                Approach(task.p, task.normal, task.standoff),
                Dock(task.p, task.normal),
                Manipulate(task.target, task.p, task.strokes),
                UnDock(task.normal),
            ]
        if isinstance(task, WallInspectionGoal):
            return plan + [
                MoveTo(task.view, task.guess.facing_yaw),
                Scan(task.guess, 2 * task.standoff, task.coarse_step, task.speed),
                Scan(task.estimate, task.standoff, task.fine_step, task.speed),
            ]
        raise TypeError(f"unknown task {type(task).__name__}")


@dataclass
class UserModule:
    """Tasks in arrival order and the teleoperation switch."""

    tasks: deque = field(default_factory=deque)
    teleoperated: bool = False
    teleop_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def submit(self, task: Task) -> None:
        self.tasks.append(task)

    def next_task(self) -> Task | None:
        return self.tasks.popleft() if self.tasks else None

    def teleoperate(self, on: bool, velocity=(0.0, 0.0, 0.0)) -> None:
        self.teleoperated = on
        self.teleop_velocity = np.asarray(velocity, float)
