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


@pytest.mark.realdata
def test_euroc_v101_at_rest_is_tracked_without_loss_or_drift(euroc_v101: Path) -> None:
    seq = open_sequence(euroc_v101)
    assert len(seq) == 95
    run = run_slam(seq, SlamConfig(mode="rgbd"), progress=False)
    assert run.count("ok") == 95, f"{run.count('lost')} lost"
    # Drift: camera displacement from the first frame, estimate against ground truth.
    est = run.trajectory
    gt = seq.groundtruth.interpolate(est.timestamps)
    d_est = np.linalg.inv(est.poses[0]) @ est.poses
    d_gt = np.linalg.inv(gt[0]) @ gt
    drift = np.linalg.norm(d_est[:, :3, 3] - d_gt[:, :3, 3], axis=1)
    assert drift.max() < 0.01, f"drift {drift.max():.4f} m"
