"""Closed loop: the supervisors above, the point-mass vehicle with actuator lag of thesis
1.1 / (2.22) (:class:`mavcore.flow.vehicle.PointMassQuadrotor`) below, and a sensor that
fills the cube map as the vehicle flies: obstacles are known only once seen.

- :class:`DepthSensor`: the vehicle's forward camera renders exact depth of a
  :class:`mavcore.synth.Scene` (ray casting), the depth becomes a world cloud
  (:func:`mavcore.mapping.depth_to_cloud`) counted into the cube map (3.5.3);
- :class:`HorizonSensor`: the thesis' wide-area setting (3.6.4): a known map whose
  obstacle cubes are revealed once within the visibility horizon.

The vehicle model compensates gravity and puts the lag on the commanded force per axis,
so it is the same in any axis convention; we use z up. The pose estimate is the true
state (the thesis' motion-capture feedback, 3.6.2). Rigid walls (docking panels) clamp
the motion along their normal and measure the force the vehicle pushes with.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore.camera import PinholeCamera
from mavcore.flow.vehicle import PointMassQuadrotor
from mavcore.mapping import CubeConfig, CubeMap, PointCloud, SubsamplingConfig, depth_to_cloud
from mavcore.planning import (
    MonitorConfig,
    PathMonitor,
    PathPlanner,
    PlannerConfig,
    PlanningGrid,
)
from mavcore.supervisor.context import FlightContext
from mavcore.supervisor.control import ControlManager, Mode
from mavcore.supervisor.plan import PlanSupervisor
from mavcore.supervisor.tasks import TaskPlanner, UserModule
from mavcore.supervisor.trajectory import TrajectorySupervisor

FloatArray = NDArray[np.float64]


def camera_pose(position: ArrayLike, yaw: float) -> FloatArray:
    """``T_world_cam`` of a level forward camera at ``position`` looking along ``yaw``
    (world z up; camera x right, y down, z forward)."""
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.column_stack([[s, -c, 0.0], [0.0, 0.0, -1.0], [c, s, 0.0]])
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, np.asarray(position, float)
    return T


class DepthSensor:
    """Renders the scene from the vehicle's camera and counts the cloud into the map."""

    def __init__(self, scene, camera: PinholeCamera, max_range: float = 4.5) -> None:
        from mavcore.synth.render import render_depth

        self._render = render_depth
        self.scene, self.camera, self.max_range = scene, camera, max_range
        self.frames = 0
        self.last_cloud: PointCloud | None = None

    def observe(self, cubes: CubeMap, position: FloatArray, yaw: float, t: float) -> bool:
        T = camera_pose(position, yaw)
        depth, _ = self._render(self.scene, self.camera, T)
        depth[depth > self.max_range] = 0.0
        cloud = depth_to_cloud(depth, self.camera, T, None, SubsamplingConfig(enabled=False))
        cubes.insert(cloud, t)
        self.frames += 1
        self.last_cloud = cloud
        return len(cloud) > 0


class HorizonSensor:
    """Reveals the true obstacle cubes (centres (N, 3)) within ``horizon`` of the vehicle:
    each new cube gets the obstacle threshold's worth of points at its centre."""

    def __init__(self, obstacle_centres: ArrayLike, horizon: float) -> None:
        self.centres = np.asarray(obstacle_centres, float).reshape(-1, 3)
        self.horizon = horizon
        self.seen = np.zeros(len(self.centres), bool)

    def observe(self, cubes: CubeMap, position: FloatArray, yaw: float, t: float) -> bool:
        d = np.linalg.norm(self.centres - position, axis=1)
        new = (~self.seen) & (d <= self.horizon)
        if not new.any():
            cubes.update_pose(position, t)
            return False
        self.seen |= new
        k = cubes.config.obstacle_threshold
        pts = np.repeat(self.centres[new], k, axis=0).astype(np.float32)
        cubes.insert(PointCloud(pts, None, np.asarray(position, float)), t)
        return True


@dataclass
class Wall:
    """A rigid plane the vehicle can touch: ``point`` on it, unit ``normal`` pointing into
    it; the vehicle's centre stays ``offset`` (its half-depth) in front."""

    point: FloatArray
    normal: FloatArray
    offset: float = 0.25


@dataclass
class LoopConfig:
    dt: float = 0.02  # control period (s)
    sensor_period: float = 0.2  # thesis: 5 Hz on board
    tick_period: float = 0.1  # plan supervisor rate
    workspace_lo: tuple[float, float, float] = (0.0, 0.0, 0.0)
    workspace_hi: tuple[float, float, float] = (4.0, 4.0, 3.0)
    cubes: CubeConfig = field(default_factory=CubeConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    monitor: MonitorConfig = field(default_factory=MonitorConfig)


class ClosedLoop:
    """One vehicle flying its supervisor in a world; :meth:`run` steps until the plan
    supervisor is idle (or ``max_time``) and keeps the flown track."""

    def __init__(
        self,
        config: LoopConfig,
        start: ArrayLike,
        yaw: float,
        sensor=None,
        mode: Mode = Mode.HOVER,
        walls: list[Wall] | None = None,
        clearance=None,
    ) -> None:
        self.config = config
        self.vehicle = PointMassQuadrotor(T=config.dt, position=np.asarray(start, float))
        self.vehicle.yaw = yaw
        self.cubes = CubeMap(config.cubes)
        self.sensor = sensor
        self.walls = walls or []
        self.clearance = clearance  # callable: (N, 3) points -> distance to true surfaces
        self.cm = ControlManager(mode)
        self.ts = TrajectorySupervisor(start, yaw)
        self._grid: PlanningGrid | None = None
        self._map_dirty = True
        self.ctx = FlightContext(
            state=lambda: (self.vehicle.position.copy(), self.vehicle.velocity.copy()),
            grid=self.grid,
            planner=PathPlanner(config.planner),
            monitor=PathMonitor(config.monitor),
            cm=self.cm,
            ts=self.ts,
            contact_force=self.contact_force,
        )
        self.user = UserModule()
        self.ps = PlanSupervisor(self.ctx, TaskPlanner(), self.user)
        self.t = 0.0
        self.track: list[FloatArray] = []  # rows t, x, y, z, vx, vy, vz, yaw
        self.reference_track: list[FloatArray] = []
        self._contact = 0.0
        self._next_sensor = 0.0
        self._next_tick = 0.0
        self.grid_builds = 0

    # ------------------------------------------------------------------ map
    def grid(self) -> PlanningGrid:
        if self._grid is None or self._map_dirty:
            c = self.config
            self._grid = PlanningGrid.from_cube_map(
                self.cubes,
                c.workspace_lo,
                c.workspace_hi,
                c.planner.vehicle,
                c.planner.block_unknown,
                free_around=self.vehicle.position[None],
                boundary_margin=c.planner.boundary_margin,
                growth=c.planner.growth,
            )
            self._map_dirty = False
            self.grid_builds += 1
        return self._grid

    def sense(self) -> None:
        if self.sensor is not None:
            if self.sensor.observe(self.cubes, self.vehicle.position, self.ts.yaw, self.t):
                self._map_dirty = True

    def contact_force(self) -> float:
        return self._contact

    # ------------------------------------------------------------------ stepping
    def step(self) -> None:
        c = self.config
        self.ctx.t = self.t
        if self.t >= self._next_sensor - 1e-9:
            self.sense()
            self._next_sensor += c.sensor_period
        if self.t >= self._next_tick - 1e-9:
            self.ps.tick()
            self._next_tick += c.tick_period
        ref = self.ts.reference(self.t)
        self.vehicle.yaw = ref.yaw  # yaw loop taken as ideal (not part of the (2.22) model)
        if self.cm.mode == Mode.GROUNDED:
            u = np.zeros(3)
        else:
            u = self.cm.command(
                self.vehicle.mass, self.vehicle.position, self.vehicle.velocity, ref
            )
        self._advance(u)
        self._apply_walls()
        self.t += c.dt
        v = self.vehicle
        self.track.append(np.r_[self.t, v.position, v.velocity, ref.yaw])
        self.reference_track.append(np.r_[self.t, ref.position])

    def _advance(self, u: FloatArray) -> None:
        # The vehicle's own exact zero-order-hold step of (2.22) + (1.1) (its matrices),
        # without the IMU sample PointMassQuadrotor.step also computes: the planning loop
        # does not read it and it cost three quarters of the loop's time.
        v = self.vehicle
        state = np.stack([v.position, v.velocity, v._force, v._force_rate])
        new = v._Ad @ state + np.outer(v._Bd, u)
        v.position, v.velocity, v._force, v._force_rate = new

    def _apply_walls(self) -> None:
        self._contact = 0.0
        v = self.vehicle
        for wall in self.walls:
            depth = (v.position - wall.point) @ wall.normal + wall.offset
            if depth >= 0.0:
                # rigid contact: back onto the surface, no velocity into it; the force the
                # vehicle's (lagged) thrust presses with is what the contact measures
                v.position = v.position - depth * wall.normal
                vn = v.velocity @ wall.normal
                if vn > 0:
                    v.velocity = v.velocity - vn * wall.normal
                self._contact = max(self._contact, float(v.force @ wall.normal))

    def run(self, max_time: float, stop_when_idle: bool = True) -> None:
        while self.t < max_time:
            self.step()
            if stop_when_idle and self.ps.idle and not self.user.tasks and self.t > 0.5:
                break

    # ------------------------------------------------------------------ results
    @property
    def states(self) -> FloatArray:
        return np.array(self.track).reshape(-1, 8)

    def path_length(self) -> float:
        p = self.states[:, 1:4]
        return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0

    def min_clearance(self, stride: int = 5) -> float:
        if self.clearance is None or not self.track:
            return float("nan")
        return float(np.min(self.clearance(self.states[::stride, 1:4])))
