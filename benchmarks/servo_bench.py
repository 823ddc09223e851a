"""Speed and accuracy of the servo capability (mavcore.servo).

    .venv/bin/python benchmarks/servo_bench.py [--frames 200] [--skip-sweep]

Prints markdown tables:
1. the C++ ViSP cylinder tracker on synth-rendered 320x240 frames along the swoop
   (per-frame time, rate against the 65 Hz of thesis 2.8, edge error against the exact
   tangent-point projection) for two backgrounds;
2. the planner: closed-form minimum snap against the OSQP version with an attitude limit;
3. the closed loop (swoop, hover, moving target; geometric and tracker measurement):
   image / Cartesian RMSE and peak pitch;
4. a delay x noise sweep: where the IBVS loop stops converging.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from mavcore.report import TableData
from mavcore.servo import (
    CylinderGeometry,
    CylinderTracker,
    PlanarQuadrotor,
    PlanLimits,
    plan_image_trajectory,
)
from mavcore.servo.camera_sim import CylinderCamera
from mavcore.servo.flatness import flat_to_inputs
from mavcore.servo.scenarios import ServoScenarioConfig, robustness_sweep, run_scenario


def print_table(header: list[str], rows: list[list[str]]) -> None:
    print(TableData("servo", "", header, rows).markdown(title=False), end="")


def tracker_table(frames: int) -> None:
    geom, veh = CylinderGeometry(), PlanarQuadrotor()
    traj = plan_image_trajectory(
        geom, veh, [(-0.25, 1.6), (0.0, 0.6), (0.25, 1.6)], [0.0, 2.0, 4.0]
    )
    ts = np.linspace(0, 4, frames)
    flat = flat_to_inputs(geom, veh, traj.derivatives(ts))
    header = ["background", "frames", "lost", "edge RMSE [px]", "edge max [px]", "track [ms]"]
    header += ["rate [Hz]", "render [ms]"]
    rows = []
    for background in ("hubble_deep_field", "grass"):
        cam = CylinderCamera(geom, background_texture=background, noise_levels=2.0)
        images = []
        t0 = time.perf_counter()
        for r, th in zip(flat.r, flat.theta):
            images.append(cam.render(r, th))
        render_ms = 1e3 * (time.perf_counter() - t0) / frames
        tracker = CylinderTracker(cam.camera)
        errs, lost, elapsed = [], 0, []
        for img, r, th in zip(images, flat.r, flat.theta):
            t1 = time.perf_counter()
            e = tracker.track(img)
            elapsed.append(time.perf_counter() - t1)
            if not e.ok:
                lost += 1
                continue
            errs.append(np.abs(e.u - cam.true_edges_px(r, th)))
        err = np.array(errs)
        ms = 1e3 * np.mean(elapsed)
        rows.append(
            [background, str(frames), str(lost), f"{np.sqrt(np.mean(err**2)):.3f}"]
            + [f"{err.max():.3f}", f"{ms:.2f}", f"{1e3 / ms:.0f}", f"{render_ms:.1f}"]
        )
    print_table(header, rows)


def planner_table() -> None:
    geom, veh = CylinderGeometry(), PlanarQuadrotor()
    wp, times = [(-0.25, 1.6), (0.0, 0.6), (0.25, 1.6)], [0.0, 2.0, 4.0]
    ts = np.linspace(0, 4, 2001)
    header = ["planner", "time [ms]", "snap cost", "peak pitch [deg]", "max abs(v)"]
    header += ["visibility bound"]
    rows = []
    free = plan_image_trajectory(geom, veh, wp, times)
    free_pitch = np.degrees(np.abs(flat_to_inputs(geom, veh, free.derivatives(ts)).theta).max())
    for label, limits in (
        ("closed form (KKT), equalities only", None),
        (
            f"OSQP, pitch <= {0.8 * free_pitch:.2f} deg",
            PlanLimits(max_pitch=np.radians(0.8 * free_pitch)),
        ),
        (
            f"OSQP, pitch <= {0.8 * free_pitch:.2f} deg + half FOV 14 deg",
            PlanLimits(max_pitch=np.radians(0.8 * free_pitch), half_fov=np.radians(14.0)),
        ),
    ):
        n = 20 if limits is None else 3
        t0 = time.perf_counter()
        for _ in range(n):
            traj = plan_image_trajectory(geom, veh, wp, times, limits)
        ms = 1e3 * (time.perf_counter() - t0) / n
        d = traj.derivatives(ts)
        pitch = np.degrees(np.abs(flat_to_inputs(geom, veh, d).theta).max())
        # tan(half FOV - max pitch); the swoop's extreme |v| is at its waypoints, so a bound
        # above them cannot be active (tests/servo/test_minsnap.py tests an active one).
        bound = (
            "-"
            if limits is None or limits.half_fov is None
            else f"{np.tan(limits.half_fov - (limits.max_pitch or 0.0)):.4f}"
        )
        rows.append(
            [label, f"{ms:.1f}", f"{traj.snap_cost():.4g}", f"{pitch:.2f}"]
            + [f"{np.abs(d[:, 0]).max():.4f}", bound]
        )
    print_table(header, rows)


def closed_loop_table() -> None:
    header = ["scenario", "measurement", "converged", "image RMSE", "x RMSE [m]", "z RMSE [m]"]
    header += ["vision pos. RMSE [m]", "peak pitch [deg]"]
    rows = []
    for name in ("swoop", "hover", "moving-target"):
        for tracker in (False, True):
            cfg = ServoScenarioConfig(tracker=tracker)
            m = run_scenario(name, cfg).metrics
            measurement = "ViSP tracker on rendered images" if tracker else "exact geometry"
            rows.append(
                [name, measurement, str(m["converged"]), f"{m['image_rmse']:.2e}"]
                + [f"{m['x_rmse']:.4f}", f"{m['z_rmse']:.4f}"]
                + [f"{m['vision_position_rmse']:.4f}", f"{m['peak_pitch_deg']:.1f}"]
            )
    print_table(header, rows)


def sweep_table() -> None:
    delays = [0.0, 0.01, 0.02, 0.04, 0.06, 0.08, 0.1, 0.15]
    noises = [0.0, 3e-4, 1e-3, 2e-3, 3e-3]
    results = robustness_sweep(ServoScenarioConfig(), delays, noises, "swoop")
    rows = []
    for d in delays:
        cells = [
            f"yes ({r['image_rmse']:.1e})" if r["converged"] else "**no**"
            for r in results
            if r["delay_ms"] == 1e3 * d
        ]
        rows.append([f"{1e3 * d:g}", *cells])
    print_table(["delay [ms]"] + [f"noise {n:g}" for n in noises], rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--skip-sweep", action="store_true")
    args = parser.parse_args()
    print("## Cylinder tracker (swoop poses, 320x240, 2 grey levels of noise)\n")
    tracker_table(args.frames)
    print("\n## Planner (swoop, 2 x 2 s, degree 9)\n")
    planner_table()
    print(
        "\n## Closed loop (vision 65 Hz, attitude 1 kHz, initial image error 0.1; "
        "RMSEs after the first 1.5 s)\n"
    )
    closed_loop_table()
    if not args.skip_sweep:
        print("\n## Swoop: delay x noise (noise = std of calibrated edge coordinates)\n")
        sweep_table()


if __name__ == "__main__":
    main()
