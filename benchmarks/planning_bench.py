"""Planning benchmark (issue 14, thesis 3.5-3.6): planning and replanning times in the
room and the 100 m world, quintic fitting, path length against the grid optimum,
collisions / clearance over random-obstacle runs, preemption latency.

    .venv/bin/python benchmarks/planning_bench.py [--trials 30] [--runs 100] [--out DIR]

Times are CPU time of the calling thread (``time.thread_time``: the C++ planner runs in
it), so other processes on this shared machine inflate them less than wall-clock; the
wall-clock p95 is printed beside. The targets are the issue's: T_p p95 <= 10 ms in the
room and <= 50 ms at 100 m; T_r p95 <= 20 ms / 50 ms; 50-waypoint quintics <= 1 ms; path
length within 10 % of the grid optimum; 0 collisions and clearance >= 0.25 m in 100
random-obstacle runs; a new plan <= 50 ms after a user task.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
from mavcore.planning import (
    GridPlanner,
    PathPlanner,
    PlannerConfig,
    PlanningError,
    PlanningGrid,
    QuinticTrajectory,
    SamplingPlanner,
)
from rich.console import Console
from rich.progress import track


def _timed(fn, *args):
    c0, w0 = time.thread_time(), time.perf_counter()
    out = fn(*args)
    return out, 1e3 * (time.thread_time() - c0), 1e3 * (time.perf_counter() - w0)


def room_world(rng, n_pillars=4):
    """4 x 4 x 2 m flight box at 10 cm, random pillars (boxes lo_x, lo_y, hi_x, hi_y)."""
    mask = np.zeros((40, 40, 20), bool)
    boxes = []
    for _ in range(n_pillars):
        c = rng.uniform(0.8, 3.2, 2)
        h = rng.uniform(0.1, 0.35, 2)
        lo, hi = np.floor((c - h) / 0.1).astype(int), np.ceil((c + h) / 0.1).astype(int)
        mask[lo[0] : hi[0], lo[1] : hi[1], :] = True
        boxes.append((*(lo * 0.1), *(hi * 0.1)))
    return mask, boxes


def wide_world(rng, n=9):
    from mavcore.supervisor.scenarios import wide_area_obstacles

    boxes = wide_area_obstacles(n, int(rng.integers(1 << 30)))
    mask = np.zeros((100, 100, 50), bool)
    for b in boxes:
        lo, hi = np.floor(b[:3]).astype(int), np.ceil(b[3:]).astype(int)
        mask[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]] = True
    return mask, boxes


def p(values, q):
    return float(np.percentile(values, q)) if len(values) else float("nan")


def planning_times(trials: int, rng) -> list[list]:
    rows = []
    worlds = {
        "room 4x4x2 m, 10 cm": (room_world, 0.1, ((0.3, 0.3, 0.5), (3.7, 3.7, 0.75))),
        "wide 100x100x50 m, 1 m": (wide_world, 1.0, ((5, 5, 5), (90, 90, 5))),
    }
    for world, (make, cs, (start, goal)) in worlds.items():
        stats = {
            k: []
            for k in (
                "dstar",
                "dstar_wall",
                "rrt",
                "pipe",
                "rep",
                "fresh_rep",
                "len_ratio",
                "traj_ratio",
                "rrt_ratio",
                "exp",
                "rep_exp",
                "eps",
                "eps_exp",
                "eps_ratio",
            )
        }
        for _ in track(range(trials), description=world[:12]):
            mask, _ = make(rng)
            grid = PlanningGrid.from_mask(mask, (0, 0, 0), cs)
            if not grid.is_free(np.array([start, goal])).all():
                continue
            gp = GridPlanner()
            try:
                path, cpu, wall = _timed(gp.plan, grid, start, goal)
            except Exception:
                continue
            stats["dstar"].append(cpu)
            stats["dstar_wall"].append(wall)
            stats["len_ratio"].append(path.length / path.grid_cost_m)
            stats["exp"].append(path.expansions)
            # bounded-suboptimal keys (PlannerConfig.epsilon, AD*): against the optimum
            epath, cpu_e, _ = _timed(GridPlanner(1.1).plan, grid, start, goal)
            stats["eps"].append(cpu_e)
            stats["eps_exp"].append(epath.expansions)
            stats["eps_ratio"].append(epath.length / path.grid_cost_m)
            try:
                rpath, cpu_r, _ = _timed(SamplingPlanner(2.0, 0).plan, grid, start, goal)
                stats["rrt"].append(cpu_r)
                stats["rrt_ratio"].append(rpath.length / path.grid_cost_m)
            except Exception:
                pass
            pipe = PathPlanner(PlannerConfig(v_max=0.5))
            plan, cpu_p, _ = _timed(pipe.plan, grid, start, goal)
            stats["pipe"].append(cpu_p)
            stats["traj_ratio"].append(plan.trajectory.length() / path.grid_cost_m)
            # replanning: an obstacle appears on the path one third along it, the start
            # has moved along it; incremental repair vs a fresh search
            wp = path.waypoints
            k = len(wp) // 3
            a = wp[0] + (wp[-1] - wp[0]) * 0.35
            ci = grid.cell_of(a)[0]
            new_mask = mask.copy()
            r = 3 if cs < 0.5 else 4
            new_mask[ci[0] - r : ci[0] + r, ci[1] - r : ci[1] + r, :] = True
            grid2 = PlanningGrid.from_mask(new_mask, (0, 0, 0), cs)
            moved = wp[0] + (wp[min(k, len(wp) - 1)] - wp[0]) * 0.2
            if not grid2.is_free(moved[None])[0]:
                continue
            try:
                inc, cpu_inc, _ = _timed(gp.plan, grid2, moved, goal)
                _, cpu_fr, _ = _timed(GridPlanner().plan, grid2, moved, goal)
            except Exception:
                continue
            stats["rep"].append(cpu_inc)
            stats["rep_exp"].append(inc.expansions)
            stats["fresh_rep"].append(cpu_fr)
        quantities = [  # (label, stats key, max in the last column)
            ("D* Lite plan, expansions", "exp", False),
            ("D* Lite plan, epsilon 1.1 (ms)", "eps", False),
            ("D* Lite plan, epsilon 1.1, expansions", "eps_exp", False),
            ("D* Lite epsilon 1.1 shortcut length / grid optimum", "eps_ratio", True),
            ("RRT-Connect + simplify (ms)", "rrt", False),
            ("path + quintic, D* Lite (ms)", "pipe", False),
            ("replan, incremental D* Lite (ms)", "rep", False),
            ("replan, incremental D* Lite, expansions", "rep_exp", False),
            ("replan, fresh D* Lite (ms)", "fresh_rep", False),
            ("D* Lite shortcut length / grid optimum", "len_ratio", False),
            ("quintic trajectory length / grid optimum", "traj_ratio", False),
            ("RRT-Connect length / grid optimum", "rrt_ratio", False),
        ]
        rows.append(
            [
                world,
                "D* Lite plan (ms)",
                p(stats["dstar"], 50),
                p(stats["dstar"], 95),
                p(stats["dstar_wall"], 95),
            ]
        )
        rows += [
            [
                world,
                label,
                p(stats[k], 50),
                p(stats[k], 95),
                max(stats[k], default=None) if m else None,
            ]
            for label, k, m in quantities
        ]
    return rows


def quintic_times(rng) -> list[list]:
    rows = []
    for n in (10, 50):
        P = np.cumsum(rng.uniform(-1, 1, (n, 3)), axis=0)
        times = [_timed(QuinticTrajectory.through, P, 0.5, 0.1)[1] for _ in range(200)]
        rows.append(["-", f"quintic through {n} waypoints (ms)", p(times, 50), p(times, 95), None])
    return rows


def random_obstacle_runs(runs: int, rng) -> tuple[list[list], dict]:
    """Closed loop in the room: MoveTo across it through random pillars that the vehicle
    discovers within 1.5 m (known-map horizon sensor: no rendering, so 100 runs are
    affordable)."""
    from mavcore.supervisor import ClosedLoop, Mode, MoveTo
    from mavcore.supervisor.scenarios import (
        RANDOM_ROOM_GOAL,
        RANDOM_ROOM_START,
        body_collisions,
        box_distance,
        random_room_loop,
    )

    res = {
        "success": 0,
        "impossible": 0,  # no path even on the whole map known at once
        "impossible_failed": 0,  # ... and the task failed, as it must
        "collisions": 0,
        "clearance": [],
        "replans": [],
        "replan_ms": [],
        "plan_ms": [],
        "preempt_ms": [],
        "length_ratio": [],
        "shortcut_ratio": [],
    }
    for i in track(range(runs), description="random runs"):
        mask, rects = room_world(rng, n_pillars=int(rng.integers(3, 7)))
        loop, boxes = random_room_loop(rects)
        start, goal = RANDOM_ROOM_START, RANDOM_ROOM_GOAL
        loop.run(120.0)
        ok = bool(loop.ps.done) and np.linalg.norm(loop.vehicle.position - goal) < 0.15
        try:  # the shortest path on the whole map, known at once (grown as the loop's)
            best = GridPlanner().plan(PlanningGrid.from_mask(mask, (0, 0, 0), 0.1), start, goal)
        except PlanningError:  # an impossible world: a pillar within the vehicle's size
            best = None  # of the start or goal, or closing the way
            res["impossible"] += 1
            res["impossible_failed"] += bool(loop.ps.failed) and not ok
        dist = box_distance(boxes)
        hit = body_collisions(dist, loop.states)
        res["success"] += ok
        res["collisions"] += int(hit.any())
        res["clearance"].append(float(dist(loop.states[::5, 1:4]).min()))
        res["replans"].append(len(loop.ctx.replanning_ms))
        res["replan_ms"] += loop.ctx.replanning_ms
        res["plan_ms"] += loop.ctx.planning_ms
        if ok and best is not None:  # executed length against the shortest path
            res["length_ratio"].append(loop.path_length() / best.grid_cost_m)
            res["shortcut_ratio"].append(loop.path_length() / best.length)
        if i < 20:  # preemption latency: a new task half way
            loop2 = ClosedLoop(loop.config, start, np.pi / 4, None, Mode.HOVER)
            loop2.ps.submit(MoveTo(goal))
            loop2.run(3.0, stop_when_idle=False)
            res["preempt_ms"].append(loop2.ps.preempt(MoveTo((3.7, 0.3, 0.6))).latency_ms)
    rows = [
        [
            "random room runs",
            "successes / possible runs",
            res["success"],
            runs - res["impossible"],
            None,
        ],
        [
            "random room runs",
            "impossible worlds (no path on the known map): task failed / worlds",
            res["impossible_failed"],
            res["impossible"],
            None,
        ],
        ["random room runs", "runs with a collision", res["collisions"], runs, None],
        [
            "random room runs",
            "min clearance, centre to surface (m)",
            min(res["clearance"]),
            p(res["clearance"], 50),
            None,
        ],
        [
            "random room runs",
            "replans per run (mean, max)",
            float(np.mean(res["replans"])),
            float(np.max(res["replans"])),
            None,
        ],
        [
            "random room runs",
            "executed length / grid optimum on the known map (p50 / p95)",
            p(res["length_ratio"], 50),
            p(res["length_ratio"], 95),
            max(res["length_ratio"], default=None),
        ],
        [
            "random room runs",
            "executed length / shortcut grid optimum (p50 / p95)",
            p(res["shortcut_ratio"], 50),
            p(res["shortcut_ratio"], 95),
            max(res["shortcut_ratio"], default=None),
        ],
        [
            "random room runs",
            "closed-loop T_p wall (ms, p50 / p95)",
            p(res["plan_ms"], 50),
            p(res["plan_ms"], 95),
            None,
        ],
        [
            "random room runs",
            "closed-loop T_r wall (ms, p50 / p95)",
            p(res["replan_ms"], 50),
            p(res["replan_ms"], 95),
            None,
        ],
        [
            "random room runs",
            "user task -> new plan started (ms, p50 / p95)",
            p(res["preempt_ms"], 50),
            p(res["preempt_ms"], 95),
            None,
        ],
    ]
    return rows, res


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=30, help="random worlds per size")
    parser.add_argument("--runs", type=int, default=100, help="closed-loop random runs")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="write planning_bench.md here")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    rows = planning_times(args.trials, rng) + quintic_times(rng)
    loop_rows, _ = random_obstacle_runs(args.runs, rng)
    rows += loop_rows

    def fmt(v):
        if v is None or (isinstance(v, float) and np.isnan(v)):
            return "-"
        return f"{v:.3f}" if isinstance(v, float) else str(v)

    lines = [
        f"planning benchmark, {os.cpu_count()} cores, load average "
        f"{os.getloadavg()[0]:.1f} at the end (CPU ms of the calling thread)",
        "",
        "| world | quantity | p50 / value | p95 / of | wall p95 / max |",
        "|---|---|---|---|---|",
    ] + [f"| {' | '.join(fmt(v) for v in r)} |" for r in rows]
    text = "\n".join(lines)
    Console().print(text)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "planning_bench.md").write_text(text + "\n")


if __name__ == "__main__":
    main()
