"""The macro-actions of thesis Table 3.4 and their decomposition into micro-actions (the
primitive supervisor's job, PR of Fig 3.14).

A macro-action is a small dataclass of its parameters; :meth:`MacroAction.micro` lists
its micro-actions and :meth:`MacroAction.build` wraps them into a py_trees sequence (with
memory: a finished micro-action is not re-run) that the plan supervisor ticks. Positions
are world points (m), yaws in radians (our world frame: z up, yaw about z from +x).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Union

import numpy as np
import py_trees
from numpy.typing import ArrayLike

from mavcore.supervisor.context import FlightContext
from mavcore.supervisor.control import Mode
from mavcore.supervisor.micro import (
    BrakeStop,
    Escape,
    FaceYaw,
    FollowPlan,
    FollowWaypoints,
    Hold,
    MakeContact,
    MicroAction,
    Observe,
    PlanPath,
    SetMode,
    ToolPath,
)

Vec = tuple[float, float, float]


def _v(p: ArrayLike) -> np.ndarray:
    return np.asarray(p, float).reshape(3)


class MacroAction(ABC):
    """Base: ``micro(ctx)`` is the micro-action sequence."""

    @abstractmethod
    def micro(self, ctx: FlightContext) -> list[MicroAction]:
        """The micro-actions that carry this macro-action out."""

    @property
    def name(self) -> str:
        return type(self).__name__

    def build(self, ctx: FlightContext) -> py_trees.composites.Sequence:
        seq = py_trees.composites.Sequence(self.name, memory=True, children=self.micro(ctx))
        seq.macro = self  # type: ignore[attr-defined]
        return seq


@dataclass
class TakeOff(MacroAction):
    """Take off from the current pose and hover at ``pos``."""

    pos: Vec
    speed: float = 0.3

    def micro(self, ctx):
        p = _v(self.pos)
        here = ctx.position
        return [
            SetMode(ctx, Mode.TAKEOFF),
            FollowWaypoints(ctx, "Climb", [here[0], here[1], p[2]], self.speed, False, None, False),
            SetMode(ctx, Mode.HOVER),
            FollowWaypoints(ctx, "StraightTo", p, self.speed, free_check=False),
            Hold(ctx, 1.0),
        ]


@dataclass
class Land(MacroAction):
    """Fly above ``pos`` (a point on the ground) and land there."""

    pos: Vec
    approach_height: float = 0.5
    speed: float = 0.2

    def micro(self, ctx):
        p = _v(self.pos)
        above = p + [0.0, 0.0, self.approach_height]
        return [
            SetMode(ctx, Mode.FREE_FLIGHT),
            PlanPath(ctx, above),
            FollowPlan(ctx),
            SetMode(ctx, Mode.HOVER),
            SetMode(ctx, Mode.LANDING),
            FollowWaypoints(ctx, "Descend", p, self.speed, False, None, False),
            SetMode(ctx, Mode.GROUNDED),
        ]


@dataclass
class Hover(MacroAction):
    """Keep the pose ``pos`` for ``duration`` seconds."""

    pos: Vec
    duration: float = 2.0

    def micro(self, ctx):
        return [
            SetMode(ctx, Mode.HOVER),
            FollowWaypoints(ctx, "StraightTo", _v(self.pos), 0.2),
            Hold(ctx, self.duration),
        ]


@dataclass
class MoveTo(MacroAction):
    """Move from the current pose to ``pos`` (planned on the cube map, monitored)."""

    pos: Vec
    yaw: float | None = None

    def micro(self, ctx):
        return [
            SetMode(ctx, Mode.FREE_FLIGHT),
            PlanPath(ctx, _v(self.pos), self.yaw),
            FollowPlan(ctx),
            SetMode(ctx, Mode.HOVER),
        ]


@dataclass
class MoveCircular(MacroAction):
    """Circle ``turns`` times around ``centre`` (the vertical axis through it) at
    ``radius``, at the centre's height."""

    centre: Vec
    radius: float
    turns: float = 1.0
    speed: float = 0.3

    def entry(self, ctx: FlightContext) -> np.ndarray:
        c = _v(self.centre)
        d = ctx.position[:2] - c[:2]
        n = np.linalg.norm(d)
        d = np.array([1.0, 0.0]) if n < 1e-6 else d / n
        return np.array([c[0] + self.radius * d[0], c[1] + self.radius * d[1], c[2]])

    def circle(self, ctx: FlightContext) -> np.ndarray:
        c = _v(self.centre)
        e = ctx.position  # the circle starts where FollowPlan brought the vehicle
        a0 = np.arctan2(e[1] - c[1], e[0] - c[0])
        angles = a0 + np.linspace(0, 2 * np.pi * self.turns, int(16 * self.turns) + 1)[1:]
        return np.column_stack(
            [
                c[0] + self.radius * np.cos(angles),
                c[1] + self.radius * np.sin(angles),
                np.full(len(angles), c[2]),
            ]
        )

    def micro(self, ctx):
        return [
            SetMode(ctx, Mode.FREE_FLIGHT),
            PlanPath(ctx, self.entry),
            FollowPlan(ctx),
            FollowWaypoints(ctx, "Circle", self.circle, self.speed),
            SetMode(ctx, Mode.HOVER),
        ]


@dataclass
class Surface:
    """A planar rectangle to scan: ``centre``, in-plane unit axes ``u`` (horizontal) and
    ``v`` (vertical), ``size`` (w, h) and the unit ``normal`` pointing out of the surface
    towards the vehicle."""

    centre: Vec
    u: Vec
    v: Vec
    size: tuple[float, float]
    normal: Vec

    def serpentine(self, standoff: float, step: float) -> np.ndarray:
        """Rows along u every ``step`` along v (top to bottom), alternating direction,
        ``standoff`` in front of the surface, with a waypoint at least every ``step``
        along a row: the quintic through them is straight between collinear waypoints,
        and only the piece next to a corner bends. (With the row ends alone, the corner
        velocities, along the bisector and so tilted towards the next row, made a 2.5 m
        row sag 0.3 m over its length: down to the floor under the inspection wall.)"""
        c, u, v, n = (_v(x) for x in (self.centre, self.u, self.v, self.normal))
        w, h = self.size
        rows = max(int(np.floor(h / step + 1e-9)) + 1, 1)
        vs = np.linspace(h / 2, -h / 2, rows) if rows > 1 else np.array([0.0])
        along = np.linspace(-w / 2, w / 2, max(int(np.ceil(w / step - 1e-9)), 1) + 1)
        pts = []
        for i, s in enumerate(vs):
            ends = along if i % 2 == 0 else along[::-1]
            pts += [c + n * standoff + u * e + v * s for e in ends]
        return np.array(pts)

    @property
    def facing_yaw(self) -> float:
        n = _v(self.normal)
        return float(np.arctan2(-n[1], -n[0]))


SurfaceSpec = Union[Surface, Callable[[FlightContext], Surface]]


@dataclass
class Scan(MacroAction):
    """Scan the surface ``srf`` with a serpentine at ``standoff`` with rows ``step``
    apart (``srf`` may be computed from the map when the scan starts)."""

    srf: SurfaceSpec
    standoff: float = 1.0
    step: float = 0.25
    speed: float = 0.2
    _cache: dict = field(default_factory=dict, repr=False)

    def path(self, ctx: FlightContext) -> np.ndarray:
        if "path" not in self._cache:
            srf = self.srf(ctx) if callable(self.srf) else self.srf
            self._cache["surface"] = srf
            self._cache["path"] = srf.serpentine(self.standoff, self.step)
        return self._cache["path"]

    def route(self, ctx: FlightContext) -> np.ndarray:
        """The serpentine with detours: waypoints inside a grown obstacle (something on
        the surface) are dropped and a blocked row is replaced by a planned path around
        the obstacle; the rest keeps the constant distance. Made on the map when the scan
        starts; the Serpentine passes it through route_through again when it is flown."""
        if "route" not in self._cache:
            from mavcore.planning.pipeline import route_through

            pts = self.path(ctx)
            pts = pts[ctx.grid().is_free(pts)]
            self._cache["route"] = route_through(pts[0], pts[1:], ctx.grid()) if len(pts) else pts
        return self._cache["route"]

    def micro(self, ctx):
        self._cache.clear()
        yaw = lambda c: self._cache["surface"].facing_yaw  # noqa: E731
        return [
            SetMode(ctx, Mode.FREE_FLIGHT),
            PlanPath(ctx, lambda c: self.route(c)[0]),
            FollowPlan(ctx),
            _FaceLazy(ctx, yaw),
            SetMode(ctx, Mode.SCAN),
            FollowWaypoints(
                ctx, "Serpentine", lambda c: self.route(c)[1:], self.speed, hold_yaw=True
            ),
            SetMode(ctx, Mode.HOVER),
        ]


class _FaceLazy(FaceYaw):
    def __init__(self, ctx, yaw_fn):
        super().__init__(ctx, 0.0)
        self.name = "FaceSurface"
        self._fn = yaw_fn

    def start(self) -> None:
        self.yaw = float(self._fn(self.ctx))
        super().start()


@dataclass
class Inspect(MacroAction):
    """Observe the object ``obj`` from position ``pos`` facing ``yaw``."""

    obj: str
    pos: Vec
    yaw: float
    dwell: float = 2.0

    def micro(self, ctx):
        return [
            SetMode(ctx, Mode.HOVER),
            FollowWaypoints(ctx, "StraightTo", _v(self.pos), 0.1),
            FaceYaw(ctx, self.yaw),
            Observe(ctx, self.obj, self.dwell),
        ]


@dataclass
class Brake(MacroAction):
    """Hard brake from the current motion, then hover."""

    deceleration: float = 1.0

    def micro(self, ctx):
        return [
            SetMode(ctx, Mode.BRAKE),
            BrakeStop(ctx, self.deceleration),
            SetMode(ctx, Mode.HOVER),
        ]


@dataclass
class EscapeManoeuvre(MacroAction):
    """Not in Table 3.4: the path monitor's escape (3.6.2): brake, then back off to the
    nearest free cell."""

    deceleration: float = 1.0
    speed: float = 0.2

    @property
    def name(self) -> str:
        return "Escape"

    def micro(self, ctx):
        return [
            SetMode(ctx, Mode.BRAKE),
            BrakeStop(ctx, self.deceleration),
            SetMode(ctx, Mode.HOVER),
            Escape(ctx, self.speed),
        ]


@dataclass
class Approach(MacroAction):
    """Approach the target point ``p`` on a surface (``normal`` into the surface) up to
    ``standoff`` in front of it, slowly, with the approach controller."""

    p: Vec
    normal: Vec
    standoff: float = 0.4
    speed: float = 0.1

    def micro(self, ctx):
        n = _v(self.normal) / np.linalg.norm(self.normal)
        front = _v(self.p) - n * self.standoff
        return [
            SetMode(ctx, Mode.APPROACH),
            FollowWaypoints(
                ctx, "ApproachWall", front, self.speed, False, None, False, hold_yaw=True
            ),
            Hold(ctx, 1.0),
        ]


@dataclass
class Dock(MacroAction):
    """Dock to ``p`` on the surface: push along ``normal`` until the contact is stable."""

    p: Vec
    normal: Vec
    force: float = 1.0

    def micro(self, ctx):
        return [
            SetMode(ctx, Mode.DOCKING),
            MakeContact(ctx, _v(self.p), self.normal, self.force),
            SetMode(ctx, Mode.CONTACT),
        ]


@dataclass
class UnDock(MacroAction):
    """Undock from the current contact: retreat ``distance`` against ``normal``."""

    normal: Vec
    distance: float = 0.5
    speed: float = 0.1

    def micro(self, ctx):
        n = _v(self.normal) / np.linalg.norm(self.normal)
        back = lambda c: c.position - n * self.distance  # noqa: E731
        return [
            SetMode(ctx, Mode.UNDOCKING),
            FollowWaypoints(
                ctx, "Retreat", back, self.speed, False, None, False, True, hold_yaw=True
            ),
            SetMode(ctx, Mode.HOVER),
        ]


@dataclass
class Manipulate(MacroAction):
    """Manipulate ``obj`` at ``p`` while docked: the tool draws ``strokes`` ((n, 2)
    polylines in the surface plane, m)."""

    obj: str
    p: Vec
    strokes: Sequence = ()

    def micro(self, ctx):
        return [
            SetMode(ctx, Mode.MANIPULATION),
            ToolPath(ctx, self.strokes),
            SetMode(ctx, Mode.CONTACT),
        ]


TABLE_3_4 = (
    TakeOff,
    Land,
    Hover,
    MoveTo,
    MoveCircular,
    Scan,
    Inspect,
    Brake,
    Approach,
    Dock,
    UnDock,
    Manipulate,
)
