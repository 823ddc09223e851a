"""``mavcore scenario kidnap``: a generated camera maps the desk side of the room, the
lens is covered for a second while it is carried elsewhere in the mapped part, and the
SLAM must publish a right pose on the first frame after (thesis 3.1.3 relocalization)."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from mavcore.cli.main import app
from typer.testing import CliRunner


def test_kidnapped_camera_is_relocalized_on_the_first_frame_after_the_blackout(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("MAVCORE_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "kidnap"
    # 10 frames/s: the sweep turns about 1 degree per frame, the blackout is frames 59-69;
    # 320x240 renders four times faster than the full camera.
    args = ["scenario", "kidnap", "--trials", "1", "--fps", "10", "--scale", "0.5"]
    args += ["--out", str(out)]
    result = CliRunner().invoke(app, [*args, "--no-progress"])
    assert result.exit_code == 0, result.output
    metrics = yaml.safe_load((out / "metrics.yaml").read_text())
    assert metrics["trials"] == 1
    assert metrics["success_within_1_frame"] == 1.0
    assert metrics["wrong_accepted_rate"] == 0.0
    assert metrics["wrong_pose_rate_after"] == 0.0
    assert metrics["recovery_error_m_max"] < 0.01  # measured 0.0038 m
    assert (out / "trials.csv").is_file() and (out / "config.yaml").is_file()
    bad = CliRunner().invoke(app, ["scenario", "kidnap", "--mode", "stereo", "--out", str(out)])
    assert bad.exit_code != 0
