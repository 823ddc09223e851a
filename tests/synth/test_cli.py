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
    assert len(list((out / "rgb").glob("*.jpg"))) == 2  # JPEG colour, as 7-Scenes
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
    forced = subprocess.run([*busy.args, "--overwrite"], capture_output=True, text=True)
    assert forced.returncode != 0 and "refusing" in forced.stderr
    assert (tmp_path / "full" / "keep.txt").is_file()


def test_cli_recipe_reproduces_a_sequence_byte_for_byte(tmp_path: Path) -> None:
    runner = CliRunner()
    first = tmp_path / "first"
    again = tmp_path / "again"
    args = ["synth", "xyz", "-o", str(first), "-n", "2", "--camera", "freiburg3", "--no-plot"]
    assert runner.invoke(app, [*args, "--seed", "4"]).exit_code == 0
    result = runner.invoke(
        app, ["synth", "--recipe", str(first / "synth.yaml"), "-o", str(again), "--no-plot"]
    )
    assert result.exit_code == 0, result.output
    files = sorted(p.relative_to(first) for p in first.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(again) for p in again.rglob("*") if p.is_file())
    assert all((first / f).read_bytes() == (again / f).read_bytes() for f in files)
    assert "fx: 535.4" in (first / "camera.yaml").read_text()


def test_cli_recipe_refuses_options_it_would_ignore(tmp_path: Path) -> None:
    recipe = tmp_path / "recipe.yaml"
    recipe.write_text("preset: xyz\nn_frames: 1\n")
    for extra in (
        ["--no-noise"],
        ["--camera", "freiburg1"],
        ["--motion-blur", "0.01"],
        ["--jpeg-quality", "90"],
        ["--no-auto-exposure"],
        ["mav"],
    ):
        result = CliRunner().invoke(
            app, ["synth", *extra, "--recipe", str(recipe), "-o", str(tmp_path / "out")]
        )
        assert result.exit_code != 0
        assert "would be ignored" in str(result.exception), extra
        assert not (tmp_path / "out").exists()
