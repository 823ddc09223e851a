"""The ``mavcore slam`` command and the real EuRoC V1_01 frames."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from mavcore.io.sequence import open_sequence
from mavcore.slam import SlamConfig
from mavcore.slam.run import run_slam
from typer.testing import CliRunner


def test_cli_writes_trajectory_timings_metrics_and_plot(xyz_clean: Path, tmp_path: Path) -> None:
    from mavcore.cli.main import app

    out = tmp_path / "out"
    config = tmp_path / "slam.yaml"
    SlamConfig(mode="depth-every-frame").to_yaml(config)
    result = CliRunner().invoke(
        app,
        [
            "slam",
            str(xyz_clean),
            "--config",
            str(config),
            "--out",
            str(out),
            "--no-progress",
            "--save-map",
            str(tmp_path / "map.mavmap"),
        ],
    )
    assert result.exit_code == 0, result.output
    for name in ("trajectory.txt", "timings.csv", "metrics.yaml", "trajectory.png", "config.yaml"):
        assert (out / name).is_file(), name
    metrics = yaml.safe_load((out / "metrics.yaml").read_text())
    assert metrics["mode"] == "depth-every-frame"
    assert metrics["tracked"] == metrics["frames"] == 60
    assert metrics["ate_rmse_m"] < 0.005
    assert (tmp_path / "map.mavmap").is_file()
    bad = CliRunner().invoke(app, ["slam", str(xyz_clean), "--mode", "stereo", "--out", str(out)])
    assert bad.exit_code != 0


def _rotated_views(seq, total_deg: float):
    """The sequence seen by a virtual camera at the same centre, panned about its y
    axis by a ramp from 0 to ``total_deg``: for a rotation about the centre the real
    image maps exactly by the homography K R K^-1 (any scene depth), and depth z by
    z * r'_z / r_z. The ground truth turns with it. The real EuRoC excerpt stands
    still (2.3 mm, 0.2 deg): only a known motion of the real images lets a tracker
    that never moves fail."""
    from dataclasses import replace

    import cv2
    from scipy.spatial.transform import Rotation

    cam = seq.camera
    n = len(seq)
    angles = np.radians(total_deg) * np.arange(n) / (n - 1)
    rotations = Rotation.from_rotvec(np.outer(angles, [0.0, 1.0, 0.0])).as_matrix()
    u, v = np.meshgrid(np.arange(cam.width), np.arange(cam.height))
    rays_virtual = np.stack([(u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, np.ones(u.shape)], -1)

    def load(k: int):
        t, gray, depth = seq.load(k)
        r = rays_virtual @ rotations[k].T  # the virtual ray in the real camera
        map_x = (cam.fx * r[..., 0] / r[..., 2] + cam.cx).astype(np.float32)
        map_y = (cam.fy * r[..., 1] / r[..., 2] + cam.cy).astype(np.float32)
        gray = cv2.remap(gray, map_x, map_y, cv2.INTER_LINEAR)
        z = cv2.remap(depth, map_x, map_y, cv2.INTER_NEAREST)
        return t, gray, (z / r[..., 2]).astype(np.float32)

    T_real_virtual = np.tile(np.eye(4), (n, 1, 1))
    T_real_virtual[:, :3, :3] = rotations
    return replace(seq, load_frame=load), T_real_virtual


def _angle_deg(R: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(np.clip((np.trace(R, axis1=-2, axis2=-1) - 1) / 2, -1, 1)))


@pytest.mark.realdata
def test_euroc_v101_pan_is_tracked_without_loss_or_drift(euroc_v101: Path) -> None:
    seq, T_real_virtual = _rotated_views(open_sequence(euroc_v101), total_deg=6.0)
    assert len(seq) == 95
    run = run_slam(seq, SlamConfig(mode="rgbd"), progress=False)
    assert run.count("ok") == 95, f"{run.count('lost')} lost"
    # Drift: camera motion from the first frame, estimate against ground truth.
    est = run.trajectory
    gt = seq.groundtruth.interpolate(est.timestamps) @ T_real_virtual
    d_est = np.linalg.inv(est.poses[0]) @ est.poses
    d_gt = np.linalg.inv(gt[0]) @ gt
    drift = np.linalg.norm(d_est[:, :3, 3] - d_gt[:, :3, 3], axis=1)
    assert drift.max() < 0.007, f"drift {drift.max():.4f} m"  # measured 4.1-4.7 mm
    # The 6 degree pan is followed (measured error 0.22 deg); a tracker that never
    # moves is 6 degrees off.
    turn = _angle_deg(np.swapaxes(d_est[:, :3, :3], 1, 2) @ d_gt[:, :3, :3])
    assert _angle_deg(d_gt[-1, :3, :3]) > 5.9
    assert turn.max() < 0.35, f"rotation error {turn.max():.3f} deg"
