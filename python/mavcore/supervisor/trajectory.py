"""Trajectory supervisor (TS of Fig 3.14): streams the control references of the current
micro-action at the control rate.

Sources: a quintic trajectory, a pose to hold, a hard brake, a contact push, or the
operator's velocity (teleoperation: the TS then follows the trajectory the operator
flies, 3.5.2). A new trajectory may be queued to start at a later time ``t0``: until then
the current source keeps streaming, so a replanned trajectory, fitted from the current
trajectory's state at ``t0``, takes over without a jump and without stopping.

Yaw: in flight the camera looks where the vehicle goes (the direction of the reference
velocity) so that obstacles on the path come into view; near the goal, and while
holding, it turns to the requested yaw; the yaw rate is limited.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore.planning.quintic import QuinticTrajectory
from mavcore.supervisor.control import Reference

FloatArray = NDArray[np.float64]


def wrap(angle: float) -> float:
    return float((angle + np.pi) % (2 * np.pi) - np.pi)


@dataclass
class _Hold:
    position: FloatArray


@dataclass
class _Brake:
    position: FloatArray
    velocity: FloatArray
    t0: float
    deceleration: float

    def state(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        speed = float(np.linalg.norm(self.velocity))
        if speed < 1e-9:
            return self.position, np.zeros(3), np.zeros(3)
        d = self.velocity / speed
        t_stop = speed / self.deceleration
        tau = min(max(t - self.t0, 0.0), t_stop)
        p = self.position + d * (speed * tau - 0.5 * self.deceleration * tau**2)
        if tau >= t_stop:
            return p, np.zeros(3), np.zeros(3)
        return p, d * (speed - self.deceleration * tau), -d * self.deceleration


@dataclass
class _Contact:
    position: FloatArray
    normal: FloatArray
    force: float


@dataclass
class _Teleop:
    position: FloatArray
    velocity: FloatArray


class TrajectorySupervisor:
    def __init__(self, position: ArrayLike, yaw: float = 0.0, yaw_rate: float = np.radians(45)):
        self._source: object = _Hold(np.asarray(position, float).copy())
        self._pending: QuinticTrajectory | None = None
        self.target_yaw = float(yaw)
        self.yaw = float(yaw)
        self.yaw_rate = float(yaw_rate)
        self._last_t: float | None = None
        self.look_ahead_turn = 0.5  # m before the goal where the yaw turns to target_yaw
        self.follow_motion = True  # False: keep target_yaw while moving (scans)

    # ------------------------------------------------------------------ sources
    @property
    def trajectory(self) -> QuinticTrajectory | None:
        """The trajectory being streamed (the queued one once it has started)."""
        if isinstance(self._source, QuinticTrajectory):
            return self._source
        return None

    @property
    def pending(self) -> QuinticTrajectory | None:
        return self._pending

    def follow(self, trajectory: QuinticTrajectory, now: float | None = None) -> None:
        """Stream ``trajectory`` from its start time (at once if it is not later than
        ``now``)."""
        if now is None or trajectory.t0 <= now + 1e-12:
            self._source, self._pending = trajectory, None
        else:
            self._pending = trajectory

    def hold(self, position: ArrayLike) -> None:
        self._source, self._pending = _Hold(np.asarray(position, float).copy()), None

    def brake(self, position: ArrayLike, velocity: ArrayLike, t: float, deceleration: float):
        self._source = _Brake(
            np.asarray(position, float).copy(), np.asarray(velocity, float).copy(), t, deceleration
        )
        self._pending = None

    def push(self, position: ArrayLike, normal: ArrayLike, force: float) -> None:
        n = np.asarray(normal, float)
        self._source = _Contact(np.asarray(position, float).copy(), n / np.linalg.norm(n), force)
        self._pending = None

    def teleoperate(self, position: ArrayLike) -> None:
        self._source = _Teleop(np.asarray(position, float).copy(), np.zeros(3))
        self._pending = None

    def set_teleop_velocity(self, velocity: ArrayLike) -> None:
        if isinstance(self._source, _Teleop):
            self._source.velocity = np.asarray(velocity, float).copy()

    @property
    def braking_done(self) -> bool:
        return isinstance(self._source, _Brake) and not np.any(self._source.state(float("inf"))[1])

    def state(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Reference (p, v, a) at ``t`` without advancing the yaw."""
        src = (
            self._pending if (self._pending is not None and t >= self._pending.t0) else self._source
        )
        if isinstance(src, QuinticTrajectory):
            return src.state(t)
        if isinstance(src, _Brake):
            return src.state(t)
        if isinstance(src, _Teleop):
            return src.position.copy(), src.velocity.copy(), np.zeros(3)
        return src.position.copy(), np.zeros(3), np.zeros(3)  # type: ignore[attr-defined]

    # ------------------------------------------------------------------ streaming
    def reference(self, t: float) -> Reference:
        """The reference at ``t`` (called once per control period, times increasing)."""
        dt = 0.0 if self._last_t is None else max(t - self._last_t, 0.0)
        self._last_t = t
        if self._pending is not None and t >= self._pending.t0:
            self._source, self._pending = self._pending, None
        src = self._source
        if isinstance(src, _Teleop):
            src.position = src.position + src.velocity * dt
        p, v, a = self.state(t)
        desired = self.target_yaw
        if isinstance(src, QuinticTrajectory):
            to_goal = np.linalg.norm(src.goal - p)
            moving = np.linalg.norm(v[:2]) > 0.05
            if self.follow_motion and moving and to_goal > self.look_ahead_turn:
                desired = float(np.arctan2(v[1], v[0]))
        step = wrap(desired - self.yaw)
        self.yaw = wrap(self.yaw + float(np.clip(step, -self.yaw_rate * dt, self.yaw_rate * dt)))
        if isinstance(src, _Contact):
            return Reference(p, v, a, self.yaw, src.force, src.normal)
        return Reference(p, v, a, self.yaw)
