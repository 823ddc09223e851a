"""Plan supervisor (PS of Fig 3.14): executes the task planner's macro-actions as a
py_trees tree, preempts them when the user gives a new task, and recovers from failed
micro-actions.

Why py_trees (a behaviour-tree library) rather than a hand-written automaton for this
layer: what the PS needs is sequencing with memory, ticking, and above all clean
preemption: ``stop(INVALID)`` on the root halts every running descendant (each gets its
``terminate``), which is exactly "a new user task interrupts the running macro-action"
(3.5.2). py_trees gives that, tested and maintained, with a tree we can print. The
operative modes below it are a hybrid automaton (:mod:`mavcore.supervisor.control`),
as the thesis models the low-level controllers: there the guarded mode switches matter,
not the sequencing.

Recovery (3.5.2): a micro-action that fails with ``no_path`` or ``path_blocked`` makes
the PS call the path planner again (the failed macro-action is rebuilt, its PlanPath
runs on the current map); ``brake`` / ``escape`` (the path monitor) insert a Brake /
Escape macro-action before retrying; any other failure, or too many retries, makes it
ask the task planner for a new plan of the same task; after that it gives up.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import py_trees
from py_trees.common import Status

from mavcore.supervisor.context import FlightContext
from mavcore.supervisor.control import Mode
from mavcore.supervisor.macro import Brake, EscapeManoeuvre, MacroAction
from mavcore.supervisor.tasks import Task, TaskPlanner, UserModule


@dataclass
class PreemptionRecord:
    t: float
    halted: list[str]  # micro-actions running when the new task arrived
    latency_ms: float  # wall-clock from the request to the new plan's first tick


class PlanSupervisor:
    def __init__(
        self,
        ctx: FlightContext,
        task_planner: TaskPlanner | None = None,
        user: UserModule | None = None,
        max_path_retries: int = 5,
        max_task_replans: int = 1,
    ) -> None:
        self.ctx = ctx
        self.tp = task_planner or TaskPlanner()
        self.user = user or UserModule()
        self.max_path_retries = max_path_retries
        self.max_task_replans = max_task_replans
        self.task: Task | None = None
        self.root: py_trees.composites.Sequence | None = None
        self.macros: list[MacroAction] = []
        self.status = Status.INVALID
        self.preemptions: list[PreemptionRecord] = []
        self.path_retries = 0
        self.task_replans = 0
        self._teleop = False
        self.done: list[Task] = []
        self.failed: list[Task] = []

    # ------------------------------------------------------------------ execution
    def _start(self, macros: list[MacroAction]) -> None:
        self.macros = list(macros)
        children = [m.build(self.ctx) for m in self.macros]
        self.root = py_trees.composites.Sequence("plan", memory=True, children=children)
        self.status = Status.RUNNING

    def running_actions(self) -> list[str]:
        if self.root is None:
            return []
        return [
            b.name for b in self.root.iterate() if b.status == Status.RUNNING and not b.children
        ]

    def preempt(self, task: Task) -> PreemptionRecord:
        """Halt everything running and start the plan of ``task``."""
        t0 = time.perf_counter()
        halted = self.running_actions()
        if self.root is not None and self.root.status == Status.RUNNING:
            self.root.stop(Status.INVALID)
        self._begin(task)
        self.tick()  # the new plan's first micro-action starts now
        rec = PreemptionRecord(self.ctx.t, halted, 1e3 * (time.perf_counter() - t0))
        self.preemptions.append(rec)
        return rec

    def _begin(self, task: Task) -> None:
        self.task = task
        self.path_retries = self.task_replans = 0
        self.ctx.failure = None
        self._start(self.tp.expand(task, self.ctx))

    def submit(self, task: Task) -> None:
        """A user task: preempts the running plan if there is one."""
        if self.status == Status.RUNNING:
            self.preempt(task)
        else:
            self._begin(task)

    @property
    def idle(self) -> bool:
        return self.status != Status.RUNNING

    def tick(self) -> Status:
        if self._handle_teleop():
            return self.status
        if self.root is None or self.status != Status.RUNNING:
            task = self.user.next_task()
            if task is None:
                return self.status
            self._begin(task)
        assert self.root is not None
        self.root.tick_once()
        if self.root.status == Status.SUCCESS:
            self.status = Status.SUCCESS
            assert self.task is not None
            self.done.append(self.task)
        elif self.root.status == Status.FAILURE:
            self._recover()
        return self.status

    def _failed_index(self) -> int:
        assert self.root is not None
        for i, child in enumerate(self.root.children):
            if child.status == Status.FAILURE:
                return i
        return 0

    def _recover(self) -> None:
        failure = self.ctx.failure
        reason = failure.reason if failure else "unknown"
        i = self._failed_index()
        remaining = self.macros[i:]
        self.ctx.log("PlanSupervisor", f"recover from {reason} in {remaining[0].name}")
        if reason in ("no_path", "path_blocked", "brake", "escape") and (
            self.path_retries < self.max_path_retries
        ):
            self.path_retries += 1
            prefix: list[MacroAction] = []
            if reason == "brake":
                prefix = [Brake(self.ctx.monitor.config.brake_deceleration)]
            elif reason == "escape":
                prefix = [EscapeManoeuvre(self.ctx.monitor.config.brake_deceleration)]
            self.ctx.failure = None
            self._start(prefix + remaining)
            return
        if self.task is not None and self.task_replans < self.max_task_replans:
            self.task_replans += 1
            self.path_retries = 0
            self.ctx.failure = None
            self._start(self.tp.expand(self.task, self.ctx))
            return
        self.status = Status.FAILURE
        assert self.task is not None
        self.failed.append(self.task)

    # ------------------------------------------------------------------ teleoperation
    def _handle_teleop(self) -> bool:
        """Sliding autonomy (3.5.2): the operator can always take over; when autonomy is
        restored the vehicle hovers and the current task is replanned."""
        ctx = self.ctx
        if self.user.teleoperated and not self._teleop:
            if self.root is not None and self.root.status == Status.RUNNING:
                self.root.stop(Status.INVALID)
            ctx.cm.switch(Mode.TELEOP, ctx.t)
            ctx.ts.teleoperate(ctx.ts.state(ctx.t)[0])
            self._teleop = True
        if self._teleop:
            if self.user.teleoperated:
                ctx.ts.set_teleop_velocity(self.user.teleop_velocity)
                return True
            ctx.cm.switch(Mode.HOVER, ctx.t)
            ctx.ts.hold(ctx.ts.state(ctx.t)[0])
            self._teleop = False
            if self.task is not None and self.status == Status.RUNNING:
                self._start(self.tp.expand(self.task, ctx))
        return False
