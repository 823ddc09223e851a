"""What a SLAM run reports: its metrics (counts, speed, ATE/RPE against the ground
truth) and the files of ``mavcore slam`` (trajectory, per-frame timings, config,
metrics, plot). Used by ``mavcore slam``, ``mavcore demo`` and the benchmarks."""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from mavcore.eval import Alignment
from mavcore.io.sequence import RgbdSequence
from mavcore.io.trajectory import Trajectory, write_tum_trajectory
from mavcore.slam.run import SlamRun, VehiclesRun
from mavcore.slam.system import SlamEstimate

#: The metrics ``mavcore demo`` shows, in order (``mavcore slam`` shows them all).
SUMMARY_KEYS = (
    "frames",
    "tracked",
    "lost",
    "lost_episodes",
    "keyframes",
    "points",
    "frames_per_second",
    "tracking_ms_median",
    "ate_rmse_m",
    "rpe_frame_rmse_m",
)


def alignment_for(mode: str) -> Alignment:
    """The ATE alignment of a mode: a monocular map has its own scale (Sim(3))."""
    return "sim3" if mode == "mono" else "se3"


def lost_episodes(estimates: list[SlamEstimate]) -> list[tuple[int, int]]:
    """Runs of consecutive frames without a pose after tracking began, as
    ``(first frame, frame count)``; a run still open at the end counts too."""
    episodes: list[tuple[int, int]] = []
    started = False
    first = -1
    for i, e in enumerate(estimates):
        if e.ok:
            if first >= 0:
                episodes.append((first, i - first))
                first = -1
            started = True
        elif started and first < 0:
            first = i
    if first >= 0:
        episodes.append((first, len(estimates) - first))
    return episodes


def tracking_summary(estimates: list[SlamEstimate]) -> dict[str, Any]:
    """Tracked fraction, LOST episodes (count, longest, recovery times) and how many
    frames each rejection reason cost."""
    n = len(estimates)
    episodes = lost_episodes(estimates)
    recovered = [(first, length) for first, length in episodes if first + length < n]
    recovery_s = [
        estimates[first + length].timestamp - estimates[first].timestamp
        for first, length in recovered
    ]
    first_ok = next((i for i, e in enumerate(estimates) if e.ok), None)
    reasons: dict[str, int] = {}
    for e in estimates:
        if e.reason != "none":
            reasons[e.reason] = reasons.get(e.reason, 0) + 1
    return {
        "tracked_fraction": round(sum(e.ok for e in estimates) / n, 4) if n else 0.0,
        "lost_episodes": len(episodes),
        "longest_lost_frames": max((length for _, length in episodes), default=0),
        "unrecovered_frames": episodes[-1][1] if episodes and len(recovered) < len(episodes) else 0,
        "recovery_s_median": round(float(np.median(recovery_s)), 3) if recovery_s else None,
        "recovery_s_max": round(float(np.max(recovery_s)), 3) if recovery_s else None,
        "lost_reasons": dict(sorted(reasons.items(), key=lambda kv: -kv[1])),
        # From the first frame to the first tracked pose (a joining vehicle: its
        # registration by relocalization); None when never tracked.
        "first_pose_frame": first_ok,
        "first_pose_s": (
            round(estimates[first_ok].timestamp - estimates[0].timestamp, 4)
            if first_ok is not None
            else None
        ),
    }


def slam_metrics(run: SlamRun, seq: RgbdSequence) -> dict[str, Any]:
    """Counts, speed and, with ground truth, ATE/RPE of a run (metrics.yaml)."""
    config = run.slam.config
    ms = run.tracking_ms()
    metrics: dict[str, Any] = {
        "sequence": seq.name,
        "mode": config.mode,
        "frames": len(run.estimates),
        "tracked": run.count("ok"),
        "lost": run.count("lost"),
        "initializing": run.count("initializing") + run.count("not_initialized"),
        "frames_per_second": round(run.frames_per_second, 2),
        "tracking_ms_median": round(float(np.median(ms)), 3) if len(ms) else None,
        "tracking_ms_p90": round(float(np.percentile(ms, 90)), 3) if len(ms) else None,
        "keyframes": len(run.slam.keyframes()),
        "points": int(len(run.slam.points())),
    }
    metrics.update(tracking_summary(run.estimates))
    return metrics


def write_timings(run: SlamRun, path: Path) -> Path:
    """One CSV row per frame: state, matches, keyframe, scale, position sigma and the
    tracker's stage timings (ms)."""
    stages = list(run.estimates[0].timings) if run.estimates else []
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        # position_sigma_m: sqrt of the trace of the pose covariance's position block.
        header = [
            "timestamp",
            "state",
            "reason",
            "inliers",
            "matched",
            "keyframe",
            "scale",
            "position_sigma_m",
        ]
        w.writerow([*header, *stages])
        for e in run.estimates:
            w.writerow(
                [
                    f"{e.timestamp:.6f}",
                    e.state,
                    e.reason,
                    e.inliers,
                    e.matched,
                    int(e.keyframe_added),
                    f"{e.scale:.5f}",
                    f"{np.sqrt(np.trace(e.covariance[:3, :3])):.6f}",
                ]
                + [f"{e.timings[s]:.3f}" for s in stages]
            )
    return path


def write_outputs(run: SlamRun, seq: RgbdSequence, out: Path) -> dict[str, Any]:
    """Trajectory (TUM; online, and refined in the finished map: see
    :meth:`SlamRun.refined_trajectory`), per-frame timings (CSV), config, and with
    ground truth the ATE/RPE (YAML) and a trajectory plot (PNG). Returns the metrics."""
    out.mkdir(parents=True, exist_ok=True)
    config = run.slam.config
    traj = run.trajectory
    write_tum_trajectory(
        out / "trajectory.txt",
        traj,
        header=f"mavcore slam {seq.name} mode {config.mode}: T_world_cam",
    )
    refined = run.refined_trajectory()
    write_tum_trajectory(
        out / "trajectory_refined.txt",
        refined,
        header=f"mavcore slam {seq.name} mode {config.mode}: T_world_cam in the finished map",
    )
    config.to_yaml(out / "config.yaml")
    write_timings(run, out / "timings.csv")
    metrics = slam_metrics(run, seq)
    if seq.groundtruth is not None and len(traj) >= 3:
        from mavcore.eval import ate, evaluate, plot_evaluation

        align = alignment_for(config.mode)
        ev = evaluate(seq.groundtruth, traj, align=align)
        metrics["alignment"] = align
        metrics["ate_rmse_m"] = float(ev.ate.rmse)
        # The worst single frame: a wrong pose published once hides in the RMSE.
        metrics["ate_max_m"] = float(ev.ate.max)
        metrics["rpe_frame_rmse_m"] = float(ev.rpe_frame.rmse)
        metrics["ate_refined_rmse_m"] = float(ate(seq.groundtruth, refined, align=align).rmse)
        metrics["unrefined_frames"] = run.unrefined_frames()
        if ev.rpe_second is not None:
            metrics["rpe_second_rmse_m"] = float(ev.rpe_second.rmse)
        plot_evaluation(
            seq.groundtruth, ev.ate, out / "trajectory.png", title=f"{seq.name} [{config.mode}]"
        )
    (out / "metrics.yaml").write_text(yaml.safe_dump(metrics, sort_keys=False))
    return metrics


@dataclass
class SharedFrameAte:
    """Every vehicle's ATE after ONE rigid alignment of all vehicles together (Umeyama
    on the stacked associated positions, ``p_gt = R p + t``): a vehicle registered at
    a wrong place in the shared map shows here, not in its own best-aligned ATE."""

    rmse_m: list[float | None]  # None: fewer than 2 associated poses
    R: np.ndarray
    t: np.ndarray


def shared_frame_ate(
    groundtruths: list[Trajectory], trajectories: list[Trajectory], max_dt: float = 0.02
) -> SharedFrameAte:
    """See :class:`SharedFrameAte`."""
    from evo.core import sync
    from evo.core.geometry import umeyama_alignment

    from mavcore.eval import to_evo

    pairs: list[tuple[np.ndarray, np.ndarray] | None] = []
    for gt, traj in zip(groundtruths, trajectories):
        if len(traj) < 2:
            pairs.append(None)
            continue
        ref, est = sync.associate_trajectories(to_evo(gt), to_evo(traj), max_diff=max_dt)
        pairs.append((ref.positions_xyz, est.positions_xyz))
    used = [p for p in pairs if p is not None]
    if not used:
        return SharedFrameAte([None] * len(pairs), np.eye(3), np.zeros(3))
    ref_xyz = np.vstack([r for r, _ in used])
    est_xyz = np.vstack([e for _, e in used])
    R, t, _ = umeyama_alignment(est_xyz.T, ref_xyz.T, with_scale=False)
    rmse: list[float | None] = []
    for p in pairs:
        if p is None:
            rmse.append(None)
        else:
            err = np.linalg.norm(p[1] @ R.T + t - p[0], axis=1)
            rmse.append(float(np.sqrt(np.mean(err**2))))
    return SharedFrameAte(rmse, R, t)


def write_vehicle_outputs(
    run: VehiclesRun, seqs: list[RgbdSequence], out: Path, save_map: bool = True
) -> dict[str, Any]:
    """Per vehicle, in ``out/vehicle<N>/``, what :func:`write_outputs` writes for one
    sequence (trajectory, timings.csv, metrics.yaml, plot; the map counts are the
    shared map's); in ``out/``: ``metrics.yaml`` with every vehicle's metrics and its
    ATE in the shared frame, a top view of all trajectories (``trajectories.png``)
    and the shared map (``map.mavmap``). Returns the metrics."""
    out.mkdir(parents=True, exist_ok=True)
    vehicles: dict[str, Any] = {}
    keyframes = run.slam.keyframes()
    for i, (r, seq) in enumerate(zip(run.runs, seqs)):
        m = write_outputs(r, seq, out / f"vehicle{i + 1}")
        m["keyframes_of_vehicle"] = sum(k.tracker == i for k in keyframes)
        vehicles[f"vehicle{i + 1}"] = m
    metrics: dict[str, Any] = {
        "mode": run.slam.config.mode,
        "wall_seconds": round(run.wall_seconds, 2),
        "keyframes": len(keyframes),
        "points": int(len(run.slam.points())),
    }
    groundtruths = [s.groundtruth for s in seqs if s.groundtruth is not None]
    if len(groundtruths) == len(seqs) and run.slam.config.mode != "mono":
        shared = shared_frame_ate(groundtruths, [r.trajectory for r in run.runs])
        for name, value in zip(vehicles, shared.rmse_m):
            vehicles[name]["ate_shared_frame_m"] = value
        plot_vehicles(groundtruths, run, shared, out / "trajectories.png")
    metrics["vehicles"] = vehicles
    (out / "metrics.yaml").write_text(yaml.safe_dump(metrics, sort_keys=False))
    if save_map:
        run.slam.save(out / "map.mavmap")
    return metrics


def plot_vehicles(
    groundtruths: list[Trajectory], run: VehiclesRun, shared: SharedFrameAte, path: Path
) -> Path:
    """Top view of every vehicle's ground truth (wide) and tracked positions in the
    ground-truth frame by the shared alignment, each vehicle's first tracked pose
    marked (thesis Fig 3.10)."""
    from mavcore.report import pyplot

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 6))
    colours = ["tab:blue", "tab:red", "tab:green", "tab:purple"]
    for i, (gt, r) in enumerate(zip(groundtruths, run.runs)):
        c = colours[i % len(colours)]
        ax.plot(gt.positions[:, 0], gt.positions[:, 1], "-", color=c, lw=3, alpha=0.25)
        traj = r.trajectory
        if len(traj):
            xyz = traj.positions @ shared.R.T + shared.t
            ax.plot(xyz[:, 0], xyz[:, 1], "-", color=c, lw=1, label=f"vehicle {i + 1}")
            ax.plot(xyz[0, 0], xyz[0, 1], "o", color=c, ms=7)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("one map: tracked (o = first pose) over ground truth (wide)")
    ax.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
