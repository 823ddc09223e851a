"""Data commands: ``info`` (what a sequence holds) and ``eval`` (ATE/RPE of a trajectory)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from mavcore.errors import DataFormatError

console = Console()


def _rate(stamps: np.ndarray) -> str:
    if len(stamps) < 2:
        return "-"
    return f"{1.0 / np.median(np.diff(stamps)):.1f} Hz"


def info(
    sequence: Path = typer.Argument(..., help="TUM RGB-D folder or EuRoC/ASL folder (with mav0/)."),
) -> None:
    """Frames, duration, rates and ground-truth coverage of a sequence."""
    from mavcore.io.euroc import EurocSequence
    from mavcore.io.formats import read_dataset

    table = Table(title=str(sequence), show_header=False)
    seq = read_dataset(sequence)
    if isinstance(seq, EurocSequence):
        table.add_row("format", "EuRoC / ASL")
        for cam in (seq.cam0, seq.cam1):
            if cam is None:
                continue
            c = cam.camera
            table.add_row(
                cam.name,
                f"{len(cam)} frames, {_rate(cam.timestamps)}, {c.width}x{c.height}, "
                f"fx {c.fx:.1f} fy {c.fy:.1f}, distortion {len(c.distortion)} coeffs",
            )
        duration = seq.cam0.timestamps[-1] - seq.cam0.timestamps[0]
        table.add_row("duration", f"{duration:.2f} s")
        if seq.imu is not None:
            table.add_row(
                "imu0",
                f"{len(seq.imu)} samples, {_rate(seq.imu.timestamps)}, "
                f"{seq.imu.timestamps[-1] - seq.imu.timestamps[0]:.1f} s",
            )
        frame_times = seq.cam0.timestamps
    else:
        table.add_row("format", "TUM RGB-D")
        table.add_row(
            "camera",
            f"{seq.camera.name}: fx {seq.camera.fx} fy {seq.camera.fy} "
            f"cx {seq.camera.cx} cy {seq.camera.cy}",
        )
        table.add_row("rgb", f"{len(seq.rgb_stamps)} images, {_rate(seq.rgb_stamps)}")
        table.add_row("depth", f"{len(seq.depth_stamps)} images, {_rate(seq.depth_stamps)}")
        table.add_row(
            "associated", f"{len(seq)} RGB-D pairs ({seq.unpaired_rgb} RGB without depth)"
        )
        table.add_row("duration", f"{seq.duration:.2f} s")
        if seq.imu is not None:
            table.add_row("imu", f"{len(seq.imu)} samples, {_rate(seq.imu[:, 0])}")
        if seq.accelerometer is not None:
            table.add_row(
                "accelerometer",
                f"{len(seq.accelerometer)} samples, {_rate(seq.accelerometer[:, 0])}",
            )
        frame_times = seq.timestamps
    gt = seq.groundtruth
    if gt is None:
        table.add_row("ground truth", "none")
    else:
        covered = float(
            np.mean((frame_times >= gt.timestamps[0]) & (frame_times <= gt.timestamps[-1]))
        )
        path_length = float(np.sum(np.linalg.norm(np.diff(gt.positions, axis=0), axis=1)))
        table.add_row(
            "ground truth",
            f"{len(gt)} poses, {_rate(gt.timestamps)}, covers {covered:.0%} of frames, "
            f"path {path_length:.2f} m",
        )
    console.print(table)


def evaluate(
    groundtruth: Path = typer.Argument(
        ..., help="Ground-truth trajectory (TUM format, or an EuRoC/ASL .csv)."
    ),
    estimate: Path = typer.Argument(
        ..., help="Estimated trajectory (TUM format, or an EuRoC/ASL .csv)."
    ),
    align: str = typer.Option("se3", help="Alignment: se3, sim3 (monocular scale) or none."),
    max_dt: float = typer.Option(
        0.02, help="Largest timestamp difference when associating poses (s)."
    ),
    plot: Optional[Path] = typer.Option(
        None, help="Write a PNG plot (top view + x/y/z over time) here."
    ),
) -> None:
    """ATE RMSE (after alignment) and RPE per frame and per second, via evo."""
    from mavcore.eval import evaluate as run_evaluation
    from mavcore.eval import plot_evaluation
    from mavcore.io.formats import read_trajectory

    gt = read_trajectory(groundtruth)
    est = read_trajectory(estimate)
    result = run_evaluation(gt, est, align=align, max_dt=max_dt)  # type: ignore[arg-type]
    table = Table(title=f"{estimate.name} against {groundtruth.name} ({align} alignment)")
    for col in ("metric", "RMSE (m)", "mean (m)", "median (m)", "max (m)", "pairs"):
        table.add_column(col, justify="right")
    for name, rmse, mean, median, mx, count in result.rows():
        table.add_row(name, f"{rmse:.4f}", f"{mean:.4f}", f"{median:.4f}", f"{mx:.4f}", str(count))
    console.print(table)
    if align == "sim3":
        console.print(f"scale applied to the estimate: {result.ate.scale:.4f}")
    if plot is not None:
        console.print(f"plot: {plot_evaluation(gt, result.ate, plot, title=estimate.name)}")


def register(app: typer.Typer, scenario_app: typer.Typer) -> None:
    """Add the data commands to the CLI."""
    app.command("info")(info)
    app.command("eval")(evaluate)


__all__ = ["register", "DataFormatError"]
