"""The mapping pipeline on a real Kinect frame (TUM freiburg1_xyz excerpt)."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.geometry import invert_pose
from mavcore.io.tum import TumSequence
from mavcore.mapping import Occupancy, build_from_sequence, depth_to_cloud, read_ply

pytestmark = pytest.mark.realdata


def test_real_frame_maps_in_front_of_the_camera(tum_fr1_xyz_excerpt, tmp_path):
    seq = TumSequence(tum_fr1_xyz_excerpt)
    builder = build_from_sequence(seq, progress=False)
    assert builder.stats.frames_taken == len(seq) == 1
    depth = seq.load_depth(0)
    sampled = depth_to_cloud(depth, seq.camera, np.eye(4))  # (3.12) defaults
    assert 0 < builder.stats.points == len(sampled) < 0.02 * np.count_nonzero(depth)
    # Back in the camera frame every point is in front of it, within the Kinect's range.
    T_world_cam = seq.groundtruth.interpolate(seq.frames[0].t_depth)[0]
    p = builder.dense.points.astype(float) @ invert_pose(T_world_cam)[:3, :3].T
    p += invert_pose(T_world_cam)[:3, 3]
    assert np.all((p[:, 2] > 0.3) & (p[:, 2] < 10.0))
    paths = builder.write(tmp_path)
    assert len(read_ply(paths["dense"])) == builder.stats.points
    # The camera's own cell is free space, seen through by every ray.
    assert builder.occupancy.state_at(T_world_cam[:3, 3])[0] == Occupancy.FREE


@pytest.mark.realdata
def test_cli_map_on_euroc(euroc_v101, tmp_path):
    """`mavcore map` on an EuRoC folder: stereo depth posed by the camera's ground truth."""
    from mavcore.cli.main import app
    from typer.testing import CliRunner

    out = tmp_path / "map"
    result = CliRunner().invoke(
        app, ["map", str(euroc_v101), "--out", str(out), "--max-frames", "5", "--no-progress"]
    )
    assert result.exit_code == 0, result.output
    for name in ("dense.ply", "occupancy.bt", "cubes.txt", "map.png", "config.yaml"):
        assert (out / name).is_file(), name
    assert "5 taken" in result.output
