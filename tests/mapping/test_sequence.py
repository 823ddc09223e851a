"""End to end on a generated sequence: mavcore.synth -> TumSequence -> maps -> files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mavcore.cli.main import app
from mavcore.io.trajectory import Trajectory
from mavcore.io.tum import TumSequence
from mavcore.mapping import (
    CubeState,
    MapBuilder,
    MappingConfig,
    OccupancyMap,
    build_from_sequence,
    frame_poses,
    read_ply,
)
from mavcore.mapping.plots import view_basis
from mavcore.synth import generate_sequence, load_scene
from scipy.spatial import cKDTree
from typer.testing import CliRunner

from .conftest import HALF_SUBSAMPLING, SMALL_CAMERA

HALF = MappingConfig(subsampling=HALF_SUBSAMPLING)


@pytest.fixture(scope="session")
def exact_xyz(tmp_path_factory: pytest.TempPathFactory) -> Path:
    # Hand-held in front of the desk, from 3 s on (moving), 1.5 s of frames.
    out = tmp_path_factory.mktemp("mapping") / "xyz"
    return generate_sequence(
        "xyz", out, seed=3, n_frames=45, noise=False, camera=SMALL_CAMERA, first_frame_s=3.0
    )


@pytest.fixture(scope="session")
def xyz_map(exact_xyz: Path) -> MapBuilder:
    return build_from_sequence(TumSequence(exact_xyz), config=HALF, progress=False)


def points_of(ply: Path) -> np.ndarray:
    v = read_ply(ply)
    return np.column_stack([v["x"], v["y"], v["z"]]).astype(float)


def test_map_is_on_the_true_surfaces(exact_xyz, xyz_map):
    s = xyz_map.stats
    assert s.frames_in == 45 and s.frames_without_pose == 0
    assert 10 <= s.frames_taken < 45  # (3.13) took 10-20 of the 30 frames a second
    d = load_scene(exact_xyz).distance_to_surface(xyz_map.dense.points)
    # Exact data: only the depth PNG's 0.2 mm quantization is left (max ~0.11 mm). A
    # principal point off by one pixel gives p95 7 mm, a pose one frame late p95 4 mm,
    # so a centimetre bound would let both through.
    assert np.mean(d) < 0.0002 and np.percentile(d, 95) < 0.0005 and np.max(d) < 0.001


def test_outputs_are_written_and_read_back(xyz_map, tmp_path):
    sparse = np.random.default_rng(0).normal(size=(50, 6))
    paths = xyz_map.write(tmp_path, sparse_points=sparse[:, :3])
    assert set(paths) == {"dense", "sparse", "occupancy", "cubes", "picture", "config"}
    assert len(read_ply(paths["dense"])) == xyz_map.stats.points == len(xyz_map.dense)
    assert len(read_ply(paths["sparse"])) == 50
    back = OccupancyMap.load(paths["occupancy"])
    assert len(back.cells()) == len(xyz_map.occupancy.cells())
    assert paths["picture"].stat().st_size > 10_000
    assert MappingConfig.from_yaml(paths["config"]) == HALF


def test_outliers_make_no_obstacle_in_free_space(exact_xyz):
    """1% of the pixels of every taken frame get a random depth in front of the surface."""
    seq = TumSequence(exact_xyz)
    scene = load_scene(exact_xyz)
    clean = build_from_sequence(seq, config=HALF, progress=False)
    rng = np.random.default_rng(7)
    noisy = MapBuilder(seq.camera, HALF)
    times = np.array([f.t_depth for f in seq.frames])
    poses = seq.groundtruth.interpolate(times)
    for i in range(0, len(seq), 2):
        depth = seq.load_depth(i)
        bad = (rng.random(depth.shape) < 0.01) & (depth > 0.6)
        depth[bad] = rng.uniform(0.5, depth[bad] - 0.1)
        noisy.add_frame(depth, poses[i], times[i], seq.load_rgb(i))
    half_diagonal = np.sqrt(3) / 2 * noisy.config.cubes.cube_size
    c = noisy.cubes.cubes()
    obstacles = c.centres[c.states == CubeState.OBSTACLE]
    assert len(obstacles) > 0.8 * clean.cubes.cubes().count(CubeState.OBSTACLE)
    assert np.all(scene.distance_to_surface(obstacles) <= half_diagonal + 1e-6)


def test_frames_outside_the_trajectory_are_counted(exact_xyz):
    seq = TumSequence(exact_xyz)
    gt = seq.groundtruth
    t_mid = seq.frames[20].t_depth
    short = Trajectory(gt.timestamps[gt.timestamps <= t_mid], gt.poses[gt.timestamps <= t_mid])
    b = build_from_sequence(seq, short, HALF, progress=False, max_frames=3)
    times = np.array([f.t_depth for f in seq.frames])
    outside = int(np.sum(times > short.timestamps[-1]))
    assert outside >= 24  # frames 21..44 at least
    assert b.stats.frames_without_pose == outside and b.stats.frames_taken == 3


def test_cli_map(exact_xyz, tmp_path):
    sparse = tmp_path / "slam_points.txt"
    np.savetxt(
        sparse,
        np.random.default_rng(1).normal(size=(20, 6)) * [1, 1, 1, 0, 0, 0] + [0, 0, 0, 10, 200, 30],
    )
    config = tmp_path / "map.yaml"
    HALF.to_yaml(config)
    out = tmp_path / "out"
    result = CliRunner().invoke(
        app,
        [
            "map",
            str(exact_xyz),
            "--out",
            str(out),
            "--config",
            str(config),
            "--sparse",
            str(sparse),
            "--max-frames",
            "4",
        ],
    )
    assert result.exit_code == 0, result.output
    for name in ("dense.ply", "sparse.ply", "occupancy.bt", "cubes.txt", "map.png", "config.yaml"):
        assert (out / name).is_file(), name
    assert np.all(read_ply(out / "sparse.ply")["green"] == 200)
    missing = CliRunner().invoke(app, ["map", str(tmp_path / "nowhere"), "--out", str(out)])
    assert missing.exit_code != 0
    # --max-frames -2 used to drop the last two frames silently, 0 to blame the trajectory.
    for bad in ("0", "-2"):
        result = CliRunner().invoke(
            app, ["map", str(exact_xyz), "--out", str(out), "--max-frames", bad]
        )
        assert result.exit_code == 2 and "max-frames" in result.output, result.output
    with pytest.raises(ValueError, match="max_frames must be >= 1"):
        build_from_sequence(TumSequence(exact_xyz), max_frames=-2, progress=False)


def test_occupancy_from_the_full_cloud(exact_xyz):
    seq = TumSequence(exact_xyz)
    scene = load_scene(exact_xyz)
    full_cfg = HALF.model_copy(deep=True)
    full_cfg.occupancy.source = "full"
    full_cfg.occupancy.discretize = True
    sub = build_from_sequence(seq, config=HALF, progress=False, max_frames=6)
    full = build_from_sequence(seq, config=full_cfg, progress=False, max_frames=6)
    assert len(full.dense) == len(sub.dense)  # the dense map stays subsampled
    occupied = full.occupancy.cells()
    assert len(occupied) > len(sub.occupancy.cells())
    assert np.all(scene.distance_to_surface(occupied) <= np.sqrt(3) / 2 * 0.1 + 1e-6)


def test_cli_map_with_slam(exact_xyz, tmp_path):
    """`--slam`: the SLAM's poses place the frames and its points become sparse.ply."""
    config = tmp_path / "map.yaml"
    HALF.to_yaml(config)
    out = tmp_path / "out"
    args = ["map", str(exact_xyz), "--slam", "--out", str(out), "--config", str(config)]
    result = CliRunner().invoke(app, args + ["--max-frames", "5"])
    assert result.exit_code == 0, result.output
    sparse = read_ply(out / "sparse.ply")
    assert len(sparse) > 50
    # The SLAM's world is its first camera; the scene is known in the generator's world,
    # so check the sparse points against the dense ones, which share the SLAM's frame.
    dense = points_of(out / "dense.ply")
    sparse_xyz = np.column_stack([sparse["x"], sparse["y"], sparse["z"]])
    gap, _ = cKDTree(dense).query(sparse_xyz)
    assert np.median(gap) < 0.05
    # With --trajectory the dense map is in that trajectory's world: the SLAM's points
    # must be moved there too (they used to stay in the SLAM's first-camera world).
    gt = str(exact_xyz / "groundtruth.txt")
    result = CliRunner().invoke(app, args + ["--trajectory", gt, "--max-frames", "5"])
    assert result.exit_code == 0, result.output
    sparse = points_of(out / "sparse.ply")
    gap, _ = cKDTree(points_of(out / "dense.ply")).query(sparse)
    assert np.median(gap) < 0.05
    assert np.median(load_scene(exact_xyz).distance_to_surface(sparse)) < 0.05


def test_top_view_of_a_slam_world_looks_down_its_vertical():
    """A SLAM world is its first camera (y down, z forward): its top view must show x
    and the forward z, with -y as height, not the image plane x-y."""
    basis, labels = view_basis((0.0, -1.0, 0.0))
    np.testing.assert_allclose(basis @ basis.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(basis) == pytest.approx(1.0)  # not a mirrored picture
    ahead, above = basis @ [0.0, 0.0, 2.0], basis @ [0.0, -1.0, 0.0]
    np.testing.assert_allclose(ahead, [0.0, 2.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(above, [0.0, 0.0, 1.0], atol=1e-12)
    assert labels == ["x (m)", "z (m)", "-y (m)"]
    basis, labels = view_basis()  # ground truth worlds: z up, the plot axes are x, y, z
    np.testing.assert_array_equal(basis, np.eye(3))
    assert labels == ["x (m)", "y (m)", "z (m)"]
    tilted, _ = view_basis((0.0, 0.3, 1.0))
    assert np.linalg.det(tilted) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="non-zero"):
        view_basis((0.0, 0.0, 0.0))


def test_frames_in_a_trajectory_gap_have_no_pose():
    poses = np.tile(np.eye(4), (4, 1, 1))
    traj = Trajectory(np.array([0.0, 0.1, 1.0, 1.1]), poses)  # 0.9 s lost in the middle
    idx, got = frame_poses([0.0, 0.05, 0.5, 1.05, 1.1, 2.0], traj, max_gap=0.2)
    assert idx.tolist() == [0, 1, 3, 4] and got.shape == (4, 4, 4)
    single = Trajectory(np.array([3.0]), poses[:1])
    assert frame_poses([3.0, 3.1], single)[0].tolist() == [0]
