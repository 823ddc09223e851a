"""``mavcore scenario corridor`` / ``velocity`` end to end (real runs, small)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import yaml


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "mavcore", "scenario", *args],
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_corridor_command_writes_figures_and_metrics(tmp_path: Path) -> None:
    # Seed 3 of the narrow corridor without direction correction hit the wall at 0.5 s
    # before the PD (2.23) kept its saturated impulse and a blind side its last distance.
    out = run(
        "corridor", "--out", str(tmp_path), "--narrow", "--seed", "3",
        "--no-direction-correction", "--no-compare",
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    metrics = yaml.safe_load((tmp_path / "metrics.yaml").read_text())
    assert set(metrics) == {"without_correction"}  # the two flags are honoured
    m = metrics["without_correction"]
    assert m["collisions"] == 0 and m["completed"] and m["min_clearance_m"] > 0.15
    for name in ("path.png", "speed.png", "config.yaml", "without_correction_frames.csv"):
        assert (tmp_path / name).stat().st_size > 0
    assert not (tmp_path / "direction_correction.png").exists()  # nothing to plot
    assert "min_clearance_m" in out.stdout


def test_velocity_command_writes_rmse_table(tmp_path: Path) -> None:
    out = run("velocity", "--out", str(tmp_path), "--seeds", "1")
    assert out.returncode == 0, out.stderr
    rows = yaml.safe_load((tmp_path / "rmse.yaml").read_text())["cases"]
    assert [r["case"] for r in rows][:3] == ["n_s=2, n_f=1", "n_s=2, n_f=2", "n_s=3, n_f=1"]
    assert (tmp_path / "velocity_cases.png").stat().st_size > 0


def test_bad_config_is_a_one_line_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("corridor: thesis\nnot_a_field: 3\n")
    out = run("corridor", "--out", str(tmp_path / "o"), "--config", str(bad))
    assert out.returncode != 0
    assert "bad.yaml" in out.stderr and "not_a_field" in out.stderr
