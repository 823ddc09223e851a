"""Control manager (CM of Fig 3.14) and the low-level controllers it switches between.

The thesis models the low-level controllers as hybrid automata (3.5.2, its [90]): each
operative mode has its own control law and the switches between modes are guarded. The
control manager is that automaton: :data:`TRANSITIONS` lists the allowed mode switches
(a request outside it is refused, so a macro-action cannot, e.g., start manipulating
before the vehicle is docked), and :meth:`ControlManager.command` runs the controller of
the current mode. Teleoperation can be entered from every mode (the operator always
wins, 3.5.2) and is left only to hover, after which the plan supervisor replans.

Controllers act on the point-mass vehicle of (1.1) behind the actuator lag (2.22): the
command is a force ``u = m (a_ref + kp (p_ref - p) + kd (v_ref - v))``, gains per mode.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


class Mode(str, Enum):
    GROUNDED = "grounded"
    TAKEOFF = "takeoff"
    HOVER = "hover"
    FREE_FLIGHT = "free_flight"
    SCAN = "scan"
    BRAKE = "brake"
    APPROACH = "approach"
    DOCKING = "docking"
    CONTACT = "contact"
    MANIPULATION = "manipulation"
    UNDOCKING = "undocking"
    LANDING = "landing"
    TELEOP = "teleop"


_FLYING = {Mode.HOVER, Mode.FREE_FLIGHT, Mode.SCAN, Mode.APPROACH}
TRANSITIONS: dict[Mode, set[Mode]] = {
    Mode.GROUNDED: {Mode.TAKEOFF},
    Mode.TAKEOFF: {Mode.HOVER, Mode.BRAKE},
    Mode.HOVER: _FLYING | {Mode.LANDING, Mode.BRAKE},
    Mode.FREE_FLIGHT: _FLYING | {Mode.LANDING, Mode.BRAKE},
    Mode.SCAN: _FLYING | {Mode.BRAKE},
    Mode.BRAKE: {Mode.HOVER},
    Mode.APPROACH: {Mode.DOCKING, Mode.HOVER, Mode.BRAKE},
    Mode.DOCKING: {Mode.CONTACT, Mode.UNDOCKING},
    Mode.CONTACT: {Mode.MANIPULATION, Mode.UNDOCKING},
    Mode.MANIPULATION: {Mode.CONTACT},
    Mode.UNDOCKING: {Mode.HOVER},
    Mode.LANDING: {Mode.GROUNDED, Mode.HOVER},
    Mode.TELEOP: {Mode.HOVER},
}


@dataclass(frozen=True)
class Reference:
    """What the trajectory supervisor streams: position, velocity, acceleration, yaw;
    ``contact_force`` (N, along ``contact_normal``, towards the surface) for the contact
    modes."""

    position: FloatArray
    velocity: FloatArray = field(default_factory=lambda: np.zeros(3))
    acceleration: FloatArray = field(default_factory=lambda: np.zeros(3))
    yaw: float = 0.0
    contact_force: float = 0.0
    contact_normal: FloatArray = field(default_factory=lambda: np.zeros(3))


@dataclass(frozen=True)
class Controller:
    """PD with acceleration feed-forward; in contact it pushes with the requested force
    along the normal and regulates only the tangential position."""

    name: str
    kp: float
    kd: float
    feedforward: bool = True
    force_control: bool = False
    kd_normal: float = 6.0  # damping along the contact normal (force control only)

    def command(
        self, mass: float, position: FloatArray, velocity: FloatArray, ref: Reference
    ) -> FloatArray:
        acc = self.kp * (ref.position - position) + self.kd * (ref.velocity - velocity)
        if self.feedforward:
            acc = acc + ref.acceleration
        u = mass * acc
        if self.force_control:
            n = ref.contact_normal / max(float(np.linalg.norm(ref.contact_normal)), 1e-12)
            u = u - (u @ n) * n + ref.contact_force * n - mass * self.kd_normal * (velocity @ n) * n
        return u


# Gains for the lagged point mass (2.22) (lag poles at 8.3 and 30.5 rad/s): closed-loop
# bandwidths kept below the slower lag pole.
CONTROLLERS: dict[Mode, Controller] = {
    Mode.GROUNDED: Controller("motors off", 0.0, 0.0, feedforward=False),
    Mode.TAKEOFF: Controller("vertical tracking", 4.0, 3.6),
    Mode.HOVER: Controller("pose regulation", 6.0, 4.4),
    Mode.FREE_FLIGHT: Controller("trajectory tracking", 4.0, 3.6),
    Mode.SCAN: Controller("trajectory tracking (scan)", 6.0, 4.4),
    Mode.BRAKE: Controller("velocity damping", 0.0, 3.0),
    Mode.APPROACH: Controller("slow approach", 3.0, 3.2),
    Mode.DOCKING: Controller("contact force", 3.0, 3.2, force_control=True),
    Mode.CONTACT: Controller("contact force", 3.0, 3.2, force_control=True),
    Mode.MANIPULATION: Controller("contact force + tool", 3.0, 3.2, force_control=True),
    Mode.UNDOCKING: Controller("slow retreat", 3.0, 3.2),
    Mode.LANDING: Controller("vertical tracking", 4.0, 3.6),
    Mode.TELEOP: Controller("velocity teleoperation", 0.0, 3.0),
}


class ModeError(RuntimeError):
    """A mode switch the automaton does not allow."""


class ControlManager:
    """The operative-mode automaton; ``history`` keeps (time, from, to)."""

    def __init__(self, mode: Mode = Mode.GROUNDED) -> None:
        self.mode = mode
        self.history: list[tuple[float, Mode, Mode]] = []

    def can_switch(self, target: Mode) -> bool:
        return target == self.mode or target == Mode.TELEOP or target in TRANSITIONS[self.mode]

    def switch(self, target: Mode, t: float = 0.0) -> None:
        if target == self.mode:
            return
        if not self.can_switch(target):
            raise ModeError(f"no switch from {self.mode.value} to {target.value}")
        self.history.append((t, self.mode, target))
        self.mode = target

    @property
    def controller(self) -> Controller:
        return CONTROLLERS[self.mode]

    def command(
        self, mass: float, position: FloatArray, velocity: FloatArray, ref: Reference
    ) -> FloatArray:
        return self.controller.command(mass, position, velocity, ref)
