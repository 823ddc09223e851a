"""Settings of the planning layer (thesis 3.5.2-3.5.3, 3.6)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from mavcore.config import ConfigModel


class VehicleShape(ConfigModel):
    """The thesis' vehicle: 50 x 50 x 20 cm (3.5.3). The planner keeps the vehicle's
    centre this far from every obstacle cube: the horizontal half-size is the radius of
    the footprint's circumscribed circle (the vehicle may turn about the vertical)."""

    length: float = Field(0.5, gt=0, description="footprint along x (m)")
    width: float = Field(0.5, gt=0, description="footprint along y (m)")
    height: float = Field(0.2, gt=0, description="height (m)")
    margin: float = Field(0.0, ge=0, description="extra clearance added on every side (m)")

    @property
    def horizontal_radius(self) -> float:
        return 0.5 * (self.length**2 + self.width**2) ** 0.5 + self.margin

    @property
    def half_height(self) -> float:
        return 0.5 * self.height + self.margin


class PlannerConfig(ConfigModel):
    """Path planner (PP of Fig 3.14) and trajectory limits."""

    method: Literal["dstar_lite", "rrt_connect"] = Field(
        "dstar_lite",
        description="dstar_lite: incremental grid search (C++); rrt_connect: OMPL "
        "RRT-Connect + path simplification",
    )
    vehicle: VehicleShape = Field(default_factory=VehicleShape)
    epsilon: float = Field(
        1.0,
        ge=1.0,
        le=1.1,
        description="dstar_lite: every grid path costs at most epsilon x the shortest "
        "(AD*-style inflated keys; 1 is D* Lite, optimal). Measured in the 100 m world: "
        "1.1 saves only 18 % of the expansions (the boxes make pockets), paths +2.5 %",
    )
    boundary_margin: bool = Field(
        False,
        description="the workspace box's faces count as obstacles: the vehicle's "
        "centre keeps its radius from the walls (half-height from floor and ceiling), "
        "exactly, not by whole cubes (see mavcore.planning.grid), except where the "
        "vehicle is (it can plan its way out of the margin). Off by default",
    )
    growth: Literal["box", "cylinder"] = Field(
        "box",
        description="obstacles grown by the vehicle's bounding box (cubes within the "
        "radius along each axis) or by its cylinder (Euclidean in x-y: reaches goals "
        "diagonally clear of an obstacle); see mavcore.planning.grid",
    )
    block_unknown: bool = Field(
        False, description="unknown cubes (never observed, or vanished) count as obstacles"
    )
    v_max: float = Field(0.3, gt=0, description="maximum speed of the trajectory (m/s)")
    v_min: float = Field(0.0, ge=0, description="minimum mean speed of inner segments (m/s)")
    rrt_time_limit: float = Field(1.0, gt=0, description="RRT-Connect time budget (s)")
    seed: int = Field(0, description="OMPL's random seed (deterministic runs)")

    @model_validator(mode="after")
    def _speeds(self) -> PlannerConfig:
        if self.v_min > 0.95 * self.v_max:
            raise ValueError("v_min must not exceed 0.95 v_max (the cruise speed)")
        return self


class MonitorConfig(ConfigModel):
    """Path monitor (PM of Fig 3.14)."""

    horizon: float = Field(
        3.0, gt=0, description="the trajectory is checked this far ahead along it (m)"
    )
    brake_deceleration: float = Field(1.0, gt=0, description="deceleration of a hard brake (m/s^2)")
    reaction_time: float = Field(0.3, ge=0, description="delay before a brake acts (s)")
    replan_time: float = Field(
        0.3,
        gt=0,
        description="the new trajectory starts this long after the check, on the old one "
        "(the planner's time budget: the vehicle keeps flying meanwhile)",
    )
