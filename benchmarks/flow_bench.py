"""Numbers of the flow-navigation capability (thesis 2.1-2.3), printed as markdown tables.

    .venv/bin/python benchmarks/flow_bench.py [--camera] [--seeds 3] [--out out/flow_bench]

1. Fig 2.5: closed-form velocity RMSE per (n_s, n_f) and bearing noise.
2. Solver cost versus n_f, dense least squares against the Schur elimination.
3. Corridor (thesis 2.3): clearance, collisions, speeds, completion time, per corridor and
   direction-correction mode, simulated features (several seeds) and, with --camera, the
   camera in the loop (rendered walls + LK; about a minute per run).
4. EuRoC V1_01_easy (real): the rest frames and the IMU terms (2.11)-(2.12).
"""

from __future__ import annotations

import argparse
import time
from collections import Counter
from pathlib import Path

import numpy as np


def table(rows: list[dict], title: str) -> None:
    from mavcore.report import TableData

    print(f"\n### {title}\n")
    print(TableData.from_dicts("flow", title, rows).markdown(title=False), end="")


def fig25(seeds: int) -> None:
    from mavcore.flow.velocity_scenario import VelocityScenarioConfig, run_velocity_scenario

    rows = []
    for sigma in (0.0, 1e-4, 2e-4, 5e-4):
        cfg = VelocityScenarioConfig(seeds=seeds, bearing_noise_rad=sigma)
        if sigma == 0.0:  # exact features, noisy IMU only
            cfg.extra_cases = []
        for r in run_velocity_scenario(cfg):
            s = r.summary()
            rows.append({"bearing noise (rad)": sigma, **s})
    table(
        rows,
        f"Fig 2.5 closed-form velocity ({seeds} x 10 s, T = 10 ms, N = 10, acc 0.02 m/s^2, "
        "gyro 0.002 rad/s)",
    )


def solver_cost() -> None:
    from mavcore.flow.imu_sim import simulate_imu_trajectory, smooth_test_motion
    from mavcore.flow.velocity import solve_velocity, station_terms

    accel, omega = smooth_test_motion(0)
    T, N, n_s, k = 0.01, 10, 3, 200
    tr = simulate_imu_trajectory(3.0, T, accel, omega, v0=np.array([0.5, 0.0, 0.0]))
    R = np.stack([tr.R[k].T @ tr.R[k - j] for j in range(n_s * N + 1)])
    acc = np.stack([tr.acc[k - j] for j in range(1, n_s * N + 1)])
    R_s, a_bar, st = station_terms(R, acc, N, n_s)
    rng = np.random.default_rng(0)
    rows = []
    for n_f in (2, 10, 100, 1000):
        P = tr.p[k] + rng.normal(size=(n_f, 3)) * 4 + np.array([6.0, 0, 0])
        fk = tr.bearings(k, P)[0]
        fs = np.stack([tr.bearings(k - int(s) * N, P)[0] for s in st])
        row = {"n_f": n_f}
        for method in ("dense", "schur"):
            reps = 20 if n_f <= 100 else 3
            t0 = time.perf_counter()
            for _ in range(reps):
                est = solve_velocity(fk, fs, R_s, a_bar, st, N, T, method=method)
            row[f"{method} (ms)"] = 1e3 * (time.perf_counter() - t0) / reps
            row[f"{method} error"] = float(np.abs(est.velocity - tr.velocity_body(k)).max())
        rows.append(row)
    table(rows, "solve_velocity cost, n_s = 3 (one solve, noise-free; includes the checks)")


def corridor(seeds: int, camera: bool, out: Path) -> None:
    from mavcore.flow.corridor import CorridorConfig, run_corridor
    from mavcore.flow.report import write_corridor_outputs

    rows = []
    sensing = ["points"] + (["camera"] if camera else [])
    for mode in sensing:
        for name in ("thesis", "narrow"):
            runs_for_plot = []
            for dc in (True, False):
                metrics = []
                for seed in range(seeds if mode == "points" else 1):
                    cfg = CorridorConfig(corridor=name, sensing=mode, seed=seed)
                    cfg.navigation.direction_correction = dc
                    t0 = time.perf_counter()
                    run = run_corridor(cfg)
                    wall = time.perf_counter() - t0
                    metrics.append({**run.metrics, "wall_s": wall})
                    if seed == 0:
                        runs_for_plot.append(run)
                m = {k: [x[k] for x in metrics] for k in metrics[0]}
                rows.append(
                    {
                        "sensing": mode,
                        "corridor": name,
                        "direction correction": dc,
                        "runs": len(metrics),
                        "completed": sum(m["completed"]),
                        "collisions": sum(m["collisions"]),
                        "min clearance (m)": min(m["min_clearance_m"]),
                        "speed narrow (m/s)": float(np.mean(m["mean_speed_narrow_mps"])),
                        "speed wide (m/s)": float(np.mean(m["mean_speed_wide_mps"])),
                        "time (s)": float(
                            np.mean([t for t in m["completion_time_s"] if t is not None])
                        ),
                        "velocity RMSE (m/s)": float(np.mean(m["velocity_rmse_mps"])),
                        "wall clock (s)": float(np.mean(m["wall_s"])),
                    }
                )
            write_corridor_outputs(runs_for_plot, out / f"{mode}_{name}")
    table(rows, "Corridor scenario (thesis 2.3), v_c = 2.44 m/s, v_m = v_c/4, n_s = n_f = 2")


def euroc() -> None:
    from mavcore.flow.euroc_check import (
        datasheet_accelerometer_noise,
        imu_integration_error,
        rest_velocity,
        static_accelerometer_noise,
        track_frames,
    )
    from mavcore.io.euroc import EurocSequence
    from mavcore.paths import shared_data_dir

    root = shared_data_dir()
    if root is None or not (root / "euroc" / "V1_01_easy").is_dir():
        print("\n(EuRoC V1_01_easy not found: skipped)")
        return
    seq = EurocSequence(root / "euroc" / "V1_01_easy")
    rows = []
    for n in (20, 30):
        for biases in (True, False):
            rows.append(imu_integration_error(seq, n, t_start=5.0, use_biases=biases))
    table(rows, "EuRoC V1_01: IMU terms (2.11)-(2.12) vs ground truth, windows after 5 s")
    tracks = track_frames(seq)
    static = static_accelerometer_noise(seq)
    rows = []
    gt = seq.groundtruth
    for n_f in (2, None):
        for label, sigma in (
            ("datasheet", datasheet_accelerometer_noise(seq)),
            ("static calibration", static),
        ):
            res = rest_velocity(seq, 2, n_f, tracks=tracks, sigma_acc=sigma)
            counts = Counter(r.status for r in res)
            errs, speeds = [], []
            for k, r in enumerate(res, start=2):
                if r.ok:
                    i = int(np.argmin(np.abs(gt.timestamps - seq.cam0.timestamps[k])))
                    v_gt = gt.poses[i, :3, :3].T @ seq.groundtruth_velocity[i]
                    errs.append(np.linalg.norm(r.velocity - v_gt))
                    speeds.append(np.linalg.norm(r.velocity))
            rows.append(
                {
                    "n_f": "all tracked" if n_f is None else n_f,
                    "accelerometer noise": f"{label} ({sigma if sigma else 0.0283:.3f} m/s^2)",
                    "windows": len(res),
                    "unobservable": counts["unobservable"],
                    "degenerate": counts["degenerate"],
                    "negative depth": counts["negative_depth"],
                    "solved": counts["ok"],
                    "max |v| solved (m/s)": max(speeds) if speeds else None,
                    "max |v - v_gt| (m/s)": max(errs) if errs else None,
                }
            )
    table(rows, "EuRoC V1_01: closed form on the 95 real frames at rest (n_s = 2, N = 10)")


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--camera", action="store_true", help="also run the camera in the loop")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--out", type=Path, default=Path("out/flow_bench"))
    parser.add_argument("--only", choices=["fig25", "solver", "corridor", "euroc"], default=None)
    args = parser.parse_args()
    if args.only in (None, "fig25"):
        fig25(max(args.seeds, 5))
    if args.only in (None, "solver"):
        solver_cost()
    if args.only in (None, "corridor"):
        corridor(args.seeds, args.camera, args.out)
    if args.only in (None, "euroc"):
        euroc()


if __name__ == "__main__":
    main()
