"""Each macro-action of Table 3.4: its micro-action sequence, and flown in closed loop
with the lagged point-mass vehicle in an empty 4 x 4 x 3 m workspace."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.mapping import CubeConfig
from mavcore.planning import MonitorConfig, PlannerConfig, QuinticTrajectory
from mavcore.supervisor import (
    TABLE_3_4,
    Approach,
    Brake,
    ClosedLoop,
    Dock,
    Hover,
    Inspect,
    Land,
    LoopConfig,
    Manipulate,
    Mode,
    MoveCircular,
    MoveTo,
    Scan,
    Surface,
    TakeOff,
    UnDock,
    Wall,
)

WALL = Surface((3.5, 2.0, 1.2), (0, -1, 0), (0, 0, 1), (1.0, 0.5), (-1, 0, 0))


def _loop(start=(1.0, 1.0, 1.0), mode=Mode.HOVER, walls=None) -> ClosedLoop:
    config = LoopConfig(
        cubes=CubeConfig(cube_size=0.1),
        planner=PlannerConfig(v_max=0.4),
        monitor=MonitorConfig(horizon=2.0),
    )
    return ClosedLoop(config, start, 0.0, None, mode, walls=walls)


def _fly(loop: ClosedLoop, *macros, max_time=120.0):
    for m in macros:
        loop.user.submit(m)
    loop.run(max_time)
    return [e for e in loop.ctx.events if e[2] == "start"]


def _micro_names(macro, loop) -> list[str]:
    return [b.name for b in macro.build(loop.ctx).children]


EXPECTED = [
    (TakeOff((1, 1, 1)), ["SetMode(takeoff)", "Climb", "SetMode(hover)", "StraightTo", "Hold(1s)"]),
    (
        Land((1, 1, 0.1)),
        [
            "SetMode(free_flight)",
            "PlanPath",
            "FollowPlan",
            "SetMode(hover)",
            "SetMode(landing)",
            "Descend",
            "SetMode(grounded)",
        ],
    ),
    (Hover((1, 1, 1), 2.0), ["SetMode(hover)", "StraightTo", "Hold(2s)"]),
    (MoveTo((2, 2, 1)), ["SetMode(free_flight)", "PlanPath", "FollowPlan", "SetMode(hover)"]),
    (
        MoveCircular((2, 2, 1), 0.5),
        ["SetMode(free_flight)", "PlanPath", "FollowPlan", "Circle", "SetMode(hover)"],
    ),
    (
        Scan(WALL),
        [
            "SetMode(free_flight)",
            "PlanPath",
            "FollowPlan",
            "FaceSurface",
            "SetMode(scan)",
            "Serpentine",
            "SetMode(hover)",
        ],
    ),
    (
        Inspect("valve", (2, 2, 1), 0.0),
        ["SetMode(hover)", "StraightTo", "FaceYaw(0)", "Observe[valve](2s)"],
    ),
    (Brake(), ["SetMode(brake)", "BrakeStop", "SetMode(hover)"]),
    (Approach((3, 2, 1), (1, 0, 0)), ["SetMode(approach)", "ApproachWall", "Hold(1s)"]),
    (Dock((3, 2, 1), (1, 0, 0)), ["SetMode(docking)", "MakeContact", "SetMode(contact)"]),
    (UnDock((1, 0, 0)), ["SetMode(undocking)", "Retreat", "SetMode(hover)"]),
    (Manipulate("panel", (3, 2, 1)), ["SetMode(manipulation)", "ToolPath", "SetMode(contact)"]),
]


def test_every_table_3_4_macro_action_has_its_micro_actions():
    loop = _loop()
    assert {type(m) for m, _ in EXPECTED} == set(TABLE_3_4)
    for macro, names in EXPECTED:
        assert _micro_names(macro, loop) == names, macro.name


def test_takeoff_then_land():
    loop = _loop(start=(1.0, 1.0, 0.1), mode=Mode.GROUNDED)
    _fly(loop, TakeOff((1.5, 1.0, 1.0)), Land((2.0, 2.0, 0.1)))
    assert loop.ps.done and not loop.ps.failed
    modes = [m.value for _, _, m in loop.cm.history]
    assert modes[:2] == ["takeoff", "hover"] and modes[-2:] == ["landing", "grounded"]
    assert np.linalg.norm(loop.vehicle.position - [2.0, 2.0, 0.1]) < 0.05
    assert loop.states[:, 3].max() == pytest.approx(1.0, abs=0.05)


def test_hover_holds_the_pose():
    loop = _loop()
    _fly(loop, Hover((1.3, 1.2, 1.1), 2.0))
    assert loop.ps.done
    assert np.linalg.norm(loop.vehicle.position - [1.3, 1.2, 1.1]) < 0.02
    assert np.linalg.norm(loop.vehicle.velocity) < 0.02


def test_move_to_reaches_the_goal_within_v_max():
    loop = _loop()
    _fly(loop, MoveTo((3.0, 3.0, 1.5), yaw=np.pi / 2))
    assert loop.ps.done
    assert np.linalg.norm(loop.vehicle.position - [3.0, 3.0, 1.5]) < 0.1
    assert np.linalg.norm(loop.states[:, 4:7], axis=1).max() < 0.4 * 1.05  # lag overshoot
    assert loop.ctx.planning_ms and not loop.ctx.replanning_ms


def test_move_circular_stays_on_the_circle():
    loop = _loop()
    _fly(loop, MoveCircular((2.0, 2.0, 1.0), 0.6, turns=1.0, speed=0.3))
    assert loop.ps.done
    t_circle = loop.ctx.started("Circle")[0]
    s = loop.states[loop.states[:, 0] > t_circle + 1.0]
    r = np.linalg.norm(s[:, 1:3] - [2.0, 2.0], axis=1)
    assert np.abs(r - 0.6).max() < 0.08
    angles = np.unwrap(np.arctan2(s[:, 2] - 2.0, s[:, 1] - 2.0))
    assert abs(angles[-1] - angles[0]) > 1.8 * np.pi  # went (almost) all the way round


def test_scan_flies_the_serpentine_facing_the_surface():
    loop = _loop(start=(2.0, 2.0, 1.2))
    _fly(loop, Scan(WALL, standoff=1.0, step=0.25, speed=0.3))
    assert loop.ps.done
    t0 = loop.ctx.started("Serpentine")[0]
    s = loop.states[loop.states[:, 0] >= t0]
    assert np.abs(s[:, 1] - 2.5).max() < 0.05  # constant distance to the plane x = 3.5
    assert s[:, 3].max() > 1.4 and s[:, 3].min() < 1.0  # the three rows, top to bottom
    assert np.abs(s[:, 7]).max() < np.radians(3)  # facing +x, the surface


def test_scan_rows_stay_at_their_heights():
    # Rows 2.5 m long (the inspection wall's): with waypoints only at the row ends, the
    # corner velocities (along the bisector, tilted down) made each long row segment sag
    # 0.3 m below the row, down to the floor at 0.1 m/s (the inspection collision).
    wall = Surface((3.5, 2.0, 1.0), (0, -1, 0), (0, 0, 1), (2.5, 1.0), (-1, 0, 0))
    loop = _loop(start=(2.0, 2.0, 1.5))
    _fly(loop, Scan(wall, standoff=1.0, step=0.25, speed=0.3))
    assert loop.ps.done
    t0 = loop.ctx.started("Serpentine")[0]
    z = loop.states[loop.states[:, 0] >= t0, 3]
    assert z.min() > 0.5 - 0.05 and z.max() < 1.5 + 0.05  # within the rows' band


def test_inspect_observes_from_the_pose_facing_the_object():
    loop = _loop()
    _fly(loop, MoveTo((2.0, 1.5, 1.0)), Inspect("valve", (2.0, 1.5, 1.0), np.radians(120)))
    ((name, where, yaw),) = loop.ctx.notes["observations"]
    assert name == "valve" and np.linalg.norm(where - [2.0, 1.5, 1.0]) < 0.05
    assert abs(yaw - np.radians(120)) < np.radians(2)


def test_brake_stops_a_moving_vehicle_within_the_braking_distance():
    loop = _loop(start=(1.0, 2.0, 1.0))
    loop.vehicle.velocity = np.array([0.4, 0.0, 0.0])
    loop.ts.follow(
        QuinticTrajectory.through([[1, 2, 1], [3.5, 2, 1]], 0.45, start_velocity=[0.4, 0, 0]), 0.0
    )
    loop.cm.switch(Mode.FREE_FLIGHT)
    _fly(loop, Brake(deceleration=1.0))
    assert loop.ps.done and loop.ctx.brakes == 1
    assert np.linalg.norm(loop.vehicle.velocity) < 0.05
    travelled = loop.vehicle.position[0] - 1.0
    assert 0.4**2 / 2 < travelled < 0.25  # v^2 / 2a = 0.08 m plus the lag's delay


def test_approach_dock_manipulate_undock_on_a_wall():
    normal = np.array([1.0, 0.0, 0.0])
    panel = (3.5, 2.0, 1.0)
    loop = _loop(start=(2.5, 2.0, 1.0), walls=[Wall(np.array(panel), normal, 0.25)])
    strokes = [[(0.0, 0.0), (0.0, 0.1)]]
    _fly(
        loop,
        Approach(panel, normal),
        Dock(panel, normal, force=1.0),
        Manipulate("panel", panel, strokes),
        UnDock(normal, distance=0.5),
    )
    assert len(loop.ps.done) == 4 and not loop.ps.failed
    modes = [m.value for _, _, m in loop.cm.history]
    assert modes == [
        "approach",
        "docking",
        "contact",
        "manipulation",
        "contact",
        "undocking",
        "hover",
    ]
    assert loop.ctx.notes["tool_done"] == 1
    t_dock = loop.ctx.started("ToolPath")[0]
    docked = loop.states[np.abs(loop.states[:, 0] - t_dock) < 0.5]
    assert np.allclose(docked[:, 1], 3.25, atol=1e-9)  # pressed onto the panel
    assert loop.vehicle.position[0] == pytest.approx(2.75, abs=0.03)  # undocked 0.5 m back


def test_manipulate_is_refused_before_docking():
    loop = _loop()
    _fly(loop, Manipulate("panel", (3, 2, 1), [[(0, 0), (0, 0.1)]]))
    assert loop.ps.failed and loop.ctx.notes.get("tool_done") is None
    assert loop.cm.mode == Mode.HOVER


@pytest.mark.parametrize("growth", ["box", "cylinder"])
def test_a_scan_route_blocked_after_it_was_made_is_flown_around_the_new_obstacle(growth):
    # The route (serpentine and detours) is made when the scan starts; an obstacle seen
    # before the Serpentine begins blocks the middle row's straight segment (its ends
    # stay free). Before, the Serpentine's free_trajectory refined onto the blocked row
    # ("still leaves the free space after 6 refinements") and the route was flown
    # unchecked into the obstacle until the monitor made it replan.
    from mavcore.mapping import PointCloud

    config = LoopConfig(
        cubes=CubeConfig(cube_size=0.1),
        planner=PlannerConfig(v_max=0.4, growth=growth),
        monitor=MonitorConfig(horizon=2.0),
    )
    loop = ClosedLoop(config, (2.0, 2.0, 1.2), 0.0, None, Mode.HOVER)
    # rows from y = 1.52 to 2.52 (their ends 2 cm clear of the grown obstacle's faces)
    wall = Surface((3.5, 2.02, 1.2), (0, -1, 0), (0, 0, 1), (1.0, 0.5), (-1, 0, 0))
    loop.user.submit(Scan(wall, standoff=1.0, step=0.25, speed=0.3))
    while not loop.ctx.started("FollowPlan"):  # the route is made
        loop.step()
    obstacle = np.array([2.55, 2.05, 1.25])
    pts = np.repeat(obstacle[None].astype(np.float32), 50, axis=0)
    loop.cubes.insert(PointCloud(pts, None, np.zeros(3)), loop.t)
    loop._map_dirty = True
    while not loop.ctx.started("Serpentine"):
        loop.step()
    grid = loop.grid()
    assert grid.obstacles[25, 20, 12]
    traj = loop.ts.pending or loop.ts.trajectory
    # checked (at free_trajectory's quarter cube) and around it: no more the straight row
    assert grid.is_free(traj.sample(traj.times(0.25 * 0.1 / traj.v_max))).all()
    loop.run(120.0)
    assert loop.ps.done and not loop.ps.failed
    assert [e[2] for e in loop.ctx.events if e[1] == "Serpentine"] == ["start", "success"]
    s = loop.states[loop.states[:, 0] >= loop.ctx.started("Serpentine")[0]]
    gap = np.maximum(np.abs(s[:, 1:4] - obstacle) - 0.05, 0.0)
    assert np.all((np.hypot(gap[:, 0], gap[:, 1]) > 0.3) | (gap[:, 2] > 0.08))
