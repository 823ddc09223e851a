"""What a SLAM run reports: its metrics (counts, speed, ATE/RPE against the ground
truth) and the files of ``mavcore slam`` (trajectory, per-frame timings, config,
metrics, plot). Used by ``mavcore slam``, ``mavcore demo`` and the benchmarks."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from mavcore.eval import Alignment
from mavcore.io.sequence import RgbdSequence
from mavcore.io.trajectory import write_tum_trajectory
from mavcore.slam.run import SlamRun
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
    """Trajectory (TUM), per-frame timings (CSV), config, and with ground truth the
    ATE/RPE (YAML) and a trajectory plot (PNG). Returns the metrics."""
    out.mkdir(parents=True, exist_ok=True)
    config = run.slam.config
    traj = run.trajectory
    write_tum_trajectory(
        out / "trajectory.txt",
        traj,
        header=f"mavcore slam {seq.name} mode {config.mode}: T_world_cam",
    )
    config.to_yaml(out / "config.yaml")
    write_timings(run, out / "timings.csv")
    metrics = slam_metrics(run, seq)
    if seq.groundtruth is not None and len(traj) >= 3:
        from mavcore.eval import evaluate, plot_evaluation

        align = alignment_for(config.mode)
        ev = evaluate(seq.groundtruth, traj, align=align)
        metrics["alignment"] = align
        metrics["ate_rmse_m"] = float(ev.ate.rmse)
        # The worst single frame: a wrong pose published once hides in the RMSE.
        metrics["ate_max_m"] = float(ev.ate.max)
        metrics["rpe_frame_rmse_m"] = float(ev.rpe_frame.rmse)
        if ev.rpe_second is not None:
            metrics["rpe_second_rmse_m"] = float(ev.rpe_second.rmse)
        plot_evaluation(
            seq.groundtruth, ev.ate, out / "trajectory.png", title=f"{seq.name} [{config.mode}]"
        )
    (out / "metrics.yaml").write_text(yaml.safe_dump(metrics, sort_keys=False))
    return metrics
