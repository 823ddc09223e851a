"""``mavcore map``: dense, sparse, occupancy and cube maps of an RGB-D sequence."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from mavcore.cli.options import no_progress_option, out_option
from mavcore.errors import DataFormatError
from mavcore.geometry import FIRST_CAMERA, Z_UP
from mavcore.io.trajectory import Trajectory

console = Console()


def read_points(path: Path) -> np.ndarray:
    """An (N, 3) or (N, 6) point array from ``.npy``, ``.ply`` or a text table."""
    from mavcore.io.textfiles import read_numeric_table
    from mavcore.mapping.ply import read_ply

    if path.suffix == ".npy":
        try:
            points = np.load(path)
        except (OSError, ValueError) as exc:
            raise DataFormatError(path, f"not a readable .npy array: {exc}") from None
    elif path.suffix == ".ply":
        v = read_ply(path)
        names = ["x", "y", "z"] + (
            ["red", "green", "blue"] if "red" in (v.dtype.names or ()) else []
        )
        points = np.column_stack([v[n] for n in names])
    else:
        for columns in (3, 6):
            try:
                points, _ = read_numeric_table(path, columns)
                break
            except DataFormatError:
                if columns == 6:
                    raise
    if points.ndim != 2 or points.shape[1] not in (3, 6):
        raise DataFormatError(path, f"expected (N, 3) or (N, 6) points, got shape {points.shape}")
    return points


def slam_to_trajectory(slam_trajectory: Trajectory, trajectory: Trajectory) -> np.ndarray:
    """T_traj_slam (4, 4): the rigid transform from the SLAM's world to the trajectory's
    world that best aligns the SLAM poses onto it (SE(3) Umeyama over the common stamps)."""
    from mavcore.eval import ate
    from mavcore.geometry import invert_pose

    aligned = ate(trajectory, slam_trajectory, align="se3").aligned
    assert aligned is not None  # ate always returns the aligned estimate
    # aligned = T_traj_slam @ (SLAM pose) at every matched stamp: read it off the first.
    i = int(np.argmin(np.abs(slam_trajectory.timestamps - aligned.timestamps[0])))
    return aligned.poses[0] @ invert_pose(slam_trajectory.poses[i])


def map_command(
    sequence: Path = typer.Argument(
        ...,
        help="TUM-format RGB-D folder (e.g. made by `mavcore synth`) or EuRoC/ASL folder "
        "(depth from the rectified stereo pair).",
    ),
    trajectory: Optional[Path] = typer.Option(
        None,
        "--trajectory",
        "-t",
        help="TUM trajectory of the camera (T_world_cam); default: the sequence's ground truth "
        "(EuRoC: of the rectified left camera).",
    ),
    out: Path = out_option(Path("map_out")),
    config: Optional[Path] = typer.Option(
        None, "--config", "-c", help="MappingConfig YAML (see config.yaml written by a run)."
    ),
    sparse: Optional[Path] = typer.Option(
        None,
        "--sparse",
        help="SLAM points (N,3)/(N,6) as .npy, .ply or text, written as sparse.ply.",
    ),
    slam: bool = typer.Option(
        False,
        "--slam",
        help="Run the RGB-D SLAM over the sequence: its poses place the frames (unless "
        "--trajectory is given) and its map points become sparse.ply (moved into the "
        "trajectory's world by an SE(3) alignment of the SLAM poses when it is given).",
    ),
    full: bool = typer.Option(
        False, "--full", help="No subsampling: every valid pixel (thesis: ~300k points a frame)."
    ),
    every_frame: bool = typer.Option(
        False, "--every-frame", help="No time sampling (3.13): take every posed frame."
    ),
    max_frames: Optional[int] = typer.Option(
        None, "--max-frames", min=1, help="Stop after this many taken frames."
    ),
    no_progress: bool = no_progress_option(),
) -> None:
    """Build dense.ply, sparse.ply, occupancy.bt, cubes.txt and map.png from posed RGB-D frames."""
    from mavcore.io.sequence import open_sequence
    from mavcore.io.trajectory import read_tum_trajectory
    from mavcore.mapping.builder import build_from_sequence
    from mavcore.mapping.config import MappingConfig
    from mavcore.mapping.cubes import CubeState

    cfg = MappingConfig.load(config)
    if full:
        cfg.subsampling.enabled = False
    if every_frame:
        cfg.rate.enabled = False
    seq = open_sequence(sequence)
    traj = read_tum_trajectory(trajectory) if trajectory else None
    sparse_points = read_points(sparse) if sparse else None
    up = Z_UP.up  # ground truth worlds (TUM, EuRoC, mavcore synth) are z up
    if slam:
        from mavcore.slam import SlamConfig
        from mavcore.slam.run import run_slam

        if sparse_points is not None:
            raise ValueError("give either --sparse or --slam, not both")
        run = run_slam(seq, SlamConfig(mode="rgbd"), progress=not no_progress)
        tracked = run.count("ok")
        console.print(f"slam: {tracked} of {len(run.estimates)} frames tracked")
        if tracked < 2:
            raise ValueError(f"{sequence}: the SLAM tracked {tracked} frames, too few to map")
        sparse_points = run.slam.points()
        if traj is None:
            traj = run.trajectory
            up = FIRST_CAMERA.up  # the SLAM's world is its first camera (y down)
        else:
            # The SLAM's points are in its own world (its first camera); the dense map is
            # in the trajectory's: move the points there with the rigid (Umeyama)
            # alignment of the SLAM poses to the given trajectory.
            T_traj_slam = slam_to_trajectory(run.trajectory, traj)
            sparse_points = sparse_points @ T_traj_slam[:3, :3].T + T_traj_slam[:3, 3]
    builder = build_from_sequence(seq, traj, cfg, progress=not no_progress, max_frames=max_frames)
    s = builder.stats
    if s.frames_taken == 0:
        raise ValueError(f"{sequence}: no frame has a pose in the trajectory's time span")
    paths = builder.write(out, sparse_points, up=up)

    table = Table(title=f"map of {sequence.name}", show_header=False)
    occ = builder.occupancy
    cubes = builder.cubes.cubes()
    ms = 1e3 / s.frames_taken
    rows = {
        "frames": f"{s.frames_in} associated, {s.frames_without_pose} without pose, "
        f"{s.frames_taken} taken (3.13)",
        "dense points": f"{s.points} ({s.points / s.frames_taken:.0f} a frame, "
        f"{builder.dense.nbytes / 1e6:.1f} MB)",
        "occupancy": f"{occ.num_leaves} leaves at {occ.resolution:g} m, "
        f"{occ.memory_bytes / 1e6:.1f} MB",
        "cubes": ", ".join(f"{cubes.count(st)} {st.name.lower()}" for st in list(CubeState)[1:]),
        "time a frame": f"sampling {s.seconds_sampling * ms:.2f} ms, octomap "
        f"{s.seconds_occupancy * ms:.2f} ms, cubes {s.seconds_cubes * ms:.2f} ms",
    }
    for name, text in rows.items():
        table.add_row(name, text)
    for name, path in paths.items():
        table.add_row(name, str(path))
    console.print(table)


def register(app: typer.Typer, scenario_app: typer.Typer) -> None:
    """Add ``mavcore map`` to the CLI."""
    app.command("map")(map_command)
