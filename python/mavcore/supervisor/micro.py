"""Micro-actions: the commands the primitive supervisor (PR) sends to the low level
(3.5.2), each a py_trees behaviour that runs over many ticks and is halted (``terminate``
with INVALID) when the plan supervisor preempts it.

Geometric arguments may be callables of the context, evaluated when the micro-action
starts: a fine scan is shaped by the wall the coarse scan estimated.
"""

from __future__ import annotations

import abc
import time
from collections.abc import Callable
from typing import Union

import numpy as np
import py_trees
from numpy.typing import ArrayLike
from py_trees.common import Status

from mavcore.planning.monitor import Verdict
from mavcore.planning.pipeline import free_trajectory, route_through
from mavcore.planning.planners import PlanningError
from mavcore.planning.quintic import QuinticTrajectory
from mavcore.supervisor.context import Failure, FlightContext
from mavcore.supervisor.control import Mode, ModeError

Point = Union[ArrayLike, Callable[[FlightContext], ArrayLike]]


def _resolve(value, ctx: FlightContext):
    return value(ctx) if callable(value) else value


class MicroAction(py_trees.behaviour.Behaviour):
    """Logs start / end into ``ctx.events``; :meth:`fail` records the reason."""

    def __init__(self, name: str, ctx: FlightContext) -> None:
        super().__init__(name)
        self.ctx = ctx

    def initialise(self) -> None:
        self.ctx.log(self.name, "start")
        self.start()

    def start(self) -> None:  # micro-action specific set-up
        pass

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID and self.status == Status.RUNNING:
            self.ctx.log(self.name, "halted")
            self.halt()
        elif new_status in (Status.SUCCESS, Status.FAILURE):
            self.ctx.log(self.name, new_status.value.lower())

    def halt(self) -> None:  # preempted while running: leave the vehicle safe
        p, _ = self.ctx.ts.state(self.ctx.t)[:2]
        self.ctx.ts.hold(p)

    def fail(self, reason: str) -> Status:
        self.ctx.failure = Failure(self.name, reason, self.ctx.t)
        return Status.FAILURE

    def reference_state(self, delay: float = 0.0):
        return self.ctx.ts.state(self.ctx.t + delay)


class SetMode(MicroAction):
    """Ask the control manager for an operative mode (fails if the automaton refuses)."""

    def __init__(self, ctx: FlightContext, mode: Mode) -> None:
        super().__init__(f"SetMode({mode.value})", ctx)
        self.mode = mode

    def update(self) -> Status:
        try:
            self.ctx.cm.switch(self.mode, self.ctx.t)
        except ModeError as exc:
            return self.fail(f"mode: {exc}")
        return Status.SUCCESS


class PlanPath(MicroAction):
    """Path + trajectory from the current reference to ``goal`` (records T_p)."""

    def __init__(self, ctx: FlightContext, goal: Point, yaw: float | None = None) -> None:
        super().__init__("PlanPath", ctx)
        self.goal, self.yaw = goal, yaw

    def update(self) -> Status:
        p, v, a = self.reference_state()
        goal = np.asarray(_resolve(self.goal, self.ctx), float)
        try:
            plan = self.ctx.planner.plan(self.ctx.grid(), p, goal, v, a, self.ctx.t)
        except PlanningError as exc:
            self.ctx.log(self.name, f"no path: {exc}")
            return self.fail("no_path")
        self.ctx.planning_ms.append(plan.total_ms)
        self.ctx.plan = plan
        if self.yaw is not None:
            self.ctx.ts.target_yaw = self.yaw
        return Status.SUCCESS


class _Tracking(MicroAction):
    """Streams a trajectory and watches it with the path monitor; on REPLAN it replans
    from the state the vehicle will have ``replan_time`` later on the current trajectory
    and queues the new trajectory there (no stop); BRAKE / ESCAPE fail the micro-action
    so that the plan supervisor runs the brake or escape."""

    tolerance = 0.1
    monitored = True

    @abc.abstractmethod
    def trajectory(self) -> QuinticTrajectory:
        """The trajectory to stream (a plan's, or one through given waypoints)."""

    hold_yaw = False  # keep the camera on target_yaw instead of the direction of motion

    def start(self) -> None:
        self._traj = self.trajectory()
        self.ctx.ts.follow_motion = not self.hold_yaw
        self.ctx.ts.follow(self._traj, self.ctx.t)

    def update(self) -> Status:
        ctx = self.ctx
        traj = ctx.ts.pending or ctx.ts.trajectory or self._traj
        if self.monitored and ctx.ts.pending is None:
            pos, vel = ctx.state()
            report = ctx.monitor.check(traj, ctx.t, ctx.grid(), pos, vel)
            if report.verdict is Verdict.REPLAN:
                status = self._replan(traj)
                if status is not None:
                    return status
            elif report.verdict is Verdict.BRAKE:
                ctx.log(self.name, f"brake: obstacle {report.blocked_distance:.2f} m ahead")
                return self.fail("brake")
            elif report.verdict is Verdict.ESCAPE:
                ctx.log(self.name, f"escape: obstacle {report.blocked_distance:.2f} m ahead")
                return self.fail("escape")
        pos = ctx.position
        if ctx.t >= traj.end_time and np.linalg.norm(pos - traj.goal) < self.tolerance:
            return Status.SUCCESS
        return Status.RUNNING

    def _replan(self, traj: QuinticTrajectory) -> Status | None:
        ctx = self.ctx
        t_switch = ctx.t + ctx.monitor.config.replan_time
        p, v, a = traj.state(t_switch)
        try:
            if self.keep_waypoints:
                new_traj, ms = self._replan_through(traj, t_switch, p, v, a)
            else:
                plan = ctx.planner.plan(ctx.grid(), p, traj.goal, v, a, t_switch)
                new_traj, ms = plan.trajectory, plan.total_ms
                ctx.plan = plan
        except PlanningError as exc:
            ctx.log(self.name, f"replanning failed: {exc}")
            return self.fail("no_path")
        ctx.replanning_ms.append(ms)
        ctx.ts.follow(new_traj, ctx.t)
        ctx.log(self.name, f"replanned in {ms:.1f} ms")
        return None

    keep_waypoints = False  # a waypoint route (scan rows) keeps its remaining waypoints

    def _replan_through(self, traj, t_switch, p, v, a):
        """The waypoints still ahead that are free, with paths around what blocks the
        straight segments between them (:func:`route_through`)."""
        t0 = time.perf_counter()
        grid = self.ctx.grid()
        seg = int(
            np.clip(
                np.searchsorted(traj.knots, t_switch, side="right") - 1, 0, len(traj.waypoints) - 2
            )
        )
        # the rest of the route, made free on this map: it was made on an older one
        pts = route_through(p, traj.waypoints[seg + 1 :], grid, self.ctx.planner.planner)
        if len(pts) < 2:
            raise PlanningError("no free waypoint left on the route")
        cfg = self.ctx.planner.config.model_copy(update={"v_max": traj.v_max, "v_min": 0.0})
        new = free_trajectory(pts, grid, cfg, v, a, t_switch)
        return new, 1e3 * (time.perf_counter() - t0)


class FollowPlan(_Tracking):
    """Fly the trajectory of the last :class:`PlanPath`."""

    def __init__(self, ctx: FlightContext) -> None:
        super().__init__("FollowPlan", ctx)

    def trajectory(self) -> QuinticTrajectory:
        assert self.ctx.plan is not None, "FollowPlan needs a PlanPath before it"
        return self.ctx.plan.trajectory


class FollowWaypoints(_Tracking):
    """Fly a quintic through given waypoints (circle, serpentine, straight moves) from
    the current reference state, at ``speed``; checked against the grid like a plan."""

    def __init__(
        self,
        ctx: FlightContext,
        name: str,
        waypoints: Point,
        speed: float,
        monitored: bool = True,
        yaw: float | None = None,
        free_check: bool = True,
        from_vehicle: bool = False,
        hold_yaw: bool = False,
    ) -> None:
        super().__init__(name, ctx)
        self.hold_yaw = hold_yaw
        self.keep_waypoints = True
        self.waypoints, self.speed, self.monitored = waypoints, speed, monitored
        self.yaw, self.free_check, self.from_vehicle = yaw, free_check, from_vehicle

    def trajectory(self) -> QuinticTrajectory:
        p, v, a = self.reference_state()
        if self.from_vehicle:  # leaving a contact: the reference was on the surface
            p, v, a = self.ctx.position, np.zeros(3), np.zeros(3)
        pts = np.asarray(_resolve(self.waypoints, self.ctx), float).reshape(-1, 3)
        pts = np.vstack([p, pts])
        if self.yaw is not None:
            self.ctx.ts.target_yaw = self.yaw
        cfg = self.ctx.planner.config.model_copy(update={"v_max": self.speed, "v_min": 0.0})
        if self.free_check:
            grid = self.ctx.grid()
            try:
                # free on this map (the waypoints may have been made on an older one)
                # and still ending at the last waypoint
                route = route_through(p, pts[1:], grid)
                if np.array_equal(route[-1], pts[-1]):
                    return free_trajectory(route, grid, cfg, v, a, self.ctx.t)
            except PlanningError:
                pass
            # followed unchecked: the monitor still watches it
        return QuinticTrajectory.through(pts, self.speed, 0.0, v, a, self.ctx.t)

    def start(self) -> None:
        try:
            super().start()
            self._bad = None
        except ValueError as exc:  # degenerate geometry (already there)
            self._bad = str(exc)

    def update(self) -> Status:
        if self._bad is not None:
            return Status.SUCCESS if "span" in self._bad else self.fail(self._bad)
        return super().update()


class Hold(MicroAction):
    """Hold the current reference position for ``duration`` seconds."""

    def __init__(self, ctx: FlightContext, duration: float, name: str = "Hold") -> None:
        super().__init__(f"{name}({duration:g}s)", ctx)
        self.duration = duration

    def start(self) -> None:
        self._t0 = self.ctx.t
        self.ctx.ts.hold(self.reference_state()[0])

    def update(self) -> Status:
        return Status.SUCCESS if self.ctx.t - self._t0 >= self.duration else Status.RUNNING


class FaceYaw(MicroAction):
    """Turn the camera to ``yaw`` (rad) in place."""

    def __init__(self, ctx: FlightContext, yaw: float) -> None:
        super().__init__(f"FaceYaw({np.degrees(yaw):.0f})", ctx)
        self.yaw = yaw

    def start(self) -> None:
        self.ctx.ts.target_yaw = self.yaw

    def update(self) -> Status:
        err = abs((self.ctx.ts.yaw - self.yaw + np.pi) % (2 * np.pi) - np.pi)
        return Status.SUCCESS if err < np.radians(2) else Status.RUNNING


class Observe(Hold):
    """Keep the view on the object for ``duration`` (the inspection proper); records the
    observation pose in ``ctx.notes['observations']``."""

    def __init__(self, ctx: FlightContext, target: str, duration: float) -> None:
        super().__init__(ctx, duration, name=f"Observe[{target}]")
        self.target = target

    def update(self) -> Status:
        status = super().update()
        if status == Status.SUCCESS:
            self.ctx.notes.setdefault("observations", []).append(
                (self.target, self.ctx.position.copy(), self.ctx.ts.yaw)
            )
        return status


class BrakeStop(MicroAction):
    """Hard brake: decelerate along the current velocity until at rest."""

    def __init__(self, ctx: FlightContext, deceleration: float) -> None:
        super().__init__("BrakeStop", ctx)
        self.deceleration = deceleration

    def start(self) -> None:
        p, v, _ = self.reference_state()
        self.ctx.ts.brake(p, v, self.ctx.t, self.deceleration)
        self.ctx.brakes += 1

    def update(self) -> Status:
        if self.ctx.ts.braking_done and np.linalg.norm(self.ctx.velocity) < 0.05:
            self.ctx.ts.hold(self.reference_state()[0])
            return Status.SUCCESS
        return Status.RUNNING


class MakeContact(MicroAction):
    """Push against a surface along ``normal`` with ``force`` until the measured contact
    force stays above 80 % of it for ``dwell`` seconds (stable contact); fails after
    ``timeout``."""

    def __init__(self, ctx, point, normal, force, dwell=1.0, timeout=20.0) -> None:
        super().__init__("MakeContact", ctx)
        self.point, self.normal, self.force = point, normal, force
        self.dwell, self.timeout = dwell, timeout

    def start(self) -> None:
        self._t0 = self.ctx.t
        self._since: float | None = None
        self.ctx.ts.push(np.asarray(_resolve(self.point, self.ctx), float), self.normal, self.force)

    def update(self) -> Status:
        if self.ctx.contact_force() >= 0.8 * self.force:
            since = self.ctx.t if self._since is None else self._since
            self._since = since
            if self.ctx.t - since >= self.dwell:
                return Status.SUCCESS
        else:
            self._since = None
        if self.ctx.t - self._t0 > self.timeout:
            return self.fail("no_contact")
        return Status.RUNNING

    def halt(self) -> None:
        pass  # stays pushing: detaching is UnDock's job


class ToolPath(MicroAction):
    """Run the manipulator's strokes (a list of (n, 2) polylines in the wall plane, m) at
    ``tool_speed`` while docked; fails if the contact force drops below ``min_force``."""

    def __init__(self, ctx, strokes, tool_speed=0.05, min_force=0.5) -> None:
        super().__init__("ToolPath", ctx)
        self.strokes, self.tool_speed, self.min_force = strokes, tool_speed, min_force

    def start(self) -> None:
        lengths = [
            np.linalg.norm(np.diff(np.asarray(s, float), axis=0), axis=1).sum()
            for s in self.strokes
        ]
        self._t0, self._duration = self.ctx.t, float(sum(lengths)) / self.tool_speed
        self._drawn = 0.0

    def update(self) -> Status:
        if self.ctx.contact_force() < self.min_force:
            return self.fail("lost_contact")
        self._drawn = min((self.ctx.t - self._t0) / self._duration, 1.0)
        if self._drawn >= 1.0:
            self.ctx.notes["tool_done"] = self.ctx.notes.get("tool_done", 0) + 1
            return Status.SUCCESS
        return Status.RUNNING

    def halt(self) -> None:
        pass


class Escape(MicroAction):
    """Back off to the nearest free cell of the grown grid (the vehicle is inside one or
    cannot stop before the obstacle)."""

    def __init__(self, ctx: FlightContext, speed: float) -> None:
        super().__init__("EscapeToFree", ctx)
        self.speed = speed

    def start(self) -> None:
        self.ctx.escapes += 1
        p = self.ctx.position
        target = self.ctx.grid().nearest_free(p)
        self._target = p if target is None else target
        if np.linalg.norm(self._target - p) > 1e-6:
            traj = QuinticTrajectory.through(
                np.stack([p, self._target]), self.speed, 0.0, t0=self.ctx.t
            )
            self.ctx.ts.follow(traj, self.ctx.t)
        else:
            self.ctx.ts.hold(p)

    def update(self) -> Status:
        if np.linalg.norm(self.ctx.position - self._target) < 0.05:
            self.ctx.ts.hold(self._target)
            return Status.SUCCESS
        return Status.RUNNING
