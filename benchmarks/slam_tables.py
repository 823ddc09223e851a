"""Thesis Tables 3.1 and 3.2 for mavcore's RGB-D keyframe SLAM, with speed and memory.

Runs every mode (mono, depth-first-frame, depth-every-frame, rgbd) over the generated
presets with Kinect noise (xyz, floor, mav), the noise-free xyz, and the real EuRoC
V1_01 frames, plus Open3D's RGB-D odometry on the RGB-D sequences, and prints:

- Table 3.1: RMSE of the translational RPE over 1 s (m/s), RGB only (mono, scale as
  estimated) against RGB+Depth (depth-every-frame), and the reduction;
- Table 3.2: RMSE of the ATE (m), depth from the first frame only, every frame, rgbd
  (depth in tracking and BA) and Open3D, with the every-frame reduction;
- speed and memory: tracking time per frame (median; wall and tracking-thread CPU),
  whole-process frames/s (PNG decoding to trajectory; wall and per CPU-second over all
  threads) and peak resident memory. Each run is a separate process, so its peak memory
  is its own.

    .venv/bin/python benchmarks/slam_tables.py [--frames 300] [--out results.md]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

MODES = ("mono", "depth-first-frame", "depth-every-frame", "rgbd")
PRESETS = (("xyz", True), ("floor", True), ("mav", True), ("xyz", False))


def generated(preset: str, noise: bool, frames: int) -> Path:
    """A generated sequence in the cache (rendered once; keyed by the recipe's and the
    generator's hash, so a changed preset renders anew; shared with mavcore reproduce)."""
    from mavcore.synth import SynthConfig, cached_sequence

    config = SynthConfig(preset=preset, seed=0, n_frames=frames)
    return cached_sequence(config if noise else config.without_noise(), progress=True)


def peak_mb() -> float:
    """This process's peak resident memory (VmHWM; unlike ru_maxrss it is not
    inherited from the parent that forked the worker)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return float(line.split()[1]) / 1024.0
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def worker(seq_path: str, mode: str, detector: str) -> dict:
    """One SLAM run (in its own process)."""
    from mavcore.eval import ate, rpe
    from mavcore.io.sequence import open_sequence
    from mavcore.slam import SlamConfig
    from mavcore.slam.report import tracking_summary
    from mavcore.slam.run import run_slam

    seq = open_sequence(seq_path)
    config = SlamConfig(mode=mode)
    config.tracker.detector = detector
    cpu0 = time.process_time()
    run = run_slam(seq, config, progress=False)
    cpu = time.process_time() - cpu0
    wall_ms = run.tracking_ms()
    cpu_ms = np.array([e.timings["cpu_ms"] for e in run.estimates])
    out = {
        "frames": len(run.estimates),
        "ok": run.count("ok"),
        "lost": run.count("lost"),
        "fps_wall": run.frames_per_second,
        "fps_cpu": len(run.estimates) / cpu,
        "track_ms_wall": float(np.median(wall_ms)),
        "track_ms_cpu": float(np.median(cpu_ms)),
        "peak_mb": peak_mb(),
        "keyframes": len(run.slam.keyframes()),
    }
    summary = tracking_summary(run.estimates)
    out["lost_episodes"] = summary["lost_episodes"]
    out["longest_lost"] = summary["longest_lost_frames"]
    traj = run.trajectory
    if seq.groundtruth is not None and len(traj) > 10:
        mono = mode == "mono"
        errors = ate(seq.groundtruth, traj, align="sim3" if mono else "se3")
        out["ate"], out["ate_max"] = errors.rmse, errors.max
        out["rpe_frame"] = rpe(seq.groundtruth, traj, 1, "frames").rmse
        out["rpe_1s"] = rpe(seq.groundtruth, traj, 1.0, "seconds").rmse
        out["rpe_1s_sim3"] = rpe(seq.groundtruth, traj, 1.0, "seconds", scale_align=True).rmse
        # Drift: displacement from the first tracked frame, estimate against truth.
        gt = seq.groundtruth.interpolate(traj.timestamps)
        d_est = np.linalg.inv(traj.poses[0]) @ traj.poses
        d_gt = np.linalg.inv(gt[0]) @ gt
        out["drift_max"] = float(np.max(np.linalg.norm(d_est[:, :3, 3] - d_gt[:, :3, 3], axis=1)))
    return out


def decode_ms(seq_path: Path, frames: int = 60) -> float:
    """CPU ms per frame to decode a frame (RGB and depth PNG) as the SLAM run does:
    the share of the whole-process time that no SLAM change can remove."""
    from mavcore.io.sequence import open_sequence

    seq = open_sequence(seq_path)
    n = min(frames, len(seq))
    cpu0 = time.process_time()
    for i in range(n):
        seq.load(i)
    return (time.process_time() - cpu0) / n * 1e3


def open3d_worker(seq_path: str) -> dict:
    """Open3D's frame-to-frame RGB-D odometry (hybrid term), poses chained."""
    import open3d as o3d
    from mavcore.eval import ate
    from mavcore.io.sequence import open_sequence, prefetch
    from mavcore.io.trajectory import Trajectory

    seq = open_sequence(seq_path)
    cam = seq.camera
    intr = o3d.camera.PinholeCameraIntrinsic(cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy)
    option = o3d.pipelines.odometry.OdometryOption()
    jac = o3d.pipelines.odometry.RGBDOdometryJacobianFromHybridTerm()
    T = np.eye(4)
    poses, stamps, failures = [], [], 0
    prev = None
    start, cpu0 = time.perf_counter(), time.process_time()
    for t, image, depth in prefetch(seq):
        color = np.dstack([image] * 3) if image.ndim == 2 else image
        rgbd = o3d.geometry.RGBDImage.create_from_color_and_depth(
            o3d.geometry.Image(np.ascontiguousarray(color)),
            o3d.geometry.Image(np.ascontiguousarray(depth)),
            depth_scale=1.0,
            depth_trunc=8.0,
            convert_rgb_to_intensity=True,
        )
        if prev is not None:
            ok, T_prev_cur, _ = o3d.pipelines.odometry.compute_rgbd_odometry(
                rgbd, prev, intr, np.eye(4), jac, option
            )
            # compute_rgbd_odometry(source, target) maps source (current) into target (previous).
            if ok:
                T = T @ T_prev_cur
            else:
                failures += 1
        prev = rgbd
        poses.append(T.copy())
        stamps.append(t)
    wall = time.perf_counter() - start
    cpu = time.process_time() - cpu0
    traj = Trajectory(np.array(stamps), np.array(poses))
    out = {
        "frames": len(stamps),
        "failures": failures,
        "fps_wall": len(stamps) / wall,
        "fps_cpu": len(stamps) / cpu,
        "peak_mb": peak_mb(),
    }
    if seq.groundtruth is not None:
        out["ate"] = ate(seq.groundtruth, traj, align="se3").rmse
    return out


def spawn(*args: str) -> dict:
    res = subprocess.run(
        [sys.executable, __file__, "--worker", *args], capture_output=True, text=True, check=False
    )
    if res.returncode != 0:
        return {"error": res.stderr.strip().splitlines()[-1] if res.stderr.strip() else "failed"}
    return json.loads(res.stdout.strip().splitlines()[-1])


def fmt(value, digits: int = 4) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--frames", type=int, default=300, help="frames per generated sequence")
    parser.add_argument("--detector", default="agast", choices=("agast", "fast"))
    parser.add_argument("--no-open3d", action="store_true")
    parser.add_argument("--no-euroc", action="store_true")
    parser.add_argument(
        "--real-runs", type=int, default=5, help="runs of the default mode on real 7-Scenes"
    )
    parser.add_argument(
        "--real-only", action="store_true", help="only the 7-Scenes runs (no Tables 3.1-3.2)"
    )
    parser.add_argument("--out", type=Path, help="also write the tables (markdown) here")
    parser.add_argument("--worker", nargs="+", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        if args.worker[0] == "open3d":
            result = open3d_worker(args.worker[1])
        else:
            result = worker(args.worker[0], args.worker[1], args.worker[2])
        print(json.dumps(result))
        return

    from mavcore.paths import shared_data_dir
    from mavcore.report import TableData, progress_bar

    sequences: list[tuple[str, Path, bool]] = []
    for preset, noise in () if args.real_only else PRESETS:
        name = f"{preset} ({'Kinect noise' if noise else 'exact'})"
        sequences.append((name, generated(preset, noise, args.frames), True))
    data = shared_data_dir()
    if (
        not (args.no_euroc or args.real_only)
        and data is not None
        and (data / "euroc" / "V1_01_easy").is_dir()
    ):
        sequences.append(("EuRoC V1_01 (real, SGBM depth)", data / "euroc" / "V1_01_easy", False))

    results: dict[tuple[str, str], dict] = {}
    jobs = [(n, p, m) for n, p, _ in sequences for m in MODES]
    if not args.no_open3d:
        jobs += [(n, p, "open3d") for n, p, rgbd in sequences if rgbd]
    # The real hand-held Kinect: the default mode (rgbd, asynchronous mapper, as a user
    # runs it) several times, for the spread, and Open3D once (it is deterministic).
    kitchen = None if data is None else data / "7scenes" / "redkitchen_frames_000-499"
    real_name = "7-Scenes redkitchen 0-499 (real Kinect)"
    if kitchen is not None and kitchen.is_dir() and args.real_runs > 0:
        jobs += [(real_name, kitchen, f"rgbd#{k + 1}") for k in range(args.real_runs)]
        if not args.no_open3d:
            jobs.append((real_name, kitchen, "open3d"))
    with progress_bar() as progress:
        task = progress.add_task("SLAM runs", total=len(jobs))
        for name, path, mode in jobs:
            progress.update(task, description=f"{name} [{mode}]")
            if mode == "open3d":
                results[(name, mode)] = spawn("open3d", str(path))
            else:
                slam_mode = mode.split("#")[0]
                results[(name, mode)] = spawn(str(path), slam_mode, args.detector)
            progress.advance(task)

    lines: list[str] = []
    get = lambda n, m, k: results.get((n, m), {}).get(k)  # noqa: E731
    lines += [
        "",
        f"Table 3.1 - RMSE of the translational RPE over 1 s (m/s); detector {args.detector}",
        "",
    ]
    header = ["sequence", "RGB (mono)", "RGB (mono, Sim3-scaled)", "RGB+Depth (every frame)"]
    rows = []
    reductions = []
    for name, _, _ in sequences:
        mono, depth = get(name, "mono", "rpe_1s"), get(name, "depth-every-frame", "rpe_1s")
        red = None if not mono or depth is None else 100 * (1 - depth / mono)
        if red is not None:
            reductions.append(red)
        sim3 = get(name, "mono", "rpe_1s_sim3")
        rows.append([name, fmt(mono), fmt(sim3), fmt(depth), f"{fmt(red, 0)}%"])
    rows.append(
        ["avg. reduction", "", "", "", f"{fmt(np.mean(reductions) if reductions else None, 0)}%"]
    )
    lines.append(
        TableData("table3_1", "", [*header, "reduction"], rows).markdown(title=False).rstrip()
    )

    lines += ["", "Table 3.2 - RMSE of the ATE (m; SE(3)-aligned; mono Sim(3))", ""]
    header = ["sequence", "RGB+D 1st frame", "RGB+D every frame", "rgbd", "mono (Sim3)"]
    header += ["Open3D RGB-D odometry", "every-frame reduction"]
    rows = []
    reductions = []
    for name, _, _ in sequences:
        first, every = get(name, "depth-first-frame", "ate"), get(name, "depth-every-frame", "ate")
        red = None if not first or every is None else 100 * (1 - every / first)
        if red is not None:
            reductions.append(red)
        others = [fmt(get(name, m, "ate")) for m in ("rgbd", "mono", "open3d")]
        rows.append([name, fmt(first), fmt(every), *others, f"{fmt(red, 0)}%"])
    average = fmt(np.mean(reductions) if reductions else None, 0)
    rows.append(["avg. reduction", "", "", "", "", "", f"{average}%"])
    lines.append(TableData("table3_2", "", header, rows).markdown(title=False).rstrip())

    lines += ["", "Speed and memory (this machine; wall times include other users' load)", ""]
    header = ["sequence", "mode", "tracked / frames", "lost", "track ms median (wall)"]
    header += ["track ms median (CPU)", "frames/s (wall)", "frames/s per CPU-s", "peak MB"]
    header += ["keyframes", "max drift (m)"]
    rows = []
    for name, _, _ in sequences:
        for mode in (*MODES, "open3d"):
            r = results.get((name, mode))
            if r is None:
                continue
            if "error" in r:
                rows.append([name, mode, f"error: {r['error']}"] + [""] * 8)
                continue
            tracked = f"{r.get('ok', r['frames'] - r.get('failures', 0))} / {r['frames']}"
            rows.append(
                [name, mode, tracked, str(r.get("lost", r.get("failures", 0)))]
                + [fmt(r.get("track_ms_wall"), 2), fmt(r.get("track_ms_cpu"), 2)]
                + [fmt(r["fps_wall"], 1), fmt(r["fps_cpu"], 1), fmt(r["peak_mb"], 0)]
                + [str(r.get("keyframes", "-")), fmt(r.get("drift_max"))]
            )
    lines.append(TableData("speed", "", header, rows).markdown(title=False).rstrip())
    real = [(m, r) for (n, m), r in results.items() if n == real_name]
    if real:
        lines += ["", f"{real_name}: default mode, {args.real_runs} runs, and Open3D", ""]
        header = ["run", "tracked", "LOST episodes (longest)", "ATE (m)", "worst frame (m)"]
        header += ["RPE frame (m)", "frames/s (wall)", "keyframes"]
        rows = []
        for mode, r in real:
            if "error" in r:
                rows.append([mode, f"error: {r['error']}"] + [""] * 6)
                continue
            tracked = r.get("ok", r["frames"] - r.get("failures", 0))
            episodes = r.get("lost_episodes")
            rows.append(
                [mode, f"{100 * tracked / r['frames']:.1f} % ({tracked} / {r['frames']})"]
                + ["-" if episodes is None else f"{episodes} ({r['longest_lost']})"]
                + [fmt(r.get("ate")), fmt(r.get("ate_max")), fmt(r.get("rpe_frame"))]
                + [fmt(r["fps_wall"], 1), str(r.get("keyframes", "-"))]
            )
        runs = [r for m, r in real if m.startswith("rgbd") and "ate" in r]
        if runs:
            ates = [r["ate"] for r in runs]
            worst = [r["ate_max"] for r in runs]
            rows.append(
                ["spread (min-max)", "", "", f"{min(ates):.4f}-{max(ates):.4f}"]
                + [f"{min(worst):.4f}-{max(worst):.4f}", "", "", ""]
            )
        lines.append(TableData("seven_scenes", "", header, rows).markdown(title=False).rstrip())
    lines += ["", "PNG decoding alone (RGB + depth, one thread), CPU ms per frame:", ""]
    for name, path, rgbd in sequences:
        if rgbd:
            lines.append(f"- {name}: {decode_ms(path):.1f}")
    report(lines, args.out)


def report(lines: list[str], out: Path | None) -> None:
    """Print the markdown table lines, and write them to ``out`` when given."""
    text = "\n".join(lines)
    print(text)
    if out:
        out.write_text(text + "\n")


if __name__ == "__main__":
    main()
