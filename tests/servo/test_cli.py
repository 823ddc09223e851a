"""``mavcore scenario swoop|hover|moving-target`` end to end (geometric measurement)."""

from __future__ import annotations

import yaml
from mavcore.cli.main import app
from typer.testing import CliRunner


def test_scenario_swoop_writes_plots_and_metrics(tmp_path):
    out = tmp_path / "swoop"
    result = CliRunner().invoke(app, ["scenario", "swoop", "--no-tracker", "--out", str(out)])
    assert result.exit_code == 0, result.output
    metrics = yaml.safe_load((out / "metrics.yaml").read_text())
    assert metrics["converged"] is True
    assert metrics["image_rmse"] < 0.005
    for name in ("image_features.png", "positions.png", "config.yaml", "stability.txt", "log.npz"):
        assert (out / name).stat().st_size > 0


def test_scenario_moving_target_and_bad_config(tmp_path):
    out = tmp_path / "mt"
    result = CliRunner().invoke(
        app, ["scenario", "moving-target", "--out", str(out), "--delay-ms", "20"]
    )
    assert result.exit_code == 0, result.output
    assert yaml.safe_load((out / "config.yaml").read_text())["delay"] == 0.02
    bad = tmp_path / "bad.yaml"
    bad.write_text("radius: -1\n")
    result = CliRunner().invoke(app, ["scenario", "hover", "--config", str(bad), "--out", str(out)])
    assert result.exit_code != 0
    assert "radius" in str(result.exception) or "radius" in result.output
