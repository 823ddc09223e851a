"""`mavcore synth` through the real CLI entry point."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from mavcore.cli.main import app
from typer.testing import CliRunner


def test_cli_writes_a_tum_folder(tmp_path: Path) -> None:
    out = tmp_path / "seq"
    result = CliRunner().invoke(
        app, ["synth", "floor", "--out", str(out), "--frames", "2", "--seed", "3"]
    )
    assert result.exit_code == 0, result.output
    for name in (
        "rgb.txt",
        "depth.txt",
        "groundtruth.txt",
        "imu.txt",
        "accelerometer.txt",
        "camera.yaml",
        "imu.yaml",
        "synth.yaml",
    ):
        assert (out / name).is_file(), name
    assert len(list((out / "rgb").glob("*.png"))) == 2
    assert (out / "overview.png").stat().st_size > 10_000
    assert f"wrote {out}" in result.output
    assert len(list((out / "depth").glob("*.png"))) == 2


def test_cli_errors_are_one_line_and_non_zero(tmp_path: Path) -> None:
    bad = subprocess.run(
        [sys.executable, "-m", "mavcore", "synth", "nowhere", "--out", str(tmp_path / "x")],
        capture_output=True,
        text=True,
    )
    assert bad.returncode != 0
    assert "unknown synth preset 'nowhere'" in bad.stderr
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "keep.txt").write_text("x")
    busy = subprocess.run(
        [
            sys.executable,
            "-m",
            "mavcore",
            "synth",
            "xyz",
            "--out",
            str(tmp_path / "full"),
            "-n",
            "1",
        ],
        capture_output=True,
        text=True,
    )
    assert busy.returncode != 0 and "not empty" in busy.stderr
    assert (tmp_path / "full" / "keep.txt").is_file()
