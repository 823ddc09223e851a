"""``mavcore slam SEQ``: RGB-D keyframe SLAM over a TUM or EuRoC folder."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Optional

import typer

from mavcore.slam.config import MODES


def write_outputs(run, seq, out: Path) -> dict:
    """Trajectory (TUM), per-frame timings (CSV), config, and with ground truth the
    ATE/RPE (YAML) and a trajectory plot (PNG). Returns the metrics."""
    import numpy as np
    import yaml

    from mavcore.io.trajectory import write_tum_trajectory

    out.mkdir(parents=True, exist_ok=True)
    config = run.slam.config
    traj = run.trajectory
    write_tum_trajectory(
        out / "trajectory.txt",
        traj,
        header=f"mavcore slam {seq.name} mode {config.mode}: T_world_cam",
    )
    config.to_yaml(out / "config.yaml")
    stages = list(run.estimates[0].timings) if run.estimates else []
    with (out / "timings.csv").open("w", newline="") as f:
        w = csv.writer(f)
        # position_sigma_m: sqrt of the trace of the pose covariance's position block.
        header = [
            "timestamp",
            "state",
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
                    e.inliers,
                    e.matched,
                    int(e.keyframe_added),
                    f"{e.scale:.5f}",
                    f"{np.sqrt(np.trace(e.covariance[:3, :3])):.6f}",
                ]
                + [f"{e.timings[s]:.3f}" for s in stages]
            )
    ms = run.tracking_ms()
    metrics: dict = {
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
    if seq.groundtruth is not None and len(traj) >= 3:
        from mavcore.eval import evaluate, plot_evaluation

        align = "sim3" if config.mode == "mono" else "se3"
        ev = evaluate(seq.groundtruth, traj, align=align)
        metrics["alignment"] = align
        metrics["ate_rmse_m"] = float(ev.ate.rmse)
        metrics["rpe_frame_rmse_m"] = float(ev.rpe_frame.rmse)
        if ev.rpe_second is not None:
            metrics["rpe_second_rmse_m"] = float(ev.rpe_second.rmse)
        plot_evaluation(
            seq.groundtruth, ev.ate, out / "trajectory.png", title=f"{seq.name} [{config.mode}]"
        )
    (out / "metrics.yaml").write_text(yaml.safe_dump(metrics, sort_keys=False))
    return metrics


def register(app: typer.Typer, scenario_app: typer.Typer) -> None:
    """Add ``mavcore slam`` to the CLI."""

    @app.command("slam")
    def slam(
        seq: Optional[Path] = typer.Argument(
            None,
            help="TUM-format RGB-D folder or EuRoC/ASL folder [default: the embedded sequence]",
        ),
        mode: Optional[str] = typer.Option(
            None, "--mode", "-m", help=f"use of depth: {', '.join(MODES)} [default: rgbd]"
        ),
        config: Optional[Path] = typer.Option(None, "--config", "-c", help="SlamConfig YAML file"),
        out: Optional[Path] = typer.Option(
            None, "--out", "-o", help="output folder [default: ./slam-<sequence>-<mode>]"
        ),
        frames: Optional[int] = typer.Option(
            None, "--frames", "-n", min=1, help="first N frames only"
        ),
        save_map: Optional[Path] = typer.Option(
            None, "--save-map", help="write the final map here"
        ),
        no_progress: bool = typer.Option(False, "--no-progress", help="no progress bar"),
    ) -> None:
        """Track a sequence with the RGB-D keyframe SLAM (thesis 3.1-3.2); writes the
        trajectory, per-frame timings, ATE/RPE and a plot when ground truth exists."""
        from rich.console import Console
        from rich.table import Table

        from mavcore.slam.config import SlamConfig
        from mavcore.slam.run import open_sequence, run_slam

        cfg = SlamConfig.from_yaml(config) if config is not None else SlamConfig()
        if mode is not None:
            if mode not in MODES:
                raise typer.BadParameter(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
            cfg.mode = mode  # type: ignore[assignment]
        if seq is None:
            from mavcore.synth import default_sequence

            seq = default_sequence(progress=not no_progress)
        data = open_sequence(seq, max_frames=frames)
        out = out or Path(f"slam-{data.name}-{cfg.mode}")
        run = run_slam(data, cfg, progress=not no_progress)
        metrics = write_outputs(run, data, out)
        if save_map is not None:
            run.slam.save(save_map)
        table = Table(title=f"mavcore slam {data.name} [{cfg.mode}]")
        table.add_column("metric")
        table.add_column("value", justify="right")
        for key, value in metrics.items():
            if key in ("sequence", "mode"):
                continue
            table.add_row(key, f"{value:.4f}" if isinstance(value, float) else str(value))
        Console().print(table)
        typer.echo(f"outputs in {out}")
