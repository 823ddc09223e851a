"""One map from several vehicles (thesis 3.3: the dense map is assembled from each
vehicle's poses and depths): every frame seen through its own camera, placed in the
common world, the vehicles' frames in timestamp order."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mavcore.camera import PinholeCamera
from mavcore.cli.main import app
from mavcore.geometry import invert_pose
from mavcore.io.trajectory import read_tum_trajectory
from mavcore.io.tum import TumSequence
from mavcore.mapping import MappingConfig, build_from_sequence, build_from_sequences, read_ply
from mavcore.synth import generate_sequence, load_scene
from typer.testing import CliRunner

from .conftest import HALF_SUBSAMPLING, SMALL_CAMERA

HALF = MappingConfig(subsampling=HALF_SUBSAMPLING)
# Vehicle 2 sees the desk through a smaller camera with the same field of view: a
# frame unprojected with vehicle 1's intrinsics would land off the surfaces.
OTHER_CAMERA = PinholeCamera(196.875, 196.875, 119.5, 89.5, 240, 180)


@pytest.fixture(scope="module")
def two_vehicles(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The hand-held xyz motion (seed 3) from 3.0 s, and the same motion from 3.5 s
    through another camera: vehicle 2 starts later on part of vehicle 1's path."""
    root = tmp_path_factory.mktemp("vehicles")
    first = generate_sequence(
        "xyz", root / "v1", seed=3, n_frames=30, noise=False, camera=SMALL_CAMERA, first_frame_s=3.0
    )
    second = generate_sequence(
        "xyz", root / "v2", seed=3, n_frames=30, noise=False, camera=OTHER_CAMERA, first_frame_s=3.5
    )
    return first, second


def _rows(points: np.ndarray) -> np.ndarray:
    """The points as rows sorted lexicographically (a multiset, order-free)."""
    return points[np.lexsort(points.T[::-1])]


def test_the_map_of_two_vehicles_is_the_union_of_their_maps(two_vehicles) -> None:
    v1, v2 = (TumSequence(p) for p in two_vehicles)
    both = build_from_sequences([v1, v2], config=HALF, progress=False)
    alone = [build_from_sequence(s, config=HALF, progress=False) for s in (v1, v2)]
    # Exactly the frames and points of the two maps built alone, nothing dropped.
    s = both.stats
    assert s.frames_in == 60 and s.frames_without_pose == 0
    assert s.frames_taken == sum(a.stats.frames_taken for a in alone)
    assert np.bincount(both.camera_vehicles).tolist() == [a.stats.frames_taken for a in alone]
    union = np.vstack([a.dense.points for a in alone])
    assert np.array_equal(_rows(both.dense.points), _rows(union))
    # Each frame through its own camera: everything lies on the true surfaces (the
    # exact depth's PNG quantization only, as for one vehicle).
    d = load_scene(two_vehicles[0]).distance_to_surface(both.dense.points)
    assert np.percentile(d, 95) < 0.0005 and np.max(d) < 0.001
    # The occupancy map of both holds the occupied cells of each map built alone, but
    # for the few that the other vehicle's rays saw through (measured 4 of 910 and 3 of
    # 843; a map of one vehicle only would miss ~7 % of the other's).
    cells = {tuple(c) for c in np.round(both.occupancy.cells(), 4)}
    for a in alone:
        own = {tuple(c) for c in np.round(a.occupancy.cells(), 4)}
        assert len(own & cells) >= 0.99 * len(own)
    assert len(cells) > max(len(a.occupancy.cells()) for a in alone)


def test_trajectories_must_match_the_sequences(two_vehicles) -> None:
    v1 = TumSequence(two_vehicles[0])
    with pytest.raises(ValueError, match="1 trajectories for 2 sequences"):
        build_from_sequences([v1, v1], [v1.groundtruth], progress=False)
    with pytest.raises(ValueError, match="no sequences"):
        build_from_sequences([], progress=False)


def test_cli_maps_two_vehicles_tracked_in_one_slam_map(two_vehicles, tmp_path) -> None:
    """`mavcore map V1 V2 --slam`: both tracked in one SLAM map (vehicle 2 joins by
    relocalization), each vehicle's frames placed by its own SLAM poses in the finished
    map (its refined trajectory)."""
    out = tmp_path / "map"
    args = ["map", *map(str, two_vehicles), "--slam", "--no-progress", "--out", str(out)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "v2: 30 of 30 frames tracked" in result.output and "frames taken" in result.output
    for name in ("dense.ply", "sparse.ply", "occupancy.bt", "cubes.txt", "map.png"):
        assert (out / name).is_file()
    # Into the true world by the SLAM's origin, vehicle 1's first camera (positions
    # alone fix the orientation poorly over this short motion): the dense map of both
    # vehicles lies on the true surfaces (measured p95 2.6 mm, max 5 mm; placed
    # by positions-only alignment 1-1.3 cm; a frame seen through the other camera is
    # off by centimetres).
    seqs = [TumSequence(p) for p in two_vehicles]
    first = read_tum_trajectory(out / "slam_vehicle1.txt")
    T_world_slam = seqs[0].groundtruth.interpolate(first.timestamps[:1])[0] @ invert_pose(
        first.poses[0]
    )
    v = read_ply(out / "dense.ply")
    points = np.column_stack([v["x"], v["y"], v["z"]]).astype(float)
    points = points @ T_world_slam[:3, :3].T + T_world_slam[:3, 3]
    d = load_scene(two_vehicles[0]).distance_to_surface(points)
    assert np.percentile(d, 95) < 0.005 and np.max(d) < 0.015


def test_cli_takes_one_trajectory_per_sequence(two_vehicles, tmp_path) -> None:
    gt = two_vehicles[0] / "groundtruth.txt"
    args = ["map", *map(str, two_vehicles), "-t", str(gt), "--out", str(tmp_path)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2
    assert "1 --trajectory for 2 sequences" in result.output
