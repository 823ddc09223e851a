"""High-level supervision of thesis 3.5.1-3.5.2 (Figs 3.13-3.14) on the cube map.

- :class:`UserModule` (US): goals (:class:`InspectGoal`, :class:`ManipulateGoal`,
  :class:`WallInspectionGoal`), single macro-action tasks, teleoperation switch;
- :class:`TaskPlanner` (TP): tasks into macro-actions;
- :class:`PlanSupervisor` (PS): executes them (py_trees), preemption, recovery;
- macro-actions of Table 3.4 (:mod:`mavcore.supervisor.macro`) and their micro-actions
  (:mod:`mavcore.supervisor.micro`): the primitive supervisor (PR);
- :class:`ControlManager` (CM): the operative-mode automaton and its controllers;
- :class:`TrajectorySupervisor` (TS): streams references;
- :class:`ClosedLoop`: all of it flying the lagged point-mass vehicle, the cube map
  filled by the vehicle's camera; :mod:`mavcore.supervisor.scenarios`: thesis 3.6.
"""

from __future__ import annotations

from mavcore.supervisor.context import Failure, FlightContext
from mavcore.supervisor.control import ControlManager, Mode, ModeError, Reference
from mavcore.supervisor.macro import (
    TABLE_3_4,
    Approach,
    Brake,
    Dock,
    EscapeManoeuvre,
    Hover,
    Inspect,
    Land,
    MacroAction,
    Manipulate,
    MoveCircular,
    MoveTo,
    Scan,
    Surface,
    TakeOff,
    UnDock,
)
from mavcore.supervisor.plan import PlanSupervisor, PreemptionRecord
from mavcore.supervisor.sim import ClosedLoop, DepthSensor, HorizonSensor, LoopConfig, Wall
from mavcore.supervisor.tasks import (
    InspectGoal,
    ManipulateGoal,
    TaskPlanner,
    UserModule,
    WallInspectionGoal,
)
from mavcore.supervisor.trajectory import TrajectorySupervisor

__all__ = [
    "TABLE_3_4",
    "Approach",
    "Brake",
    "ClosedLoop",
    "ControlManager",
    "DepthSensor",
    "Dock",
    "EscapeManoeuvre",
    "Failure",
    "FlightContext",
    "HorizonSensor",
    "Hover",
    "Inspect",
    "InspectGoal",
    "Land",
    "LoopConfig",
    "MacroAction",
    "ManipulateGoal",
    "Manipulate",
    "Mode",
    "ModeError",
    "MoveCircular",
    "MoveTo",
    "PlanSupervisor",
    "PreemptionRecord",
    "Reference",
    "Scan",
    "Surface",
    "TakeOff",
    "TaskPlanner",
    "TrajectorySupervisor",
    "UnDock",
    "UserModule",
    "Wall",
    "WallInspectionGoal",
]
