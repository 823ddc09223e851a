"""Plan supervisor: preemption by a user task, replanning on a newly seen obstacle without
stopping, teleoperation, the task planner's expansions, the control-mode automaton, and
the Table 3.5 room scenario in closed loop."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.mapping import CubeConfig
from mavcore.planning import MonitorConfig, PlannerConfig
from mavcore.supervisor import (
    Approach,
    ClosedLoop,
    ControlManager,
    Dock,
    HorizonSensor,
    InspectGoal,
    LoopConfig,
    Manipulate,
    ManipulateGoal,
    Mode,
    ModeError,
    MoveTo,
    TakeOff,
    UnDock,
)
from mavcore.supervisor.scenarios import (
    RANDOM_ROOM_GOAL,
    ROOM_TESTS,
    body_collisions,
    box_distance,
    box_surface_cubes,
    random_room_loop,
    run_replan,
)
from py_trees.common import Status


def _loop(sensor=None, start=(0.5, 2.0, 1.0), v_max=0.3) -> ClosedLoop:
    config = LoopConfig(
        cubes=CubeConfig(cube_size=0.1, obstacle_threshold=1, mark_free=False, free_weight=0),
        planner=PlannerConfig(v_max=v_max),
        monitor=MonitorConfig(horizon=1.5, replan_time=0.3),
    )
    return ClosedLoop(config, start, 0.0, sensor, Mode.HOVER)


def test_a_user_task_preempts_the_running_plan():
    loop = _loop()
    loop.ps.submit(MoveTo((3.5, 2.0, 1.0)))
    loop.run(4.0, stop_when_idle=False)
    old_root = loop.ps.root
    assert loop.ps.running_actions() == ["FollowPlan"]
    record = loop.ps.preempt(MoveTo((1.0, 3.5, 1.0)))
    assert record.halted == ["FollowPlan"]
    # every behaviour of the old tree was stopped (none left RUNNING)
    assert all(b.status == Status.INVALID for b in old_root.iterate())
    halted = [e for e in loop.ctx.events if e[2] == "halted"]
    assert [e[1] for e in halted] == ["FollowPlan"]
    # the new plan started in the same tick: its PlanPath ran at the preemption time
    new_starts = [e for e in loop.ctx.events if e[0] == halted[0][0] and e[2] == "start"]
    assert [e[1] for e in new_starts][:2] == ["SetMode(free_flight)", "PlanPath"]
    loop.run(60.0)
    assert np.linalg.norm(loop.vehicle.position - [1.0, 3.5, 1.0]) < 0.1
    assert len(loop.ps.done) == 1  # only the second task completed


def test_a_newly_seen_obstacle_triggers_replanning_without_stopping():
    # a pillar across the straight path, revealed within 1.5 m
    pillar = np.array([[2.4, 1.6, 0.0, 2.6, 2.4, 3.0]])
    loop = _loop(HorizonSensor(box_surface_cubes(pillar, 0.1), horizon=1.2), start=(0.3, 2, 1))
    loop.ps.submit(MoveTo((3.5, 2.0, 1.0)))
    loop.run(60.0)
    assert loop.ps.done and np.linalg.norm(loop.vehicle.position - [3.5, 2.0, 1.0]) < 0.1
    ctx = loop.ctx
    assert len(ctx.replanning_ms) >= 1 and ctx.brakes == 0 and ctx.escapes == 0
    t_replan = [e[0] for e in ctx.events if e[2].startswith("replanned")]
    s = loop.states
    assert t_replan[0] > 3.0  # seen on the way, not from the start
    around = s[(s[:, 0] > t_replan[0] - 1.0) & (s[:, 0] < t_replan[-1] + 1.0)]
    assert np.linalg.norm(around[:, 4:7], axis=1).min() > 0.15  # kept flying
    # the vehicle went round the pillar: never inside its box grown by the half-size
    inside = (np.abs(s[:, 1] - 2.5) < 0.1 + 0.25) & (np.abs(s[:, 2] - 2.0) < 0.4 + 0.25)
    assert not inside.any()
    # the reference stayed continuous through the splices (no jump at a replan)
    ref = np.array(loop.reference_track)
    assert np.linalg.norm(np.diff(ref[:, 1:4], axis=0), axis=1).max() < 0.3 * 0.02 * 1.5


@pytest.mark.parametrize("growth", ["box", "cylinder"])
def test_a_goal_diagonally_clear_of_a_pillar_by_the_vehicle_radius(growth):
    # The one failed run of planning_bench's 100 random room runs (seed 0, run 5): the
    # goal (3.7, 3.7) is 0.424 m diagonally from the corner of the pillar (3.0-3.4,
    # 2.7-3.4), clear of the vehicle's 0.354 m radius, but the box growth blocks its
    # cube once the pillar is seen: "goal is inside a grown obstacle", no path, and the
    # plan supervisor gives the task up after its retries (it neither hangs nor
    # collides). The cylinder growth reaches the goal without a collision.
    rects = [
        (2.4, 0.9, 3.1, 1.3),
        (1.1, 2.3, 1.7, 3.0),
        (0.9, 2.4, 1.4, 2.8),
        (2.3, 2.6, 2.8, 3.0),
        (3.0, 2.7, 3.4, 3.4),
    ]
    loop, boxes = random_room_loop(rects, growth=growth)
    loop.run(120.0)
    assert not body_collisions(box_distance(boxes), loop.states).any()
    if growth == "box":
        assert loop.ps.failed and not loop.ps.done
        assert any(
            "goal [3.7, 3.7, 0.6] is inside a grown obstacle" in e[2] for e in loop.ctx.events
        )
        return
    assert loop.ps.done and not loop.ps.failed
    assert np.linalg.norm(loop.vehicle.position - RANDOM_ROOM_GOAL) < 0.15


@pytest.mark.parametrize(
    ("horizon", "verdict", "brakes", "escapes"),
    [(1.3, "brake", 1, 0), (1.0, "escape", 1, 1)],
)
def test_an_obstacle_seen_too_late_to_replan_makes_the_vehicle_brake_or_escape(
    horizon, verdict, brakes, escapes
):
    # Cruising at 0.95 m/s the monitor needs 0.74 m to stop (0.3 s reaction + v^2 / 2a,
    # a = 1 m/s^2) and 1.02 m to replan in flight. A pillar revealed within 1.3 m of its
    # surface cubes is first seen 0.74 m (along the path) before its grown volume:
    # room to stop, not to replan; revealed within 1.0 m, at 0.39 m: too late to stop.
    pillar = np.array([[2.4, 1.6, 0.0, 2.6, 2.4, 3.0]])
    loop = _loop(HorizonSensor(box_surface_cubes(pillar, 0.1), horizon), (0.3, 2, 1), 1.0)
    loop.ctx.monitor.config.horizon = 3.0
    loop.ps.submit(MoveTo((3.5, 2.0, 1.0)))
    loop.run(60.0)
    ctx = loop.ctx
    assert loop.ps.done and np.linalg.norm(loop.vehicle.position - [3.5, 2.0, 1.0]) < 0.1
    assert (ctx.brakes, ctx.escapes) == (brakes, escapes)
    recover = [e for e in ctx.events if e[1] == "PlanSupervisor"]
    assert [e[2] for e in recover] == [f"recover from {verdict} in MoveTo"]
    # after the recovery the path was planned again from where the vehicle stopped
    t_recover = recover[0][0]
    assert [t for t, a, e in ctx.events if a == "PlanPath" and e == "start"][-1] > t_recover
    stopped = loop.states[loop.states[:, 0] > t_recover]
    assert np.linalg.norm(stopped[:, 4:7], axis=1).min() < 0.05
    assert not body_collisions(box_distance(pillar), loop.states).any()


def test_teleoperation_takes_over_and_autonomy_replans_the_task():
    loop = _loop()
    loop.ps.submit(MoveTo((3.0, 2.0, 1.0)))
    loop.run(3.0, stop_when_idle=False)
    loop.user.teleoperate(True, velocity=(0.0, 0.2, 0.0))
    loop.run(6.0, stop_when_idle=False)
    assert loop.cm.mode == Mode.TELEOP and loop.ps.running_actions() == []
    y_teleop = loop.vehicle.position[1]
    assert y_teleop > 2.4  # the operator moved it sideways
    loop.user.teleoperate(False)
    loop.run(60.0)
    assert loop.ps.done and np.linalg.norm(loop.vehicle.position - [3.0, 2.0, 1.0]) < 0.1
    assert [m for _, _, m in loop.cm.history].count(Mode.TELEOP) == 1


def test_task_planner_expansions():
    loop = _loop()
    tp, ctx = loop.ps.tp, loop.ctx
    manip = tp.expand(ManipulateGoal((1.5, 1.8, 0.5), (0, 1, 0)), ctx)
    assert [type(m) for m in manip] == [MoveTo, Approach, Dock, Manipulate, UnDock]
    assert np.allclose(manip[0].pos, (1.5, 0.8, 0.5))  # 0.6 m before the approach point
    ctx.cm.mode = Mode.GROUNDED
    inspect = tp.expand(InspectGoal((2.0, 2.0, 1.0), 0.0), ctx)
    assert [m.name for m in inspect] == ["TakeOff", "MoveTo", "Inspect"]
    assert tp.expand(TakeOff((1, 1, 1)), ctx)[0].name == "TakeOff"


def test_control_manager_refuses_unguarded_switches():
    cm = ControlManager(Mode.GROUNDED)
    with pytest.raises(ModeError, match="grounded to free_flight"):
        cm.switch(Mode.FREE_FLIGHT)
    cm.switch(Mode.TAKEOFF)
    cm.switch(Mode.HOVER)
    with pytest.raises(ModeError):
        cm.switch(Mode.MANIPULATION)  # only from contact
    cm.switch(Mode.TELEOP)  # the operator may always take over
    with pytest.raises(ModeError):
        cm.switch(Mode.FREE_FLIGHT)
    cm.switch(Mode.HOVER)
    assert [(a.value, b.value) for _, a, b in cm.history][-2:] == [
        ("hover", "teleop"),
        ("teleop", "hover"),
    ]


@pytest.mark.parametrize("test", [1, 2])
def test_room_tests_replan_around_the_hidden_obstacle_without_collision(test):
    r = run_replan(test, seed=0)
    assert r.success and r.collisions == 0
    assert r.replans >= 1 and r.brakes == 0 and r.escapes == 0
    assert len(r.planning_ms) == 1
    # the obstacle was hidden at the start: the first plan is the straight segment
    start, target = (np.array(ROOM_TESTS[test][k]) for k in ("start", "target"))
    first = r.planned[0]
    along = (target - start) / np.linalg.norm(target - start)
    off = (first - start) - np.outer((first - start) @ along, along)
    assert np.linalg.norm(off, axis=1).max() < 0.02
    # seed 0: 0.447 m (Test 1), 0.500 m (Test 2: the floor), centre to the nearest surface
    assert r.min_clearance_m > 0.4
