"""Path monitor (PM of Fig 3.14, thesis 3.5.2 and 3.6.2): checks the trajectory being
flown against the current cube map within a visibility horizon and tells the plan
supervisor what to do when a newly seen obstacle blocks it.

The decision compares the distance ``d`` along the trajectory to the first blocked point
with what the vehicle needs to react at its current speed ``v``:

- stopping distance ``d_stop = v t_react + v^2 / (2 a_brake)``;
- replanning distance ``d_replan = d_stop + v t_replan``: the new trajectory starts
  ``t_replan`` after the check on the old one (the vehicle keeps flying while it is
  computed, thesis 3.6.2: "without hovering") and must still be able to stop after that.

``d > d_replan``: REPLAN; ``d_stop < d <= d_replan``: BRAKE (stop first, replan from the
hover); ``d <= d_stop``, or the vehicle itself inside a grown obstacle: ESCAPE (back off
to the nearest free cell).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import ArrayLike

from mavcore.planning.config import MonitorConfig
from mavcore.planning.grid import PlanningGrid
from mavcore.planning.quintic import QuinticTrajectory


class Verdict(str, Enum):
    CLEAR = "clear"
    REPLAN = "replan"
    BRAKE = "brake"
    ESCAPE = "escape"


@dataclass
class MonitorReport:
    verdict: Verdict
    blocked_distance: float  # along the trajectory to the first blocked point (inf: none)
    stopping_distance: float
    replanning_distance: float
    blocked_point: np.ndarray | None = None


class PathMonitor:
    def __init__(self, config: MonitorConfig | None = None) -> None:
        self.config = config or MonitorConfig()

    def distances(self, speed: float) -> tuple[float, float]:
        c = self.config
        d_stop = speed * c.reaction_time + speed**2 / (2.0 * c.brake_deceleration)
        return d_stop, d_stop + speed * c.replan_time

    def check(
        self,
        trajectory: QuinticTrajectory,
        t: float,
        grid: PlanningGrid,
        position: ArrayLike,
        velocity: ArrayLike,
    ) -> MonitorReport:
        speed = float(np.linalg.norm(velocity))
        d_stop, d_replan = self.distances(speed)
        if not grid.is_free(np.asarray(position, float).reshape(1, 3))[0]:
            return MonitorReport(Verdict.ESCAPE, 0.0, d_stop, d_replan, np.asarray(position))
        # Sample the rest of the trajectory every quarter cube of travel (at v_max).
        step = 0.25 * grid.cube_size / max(trajectory.v_max, 1e-6)
        t_end = trajectory.end_time
        if t >= t_end:
            return MonitorReport(Verdict.CLEAR, float("inf"), d_stop, d_replan)
        ts = np.arange(t, t_end + step, step)
        ts[-1] = min(ts[-1], t_end)
        points = trajectory.sample(ts)
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
        ahead = arc <= self.config.horizon
        free = grid.is_free(points[ahead])
        if free.all():
            return MonitorReport(Verdict.CLEAR, float("inf"), d_stop, d_replan)
        first = int(np.argmin(free))
        d = float(arc[ahead][first])
        point = points[ahead][first]
        if d > d_replan:
            verdict = Verdict.REPLAN
        elif d > d_stop:
            verdict = Verdict.BRAKE
        else:
            verdict = Verdict.ESCAPE
        return MonitorReport(verdict, d, d_stop, d_replan, point)
