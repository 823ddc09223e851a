"""Closed-loop case studies of thesis 3.6 with our supervisor, planner and vehicle:

- :func:`run_replan`: Table 3.5, the 4 x 4 x 3 m room, Tests 1 and 2;
- :func:`run_wide_area`: Table 3.6, 100 x 100 x 50 m, 4 or 9 obstacles, horizon 15 / 25 m;
- :func:`run_inspection`: the visual wall inspection of 3.6.3;
- :func:`run_docking`: the physical inspection of 3.6.2 (approach, dock, write, undock).

Orientation: the thesis gives poses with an orientation (0 deg at the start, 90 deg at
the targets) but not its frame. We read them as compass headings: 0 deg looks along the
room's +y, 90 deg along +x, i.e. our yaw (from +x, counter-clockwise) is 90 deg minus the
thesis' angle. With that reading the camera does not see the obstacle on the initial
path from the start, as the thesis requires, and both targets face the +x wall.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mavcore.camera import PinholeCamera
from mavcore.mapping import CubeConfig
from mavcore.planning import MonitorConfig, PlannerConfig
from mavcore.supervisor.control import Mode
from mavcore.supervisor.sim import ClosedLoop, DepthSensor, HorizonSensor, LoopConfig
from mavcore.supervisor.tasks import InspectGoal


def thesis_yaw(degrees: float) -> float:
    """Our yaw (rad) of a thesis orientation (see the module docstring)."""
    return float(np.radians(90.0 - degrees))


# ---------------------------------------------------------------------- Table 3.5
ROOM_TESTS: dict[int, dict[str, Any]] = {
    # start (m), start orientation (deg), target (m), target orientation (deg), obstacle
    # (centre x, y; size x, y, z) on the straight path, hidden from the start view
    1: dict(
        start=(0.25, 1.00, 0.50),
        yaw=0.0,
        target=(2.50, 1.00, 0.75),
        target_yaw=90.0,
        obstacle=((1.45, 1.00), (0.30, 0.70, 2.50)),
    ),
    2: dict(
        start=(0.25, 0.70, 0.50),
        yaw=0.0,
        target=(2.50, 3.25, 0.75),
        target_yaw=90.0,
        obstacle=((1.40, 2.00), (0.50, 0.50, 2.50)),
    ),
}

# Flight box of the room runs: below 2 m (the thesis flies at 0.5-0.75 m). With the
# whole 3 m height the planner, taking unseen space as free, kept trying to climb over
# the 2.5 m obstacle as its top stayed out of the camera's view.
ROOM_FLIGHT_BOX = (4.0, 4.0, 2.0)

THESIS_TABLE_3_5 = {  # mean, std, max, min (seconds, metres)
    1: {
        "T_p": (0.075, 0.014, 0.08, 0.04),
        "T_r": (0.614, 0.41, 1.20, 0.01),
        "T_e": (60.5, 10.12, 75, 42),
        "L_p": (14.4, 1.54, 18, 12),
    },
    2: {
        "T_p": (0.017, 0.002, 0.03, 0.01),
        "T_r": (0.067, 0.04, 0.11, 0.005),
        "T_e": (49.9, 8.18, 60, 40),
        "L_p": (13.18, 1.11, 15, 11),
    },
}


def room_scene(obstacle_centre, obstacle_size):
    """A 5 x 5 x 3 m textured room around the 4 x 4 x 3 m workspace [0, 4]^2 x [0, 3]
    (walls half a metre outside it) with one box obstacle standing on the floor."""
    from mavcore.synth.scene import Box, Scene, TexturedPlane

    cx, cy = 2.0, 2.0
    prims = [
        TexturedPlane((cx, cy, 0.0), (1, 0, 0), (0, 1, 0), (5.0, 5.0), "gravel", 0.9),
        TexturedPlane((cx, cy, 3.0), (1, 0, 0), (0, -1, 0), (5.0, 5.0), "page", 1.4),
        TexturedPlane((4.5, cy, 1.5), (0, 1, 0), (0, 0, -1), (5.0, 3.0), "brick", 1.1),
        TexturedPlane((-0.5, cy, 1.5), (0, -1, 0), (0, 0, -1), (5.0, 3.0), "brick", 1.3),
        TexturedPlane((cx, 4.5, 1.5), (-1, 0, 0), (0, 0, -1), (5.0, 3.0), "camera", 1.5),
        TexturedPlane((cx, -0.5, 1.5), (1, 0, 0), (0, 0, -1), (5.0, 3.0), "moon", 1.2),
    ]
    (ox, oy), (sx, sy, sz) = obstacle_centre, obstacle_size
    prims.append(Box((ox, oy, sz / 2), (sx, sy, sz), 0.0, "coins", 0.5))
    return Scene(prims, name="replanning room")


def room_camera() -> PinholeCamera:
    """The vehicle's depth camera: the Kinect-like freiburg1 intrinsics at a quarter of
    the resolution (160 x 120), enough for 10 cm cubes within the room."""
    return PinholeCamera.preset("freiburg1").scaled(0.25)


@dataclass
class RunResult:
    success: bool
    collisions: int
    min_clearance_m: float
    planning_ms: list[float]
    replanning_ms: list[float]
    replans: int
    path_length_m: float
    execution_time_s: float
    brakes: int = 0
    escapes: int = 0
    track: np.ndarray | None = None
    planned: list[np.ndarray] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)


def body_collisions(distance, states: np.ndarray, stride: int = 5) -> np.ndarray:
    """Per sampled state (every ``stride``-th row of a track: t, x, y, z, ..., yaw): does
    a true surface enter the 50 x 50 x 20 cm body? Exact outside the circumscribed radius
    and inside the half-height; in between the body (turned by its yaw) is sampled every
    5 cm and a surface within 3 cm of a sample counts."""
    rows = states[::stride]
    d = distance(rows[:, 1:4])
    hit = d < 0.1
    gx, gy, gz = np.meshgrid(
        np.linspace(-0.25, 0.25, 11), np.linspace(-0.25, 0.25, 11), np.linspace(-0.1, 0.1, 5)
    )
    body = np.column_stack([gx.ravel(), gy.ravel(), gz.ravel()])
    for i in np.flatnonzero((d < np.hypot(0.25, 0.25)) & ~hit):
        c, s_ = np.cos(rows[i, 7]), np.sin(rows[i, 7])
        R = np.array([[c, -s_, 0], [s_, c, 0], [0, 0, 1]])
        hit[i] = bool(np.min(distance(rows[i, 1:4] + body @ R.T)) < 0.03)
    return hit


def _result(loop: ClosedLoop, success: bool, t_start: float, planned) -> RunResult:
    states = loop.states
    collisions = 0
    if loop.clearance is not None and len(states):
        hit = body_collisions(loop.clearance, states)
        collisions = int(hit[0] + np.sum(hit[1:] & ~hit[:-1]))  # episodes
    ctx = loop.ctx
    return RunResult(
        success=success,
        collisions=collisions,
        min_clearance_m=loop.min_clearance(),
        planning_ms=list(ctx.planning_ms),
        replanning_ms=list(ctx.replanning_ms),
        replans=len(ctx.replanning_ms),
        path_length_m=loop.path_length(),
        execution_time_s=loop.t - t_start,
        brakes=ctx.brakes,
        escapes=ctx.escapes,
        track=states,
        planned=planned,
    )


class _PlanRecorder:
    """Keeps every trajectory the loop started (initial plan and replans) for plots."""

    def __init__(self, loop: ClosedLoop) -> None:
        self.loop = loop
        self._last: Any = None
        self.paths: list[Any] = []

    def __call__(self) -> None:
        plan = self.loop.ctx.plan
        if plan is not None and plan is not self._last:
            self._last = plan
            tr = plan.trajectory
            self.paths.append(tr.sample(tr.times(0.1)))


def run_replan(
    test: int,
    seed: int = 0,
    planner: str = "dstar_lite",
    v_max: float = 0.3,
    max_time: float = 120.0,
) -> RunResult:
    """One run of Table 3.5's Test ``test``: inspect the target from the start; the box
    on the straight path is found by the camera on the way. Runs differ by ``seed``: the
    obstacle is shifted by up to 10 cm along and 5 cm across the path."""
    spec = ROOM_TESTS[test]
    rng = np.random.default_rng(seed)
    (ox, oy), size = spec["obstacle"]
    start, target = np.array(spec["start"]), np.array(spec["target"])
    along = (target - start)[:2] / np.linalg.norm((target - start)[:2])
    across = np.array([-along[1], along[0]])
    shift = along * rng.uniform(-0.1, 0.1) + across * rng.uniform(-0.05, 0.05)
    scene = room_scene((ox + shift[0], oy + shift[1]), size)
    config = LoopConfig(
        workspace_hi=ROOM_FLIGHT_BOX,
        cubes=CubeConfig(cube_size=0.1, obstacle_threshold=10, max_range=4.5),
        planner=PlannerConfig(method=planner, v_max=v_max, seed=seed),
        monitor=MonitorConfig(horizon=3.0, replan_time=0.3),
    )
    loop = ClosedLoop(
        config,
        start,
        thesis_yaw(spec["yaw"]),
        DepthSensor(scene, room_camera()),
        Mode.HOVER,
        clearance=lambda p: scene.distance_to_surface(p),
    )
    rec = _PlanRecorder(loop)
    loop.ps.submit(InspectGoal(tuple(target), thesis_yaw(spec["target_yaw"]), "target point"))
    while loop.t < max_time:
        loop.step()
        rec()
        if loop.ps.idle:
            break
    success = bool(loop.ps.done) and bool(np.linalg.norm(loop.vehicle.position - target) < 0.15)
    result = _result(loop, success, 0.0, rec.paths)
    result.extra["obstacle_shift_m"] = shift.tolist()
    return result


# ---------------------------------------------------------------------- random rooms
RANDOM_ROOM_START = (0.3, 0.3, 0.6)
RANDOM_ROOM_GOAL = (3.7, 3.7, 0.6)


def random_room_loop(
    rects,
    horizon: float = 1.5,
    start=RANDOM_ROOM_START,
    goal=RANDOM_ROOM_GOAL,
    **planner: Any,
):
    """The random-obstacle run of ``benchmarks/planning_bench.py``: pillars (rows lo_x,
    lo_y, hi_x, hi_y, floor to 2 m) in the 4 x 4 x 2 m flight box, discovered within
    ``horizon`` (known-map HorizonSensor: no rendering), MoveTo from ``start`` to
    ``goal`` submitted; ``planner``: PlannerConfig fields (v_max 0.3 m/s unless given).
    Returns the loop and the pillar boxes (rows lo_x, lo_y, lo_z, hi_x, hi_y, hi_z)."""
    from mavcore.supervisor.macro import MoveTo

    boxes = np.array([[r[0], r[1], 0.0, r[2], r[3], 2.0] for r in rects], float)
    config = LoopConfig(
        workspace_hi=ROOM_FLIGHT_BOX,
        cubes=CubeConfig(cube_size=0.1, obstacle_threshold=1, mark_free=False, free_weight=0.0),
        planner=PlannerConfig(**{"v_max": 0.3, **planner}),
        monitor=MonitorConfig(horizon=horizon),
    )
    sensor = HorizonSensor(box_surface_cubes(boxes, 0.1), horizon)
    loop = ClosedLoop(config, start, np.pi / 4, sensor, Mode.HOVER)
    loop.ps.submit(MoveTo(goal))
    return loop, boxes


# ---------------------------------------------------------------------- Table 3.6
THESIS_TABLE_3_6 = {  # (mean, std); T in s, L in m; L/H = low/high complexity, visibility
    "LL": {
        "T_p": (0.21, 0.11),
        "T_r": (0.12, 0.03),
        "T_e": (308.39, 3.1),
        "L_p": (79.09, 13.76),
        "N_r": (0.9, 0.21),
    },
    "LH": {
        "T_p": (0.39, 0.03),
        "T_r": (0.07, 0.01),
        "T_e": (211.88, 2.4),
        "L_p": (78.04, 9.63),
        "N_r": (0.3, 0.12),
    },
    "HL": {
        "T_p": (0.25, 0.10),
        "T_r": (0.20, 0.04),
        "T_e": (718.57, 5.2),
        "L_p": (86.79, 12.65),
        "N_r": (3.4, 1.71),
    },
    "HH": {
        "T_p": (0.31, 0.14),
        "T_r": (0.23, 0.03),
        "T_e": (720.45, 7.6),
        "L_p": (85.24, 13.12),
        "N_r": (2.5, 1.10),
    },
}
WIDE_AREA_CASES = {"LL": (4, 15.0), "LH": (4, 25.0), "HL": (9, 15.0), "HH": (9, 25.0)}
WIDE_START, WIDE_TARGET = (5.0, 5.0, 5.0), (90.0, 90.0, 5.0)


def wide_area_obstacles(n: int, seed: int) -> np.ndarray:
    """``n`` boxes (rows lo_x, lo_y, lo_z, hi_x, hi_y, hi_z) standing on the ground of the
    100 x 100 x 50 m world near the start-target diagonal: footprints 8-16 m, heights
    15-50 m, at least 10 m from the start and the target."""
    rng = np.random.default_rng(seed)
    boxes: list[list[float]] = []
    start, target = np.array(WIDE_START[:2]), np.array(WIDE_TARGET[:2])
    while len(boxes) < n:
        s = rng.uniform(20, 80)
        off = rng.uniform(-15, 15)
        c = np.array([s, s]) + off * np.array([-1, 1]) / np.sqrt(2)
        half = rng.uniform(4, 8, 2)
        lo, hi = c - half, c + half
        if min(np.linalg.norm(np.clip(p, lo, hi) - p) for p in (start, target)) < 10:
            continue
        boxes.append([lo[0], lo[1], 0.0, hi[0], hi[1], rng.uniform(15, 50)])
    return np.array(boxes)


def box_distance(boxes: np.ndarray):
    """Distance from (N, 3) points to the nearest of the boxes (0 inside)."""

    def distance(points: np.ndarray) -> np.ndarray:
        p = np.asarray(points, float)[:, None, :]
        gap = np.maximum(np.maximum(boxes[None, :, :3] - p, p - boxes[None, :, 3:]), 0.0)
        return np.linalg.norm(gap, axis=2).min(axis=1)

    return distance


def box_surface_cubes(boxes: np.ndarray, cube: float = 1.0) -> np.ndarray:
    """Centres of the cubes on the boxes' surfaces (what a sensor sees of them)."""
    out = []
    for b in boxes:
        lo = np.floor(b[:3] / cube).astype(int)
        hi = np.ceil(b[3:] / cube).astype(int)
        ii = [np.arange(lo[k], hi[k]) for k in range(3)]
        g = np.stack(np.meshgrid(*ii, indexing="ij"), axis=-1).reshape(-1, 3)
        shell = np.any((g == lo) | (g == hi - 1), axis=1)
        out.append((g[shell] + 0.5) * cube)
    return np.vstack(out)


def run_wide_area(
    case: str, seed: int = 0, planner: str = "dstar_lite", max_time: float = 2000.0
) -> RunResult:
    """One run of Table 3.6's case ``case`` (LL, LH, HL, HH): inspect (90, 90, 5) facing
    90 deg from a hover at (5, 5, 5) facing 0 deg; the obstacles (random per ``seed``) are
    known only within the visibility horizon (1 m cubes); v in [0.1, 0.5] m/s."""
    n, horizon = WIDE_AREA_CASES[case]
    boxes = wide_area_obstacles(n, seed)
    config = LoopConfig(
        dt=0.05,
        sensor_period=0.5,
        tick_period=0.2,
        workspace_lo=(0.0, 0.0, 0.0),
        workspace_hi=(100.0, 100.0, 50.0),
        cubes=CubeConfig(cube_size=1.0, obstacle_threshold=1, mark_free=False, free_weight=0.0),
        planner=PlannerConfig(method=planner, v_max=0.5, v_min=0.1, seed=seed),
        monitor=MonitorConfig(horizon=horizon, replan_time=0.5),
    )
    loop = ClosedLoop(
        config,
        WIDE_START,
        thesis_yaw(0.0),
        HorizonSensor(box_surface_cubes(boxes), horizon),
        Mode.HOVER,
        clearance=box_distance(boxes),
    )
    rec = _PlanRecorder(loop)
    loop.ps.submit(InspectGoal(WIDE_TARGET, thesis_yaw(90.0), "target point", dwell=1.0))
    while loop.t < max_time:
        loop.step()
        rec()
        if loop.ps.idle:
            break
    success = bool(loop.ps.done) and bool(np.linalg.norm(loop.vehicle.position - WIDE_TARGET) < 0.3)
    result = _result(loop, success, 0.0, rec.paths)
    result.extra["boxes"] = boxes
    return result


# ---------------------------------------------------------------------- 3.6.2 docking
# "Hi" in the panel plane (m, panel u to the right, v up), drawn by the delta manipulator.
HI_STROKES = [
    [(-0.08, -0.05), (-0.08, 0.05)],
    [(-0.08, 0.0), (-0.02, 0.0)],
    [(-0.02, -0.05), (-0.02, 0.05)],
    [(0.04, -0.05), (0.04, 0.02)],
    [(0.04, 0.04), (0.04, 0.05)],
]
DOCK_START, DOCK_PANEL = (0.3, 0.3, 0.5), (1.5, 1.8, 0.5)


def run_docking(seed: int = 0, v_max: float = 0.3, max_time: float = 200.0) -> RunResult:
    """Physical inspection (3.6.2): write "Hi" on a panel at (1.5, 1.8, 0.5) m facing the
    start; a box between them is seen on the way. The manipulation goal expands into
    MoveTo(approach), Approach, Dock, Manipulate, UnDock."""
    from mavcore.supervisor.sim import Wall
    from mavcore.supervisor.tasks import ManipulateGoal
    from mavcore.synth.scene import Box

    rng = np.random.default_rng(seed)
    # the box's grown volume covers the straight line to the approach point and ends one
    # cube before that point (x fixed: a shift of a cube would put the point inside it)
    scene = room_scene((0.8, 1.0 + rng.uniform(-0.05, 0.05)), (0.3, 0.3, 1.2))
    panel = Box((1.5, 1.85, 0.75), (1.0, 0.1, 1.5), 0.0, "text", 0.5)
    from mavcore.synth.scene import Scene

    scene = Scene(list(scene.primitives) + [panel], name="docking room")
    config = LoopConfig(
        cubes=CubeConfig(cube_size=0.1, obstacle_threshold=10, max_range=4.5),
        planner=PlannerConfig(v_max=v_max, seed=seed),
        monitor=MonitorConfig(horizon=3.0),
    )
    normal = np.array([0.0, 1.0, 0.0])
    walls = [Wall(np.array(DOCK_PANEL), normal, 0.25)]
    loop = ClosedLoop(
        config,
        DOCK_START,
        thesis_yaw(0.0),
        DepthSensor(scene, room_camera()),
        Mode.HOVER,
        walls=walls,
        clearance=lambda p: scene.distance_to_surface(p),
    )
    rec = _PlanRecorder(loop)
    loop.ps.submit(ManipulateGoal(DOCK_PANEL, tuple(normal), HI_STROKES))
    forces = []
    while loop.t < max_time:
        loop.step()
        rec()
        forces.append(loop.contact_force())
        if loop.ps.idle:
            break
    ctx = loop.ctx
    success = bool(loop.ps.done) and ctx.notes.get("tool_done", 0) == 1
    result = _result(loop, success, 0.0, rec.paths)
    modes = [m.value for _, _, m in loop.cm.history]
    result.extra.update(
        modes=modes,
        max_contact_force_n=float(np.max(forces)),
        macro_starts={m: ctx.started(m) for m in ("MakeContact", "ToolPath", "Retreat")},
    )
    # contact: the docked body touches the panel by design; collisions elsewhere count
    result.collisions = _collisions_excluding(loop, scene, panel)
    return result


def _collisions_excluding(loop: ClosedLoop, scene, excluded) -> int:
    from mavcore.synth.scene import Scene

    others = [p for p in scene.primitives if p is not excluded]
    rest = Scene(others, name="without the contact surface")
    hit = body_collisions(rest.distance_to_surface, loop.states)
    return int(hit[0] + np.sum(hit[1:] & ~hit[:-1])) if len(hit) else 0


# ---------------------------------------------------------------------- 3.6.3 inspection
WALL_CENTRE, WALL_SIZE = (3.5, 2.0, 1.25), (2.5, 1.5)  # the wall plane x = 3.5, facing -x


def estimate_wall(ctx, lo=(2.6, 0.3, 0.3), hi=(4.0, 3.7, 2.4), tol: float = 0.12):
    """Wall plane from the cube map: a least-squares plane through the obstacle cubes in
    the region ahead, refitted on its inliers; the extent from the inliers; cubes standing
    out towards the vehicle by more than ``tol`` are obstacles on the wall (the thesis'
    affinity test against the wall statistics)."""
    from mavcore.mapping import CubeState
    from mavcore.supervisor.macro import Surface

    cubes = ctx.notes["cube_map"].in_box(lo, hi)
    pts = cubes.centres[cubes.states == CubeState.OBSTACLE]
    if len(pts) < 10:
        raise ValueError("too few wall cubes to fit a plane")
    keep = np.ones(len(pts), bool)
    for _ in range(3):
        c = pts[keep].mean(axis=0)
        _, _, vt = np.linalg.svd(pts[keep] - c)
        n = vt[2] if vt[2][0] > 0 else -vt[2]  # into the wall (+x here)
        d = (pts - c) @ n
        keep = np.abs(d) < tol
        # the wall is the far plane: cubes in front of it are things on it
        keep &= d > -tol
    inl = pts[keep]
    cloud = ctx.notes.get("last_cloud")
    if cloud is not None and cloud() is not None:
        # Cube centres place the plane only to half a cube (a wall on a cube boundary
        # lands on either side); the last depth cloud's points near that plane give it
        # to the sensor's accuracy, which a fine scan at +- 5 cm needs.
        q = cloud().points.astype(float)
        near = np.abs((q - c) @ n) < tol
        if near.sum() >= 100:  # offset only (median: points of things on the wall)
            c = c + n * float(np.median((q[near] - c) @ n))
    u = np.cross([0.0, 0.0, 1.0], -n)
    u /= np.linalg.norm(u)
    v = np.cross(-n, u)
    a, b = (inl - c) @ u, (inl - c) @ v
    centre = c + u * 0.5 * (a.max() + a.min()) + v * 0.5 * (b.max() + b.min())
    size = (float(a.max() - a.min()), float(b.max() - b.min()))
    ctx.notes["wall_estimate"] = dict(
        centre=centre, normal=n, size=size, obstacle_cubes=int(np.sum((pts - c) @ n < -tol))
    )
    return Surface(tuple(centre), tuple(u), tuple(v), size, tuple(-n))


def run_inspection(
    seed: int = 0, speed: float = 0.2, standoff: float = 0.8, max_time: float = 1200.0
) -> RunResult:
    """Visual inspection (3.6.3) of a 2.5 x 1.5 m wall with a box standing out of it:
    coarse serpentine (rows 0.5 m apart) from twice the standoff, wall fitted from the
    cube map, fine serpentine (rows 0.25 m apart) at ``standoff`` around the box.
    Coverage: share of the wall's 5 cm cells (those not behind the box) seen by the
    camera while in the fine scan at ``standoff`` +- 5 cm. ``max_time`` admits the slowest
    speed: at 0.1 m/s the inspection takes 778 s (a 400 s limit cut it off mid-scan)."""
    from mavcore.supervisor.macro import Surface
    from mavcore.supervisor.tasks import WallInspectionGoal
    from mavcore.synth.scene import Box, Scene, TexturedPlane

    rng = np.random.default_rng(seed)
    base = room_scene((0.6, 3.6), (0.3, 0.3, 0.3))  # a small box in a corner, out of the way
    wall = TexturedPlane(WALL_CENTRE, (0, 1, 0), (0, 0, -1), WALL_SIZE, "brick", 0.8)
    oy, oz = 2.3 + rng.uniform(-0.2, 0.2), 1.1 + rng.uniform(-0.1, 0.1)
    bump = Box((3.25, oy, oz), (0.5, 0.4, 0.4), 0.0, "coins", 0.4)
    scene = Scene(list(base.primitives) + [wall, bump], name="inspection room")
    wall_id = len(Scene(list(base.primitives)).planes)
    config = LoopConfig(
        cubes=CubeConfig(cube_size=0.1, obstacle_threshold=10, max_range=4.5),
        planner=PlannerConfig(v_max=speed, seed=seed),
        monitor=MonitorConfig(horizon=2.0),
    )
    camera = room_camera()
    sensor = DepthSensor(scene, camera)
    start = (0.5, 2.0, 1.0)
    loop = ClosedLoop(
        config, start, 0.0, sensor, Mode.HOVER, clearance=lambda p: scene.distance_to_surface(p)
    )
    loop.ctx.notes["cube_map"] = loop.cubes
    loop.ctx.notes["last_cloud"] = lambda: sensor.last_cloud
    cell = 0.05
    nu, nv = int(round(WALL_SIZE[0] / cell)), int(round(WALL_SIZE[1] / cell))
    seen = np.zeros((nu, nv), bool)

    def cover(position, yaw):
        from mavcore.supervisor.sim import camera_pose

        T = camera_pose(position, yaw)
        hits = scene.raycast(camera, T)
        mask = hits.surface == wall_id
        if not mask.any():
            return
        pts = camera.depth_to_points(np.where(mask, hits.depth, 0.0).astype(np.float32))
        pts_w = pts.reshape(-1, 3) @ T[:3, :3].T + T[:3, 3]
        pts_w = pts_w[mask.ravel()]
        iu = np.floor((pts_w[:, 1] - (WALL_CENTRE[1] - WALL_SIZE[0] / 2)) / cell).astype(int)
        iv = np.floor((pts_w[:, 2] - (WALL_CENTRE[2] - WALL_SIZE[1] / 2)) / cell).astype(int)
        ok = (iu >= 0) & (iu < nu) & (iv >= 0) & (iv < nv)
        seen[iu[ok], iv[ok]] = True

    guess = Surface(WALL_CENTRE, (0, -1, 0), (0, 0, 1), WALL_SIZE, (-1, 0, 0))

    def fine_estimate(ctx):
        ctx.notes["fine_scan"] = True
        return estimate_wall(ctx)

    goal = WallInspectionGoal(
        view=(WALL_CENTRE[0] - 2 * standoff, WALL_CENTRE[1], WALL_CENTRE[2]),
        guess=guess,
        estimate=fine_estimate,
        standoff=standoff,
        speed=speed,
    )
    rec = _PlanRecorder(loop)
    loop.ps.submit(goal)
    next_cover = 0.0
    while loop.t < max_time:
        loop.step()
        rec()
        if loop.t >= next_cover and loop.cm.mode == Mode.SCAN and loop.ctx.notes.get("fine_scan"):
            next_cover = loop.t + config.sensor_period
            p = loop.vehicle.position
            if abs((WALL_CENTRE[0] - p[0]) - standoff) <= 0.05:
                cover(p, loop.ts.yaw)
        if loop.ps.idle:
            break
    # cells hidden behind the box do not count
    us = WALL_CENTRE[1] - WALL_SIZE[0] / 2 + (np.arange(nu) + 0.5) * cell
    vs = WALL_CENTRE[2] - WALL_SIZE[1] / 2 + (np.arange(nv) + 0.5) * cell
    U, V = np.meshgrid(us, vs, indexing="ij")
    hidden = (np.abs(U - oy) < 0.2) & (np.abs(V - oz) < 0.2)
    coverage = float(seen[~hidden].mean())
    success = bool(loop.ps.done)
    result = _result(loop, success, 0.0, rec.paths)
    result.extra.update(
        coverage=coverage, wall_estimate=loop.ctx.notes.get("wall_estimate"), bump=(3.25, oy, oz)
    )
    return result
