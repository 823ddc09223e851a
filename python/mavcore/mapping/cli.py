"""``mavcore map``: dense, sparse, occupancy and cube maps of an RGB-D sequence."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Optional

import numpy as np
import typer
from rich.console import Console
from rich.table import Table
from typer.core import TyperGroup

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


def map_command(
    sequences: list[Path] = typer.Argument(
        ...,
        help="TUM-format RGB-D folder (e.g. made by `mavcore synth`) or EuRoC/ASL folder "
        "(depth from the rectified stereo pair); several: one map from all vehicles.",
    ),
    trajectories: Optional[list[Path]] = typer.Option(
        None,
        "--trajectory",
        "-t",
        help="TUM trajectory of the camera (T_world_cam); default: the sequence's ground truth "
        "(EuRoC: of the rectified left camera). Several sequences: one per sequence, in "
        "their order, all in one world (e.g. the vehicle<N>/ trajectories of "
        "`mavcore slam SEQ1 SEQ2`).",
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
        help="Run the RGB-D SLAM over the sequence (several: all vehicles in one SLAM map): "
        "its poses place the frames (unless --trajectory is given) and its map points "
        "become sparse.ply (moved into the trajectories' world by one SE(3) alignment of "
        "the SLAM poses when they are given).",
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
    """Build dense.ply, sparse.ply, occupancy.bt, cubes.txt and map.png from posed RGB-D frames
    (of one vehicle, or of several in one world)."""
    from mavcore.io.sequence import open_sequence
    from mavcore.io.trajectory import read_tum_trajectory, write_tum_trajectory
    from mavcore.mapping.builder import build_from_sequences
    from mavcore.mapping.config import MappingConfig
    from mavcore.mapping.cubes import CubeState

    cfg = MappingConfig.load(config)
    if full:
        cfg.subsampling.enabled = False
    if every_frame:
        cfg.rate.enabled = False
    if trajectories and len(trajectories) != len(sequences):
        raise typer.BadParameter(
            f"{len(trajectories)} --trajectory for {len(sequences)} sequences: give one per "
            "sequence, in the same order",
            param_hint="--trajectory",
        )
    seqs = [open_sequence(p) for p in sequences]
    trajs: list[Trajectory | None] = (
        [read_tum_trajectory(t) for t in trajectories] if trajectories else [None] * len(seqs)
    )
    sparse_points = read_points(sparse) if sparse else None
    up = Z_UP.up  # ground truth worlds (TUM, EuRoC, mavcore synth) are z up
    if slam:
        if sparse_points is not None:
            raise ValueError("give either --sparse or --slam, not both")
        slam_trajs, sparse_points = _run_slam(seqs, progress=not no_progress)
        out.mkdir(parents=True, exist_ok=True)
        for v, slam_traj in enumerate(slam_trajs, start=1):  # what placed the frames
            write_tum_trajectory(out / f"slam_vehicle{v}.txt", slam_traj)
        if not trajectories:
            trajs = list(slam_trajs)
            up = FIRST_CAMERA.up  # the SLAM's world is its first camera (y down)
        else:
            from mavcore.slam.report import shared_frame_ate

            # The SLAM's points are in its own world (its first camera); the dense map is
            # in the trajectories' world: move the points there with one rigid (Umeyama)
            # alignment of all vehicles' SLAM poses to the given trajectories.
            given = [t for t in trajs if t is not None]
            fit = shared_frame_ate(given, slam_trajs)
            sparse_points = sparse_points @ fit.R.T + fit.t
    builder = build_from_sequences(
        seqs, trajs, cfg, progress=not no_progress, max_frames=max_frames
    )
    s = builder.stats
    names = " + ".join(p.name for p in sequences)
    if s.frames_taken == 0:
        raise ValueError(f"{names}: no frame has a pose in the trajectory's time span")
    paths = builder.write(out, sparse_points, up=up)

    table = Table(title=f"map of {names}", show_header=False)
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
    if len(seqs) > 1:
        taken = np.bincount(builder.camera_vehicles, minlength=len(seqs))
        rows["vehicles"] = ", ".join(f"{seq.name}: {n} frames taken" for seq, n in zip(seqs, taken))
    for name, text in rows.items():
        table.add_row(name, text)
    for name, path in paths.items():
        table.add_row(name, str(path))
    console.print(table)


def _run_slam(seqs: list, progress: bool) -> tuple[list[Trajectory], np.ndarray]:
    """The RGB-D SLAM over the sequences (several: one map, thesis 3.1.3): each
    vehicle's trajectory and the map points, all in the SLAM's world and in the same
    state, the finished map's (the refined trajectories: each pose moved with its
    keyframe by the bundle adjustments after it was tracked, as the points were)."""
    from mavcore.slam import SlamConfig
    from mavcore.slam.run import run_slam_vehicles

    run = run_slam_vehicles(seqs, SlamConfig(mode="rgbd"), progress=progress)
    for seq, vehicle in zip(seqs, run.runs):
        tracked = vehicle.count("ok")
        console.print(f"slam {seq.name}: {tracked} of {len(vehicle.estimates)} frames tracked")
        if tracked < 2:
            raise ValueError(f"{seq.path}: the SLAM tracked {tracked} frames, too few to map")
    return [vehicle.refined_trajectory() for vehicle in run.runs], run.slam.points()


def merge_command(
    a: Path = typer.Argument(..., help="Map file (.mavmap) whose frame the merged map keeps."),
    b: Path = typer.Argument(..., help="Map file (.mavmap) merged into it."),
    out: Path = typer.Option(..., "--out", "-o", help="Merged map file to write (.mavmap)."),
    scale: Optional[bool] = typer.Option(
        None,
        "--sim3/--se3",
        help="Estimate the scale too (Sim(3)); default: only when either map is not metric.",
    ),
    config: Optional[Path] = typer.Option(
        None, "--config", "-c", help="MergeConfig YAML (see `mavcore config`)."
    ),
) -> None:
    """Merge map B into map A (whose frame is kept) where views of B relocalize in A.

    One SE(3) (Sim(3) for maps without metric scale) alignment, duplicate points
    fused, one bundle adjustment over the seam; prints the report."""
    from mavcore.slam.merge import MergeConfig, NoOverlapError, merge_maps

    cfg = MergeConfig.load(config)
    try:
        r = merge_maps(a, b, out, cfg, estimate_scale=scale)
    except NoOverlapError as exc:
        typer.secho(f"mavcore: error: {exc}", err=True, fg=typer.colors.RED)
        raise typer.Exit(1) from None
    t = r.T_a_b[:3, 3]
    rotation = np.degrees(np.arccos(np.clip((np.trace(r.T_a_b[:3, :3] / r.scale) - 1) / 2, -1, 1)))
    fused = r.fused_distances
    table = Table(title=f"{b.name} merged into {a.name}", show_header=False)
    rows = {
        "keyframes": f"{r.keyframes_matched} matched of {r.keyframes_tried} tried "
        f"({r.keyframes_verified} verified, {r.keyframes_rejected} rejected as inconsistent)",
        "transform": f"t = [{t[0]:.4f}, {t[1]:.4f}, {t[2]:.4f}] m, rotation {rotation:.3f} deg, "
        f"scale {r.scale:.5f}",
        "correspondences": f"{r.inliers} inliers of {r.correspondences}, "
        f"rms {1e3 * r.inlier_rms_m:.2f} mm",
        "points": f"{r.points_added} added, {r.points_fused} fused"
        + (
            f" (distance median {1e3 * np.median(fused):.2f} mm, max {1e3 * fused.max():.2f} mm)"
            if fused.size
            else ""
        ),
        "keyframes added": str(r.keyframes_added),
        "seam BA": f"{len(r.seam_keyframes)} keyframes free, {r.seam_ba_ms:.1f} ms",
        "time": f"{r.total_ms:.1f} ms (overlap {r.overlap_ms:.1f}, fusion {r.fuse_ms:.1f})",
        "merged map": str(out),
    }
    for name, text in rows.items():
        table.add_row(name, text)
    console.print(table)


def fetch_command(
    connect: list[str] = typer.Option(
        ..., "--connect", help="map server endpoint, e.g. tcp/127.0.0.1:7447"
    ),
    out: Path = typer.Option(..., "--out", "-o", help="folder for the maps"),
    config: Optional[Path] = typer.Option(
        None, "--config", "-c", help="YAML with a net: section (user, password, TLS)"
    ),
    timeout: float = typer.Option(30.0, "--timeout", help="seconds to wait for the server"),
) -> None:
    """Fetch the map server's maps for planners (occupancy.bt, cubes.txt, dense.ply,
    sparse.ply), built from its keyframes at their current poses."""
    from mavcore.net.config import load_configs
    from mavcore.net.planner import fetch_planner_maps
    from mavcore.net.transport import TransportError

    _, net = load_configs(config, mode="client", connect=connect)
    try:
        maps = fetch_planner_maps(net, timeout)
    except (TransportError, TimeoutError, RuntimeError) as exc:
        typer.secho(f"mavcore: error: {exc}", err=True, fg=typer.colors.RED)
        raise typer.Exit(1) from None
    paths = maps.write(out)
    console.print(
        f"map version {maps.seq}: {maps.keyframes} keyframes, {len(maps.dense)} dense points, "
        f"{maps.occupancy.num_leaves} occupancy leaves, {len(maps.cubes)} cubes -> "
        + ", ".join(str(p) for p in paths.values())
    )


class _MapGroup(TyperGroup):
    """``mavcore map SEQUENCE ...`` builds maps (the default subcommand, ``build``);
    ``mavcore map merge A B --out C`` merges two SLAM map files."""

    def parse_args(self, ctx: Any, args: list[str]) -> list[str]:  # click.Context (vendored)
        if args and args[0] not in self.commands and args[0] not in ("--help", "-h"):
            args = ["build", *args]
        return super().parse_args(ctx, args)


def register(app: typer.Typer, scenario_app: typer.Typer) -> None:
    """Add ``mavcore map`` (build) and ``mavcore map merge`` to the CLI."""
    map_app = typer.Typer(
        cls=_MapGroup,
        no_args_is_help=True,
        help="Maps: `mavcore map SEQUENCE` builds dense, sparse, occupancy and cube maps "
        "(the `build` subcommand); `mavcore map merge A B --out C` merges SLAM map files; "
        "`mavcore map fetch --connect EP --out DIR` fetches a map server's planner maps.",
    )
    map_app.command("build")(map_command)
    map_app.command("merge")(merge_command)
    map_app.command("fetch")(fetch_command)
    app.add_typer(map_app, name="map")
