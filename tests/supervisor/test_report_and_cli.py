"""The scenario commands are registered, and the report writes the metrics and tables."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from mavcore.cli.main import app
from mavcore.supervisor.report import metrics, run_row, write_table, write_yaml
from mavcore.supervisor.scenarios import RunResult
from typer.testing import CliRunner

METRIC_KEYS = {
    "runs",
    "successes",
    "collisions",
    "min_clearance_m",
    "planning_ms_p95",
    "replanning_ms_p95",
    "replans_mean",
    "path_length_m_mean",
    "execution_time_s_mean",
}


def test_scenario_commands_are_registered():
    runner = CliRunner()
    for name in ("replan", "wide-area", "inspection", "docking"):
        out = runner.invoke(app, ["scenario", name, "--help"])
        assert out.exit_code == 0, out.output
        assert "--runs" in out.output and "--out" in out.output


def _result(replans_ms, plan_ms=(5.0,), ok=True):
    return RunResult(ok, 0, 0.4, list(plan_ms), list(replans_ms), len(replans_ms), 4.5, 30.0)


def test_metrics_and_tables(tmp_path: Path):
    results = [_result([10.0, 20.0]), _result([], ok=False)]
    m = metrics(results, coverage=0.97)
    assert METRIC_KEYS <= set(m) and m["coverage"] == 0.97
    assert m["runs"] == 2 and m["successes"] == 1 and m["replans_mean"] == 1.0
    assert m["replanning_ms_p95"] == np.percentile([10.0, 20.0], 95)
    assert run_row(results[0]) == {"T_p": 0.005, "T_r": 0.03, "T_e": 30.0, "L_p": 4.5, "N_r": 2.0}
    write_yaml(tmp_path / "metrics.yaml", m)
    assert yaml.safe_load((tmp_path / "metrics.yaml").read_text())["collisions"] == 0
    md = write_table(tmp_path, "t", ["a", "b"], [["x", 1.5], ["y", None]], "caption")
    assert "| x | 1.500 |" in md and "| y | - |" in md
    assert (tmp_path / "t.csv").read_text().splitlines() == ["a,b", "x,1.500", "y,-"]
