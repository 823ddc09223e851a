"""CLI smoke tests: help everywhere, real commands, one-line errors with non-zero exit."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mavcore.geometry import euler_zyx_to_rotation, make_pose
from mavcore.io.trajectory import Trajectory, write_tum_trajectory


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "mavcore", *args], capture_output=True, text=True, timeout=120
    )


def test_help_lists_commands() -> None:
    out = run("--help")
    assert out.returncode == 0
    for command in ("info", "eval", "scenario"):
        assert command in out.stdout
    for command in ("info", "eval"):
        assert run(command, "--help").returncode == 0


def test_eval_prints_table_and_plot(tmp_path: Path) -> None:
    t = np.arange(0, 5, 0.05)
    poses = np.stack(
        [
            make_pose(euler_zyx_to_rotation(0, 0, 0.2 * x), [np.sin(x), np.cos(x), 0.1 * x])
            for x in t
        ]
    )
    write_tum_trajectory(tmp_path / "gt.txt", Trajectory(t, poses))
    noisy = poses.copy()
    noisy[:, :3, 3] += np.random.default_rng(0).normal(0, 0.01, (len(t), 3))
    write_tum_trajectory(tmp_path / "est.txt", Trajectory(t, noisy))
    out = run(
        "eval",
        str(tmp_path / "gt.txt"),
        str(tmp_path / "est.txt"),
        "--plot",
        str(tmp_path / "p.png"),
    )
    assert out.returncode == 0, out.stderr
    assert "ATE" in out.stdout and "RPE / frame" in out.stdout
    assert (tmp_path / "p.png").stat().st_size > 10_000


def test_bad_input_gives_one_line_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.txt"
    bad.write_text("1.0 0 0 0 0 0 0 1\n0.5 0 0 0 0 0 0 1\n")
    out = run("eval", str(bad), str(bad))
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and f"{bad}:2" in lines[0] and "increasing" in lines[0]
    missing = run("info", str(tmp_path / "nothing"))
    assert missing.returncode == 2 and "not found" in missing.stderr


def test_info_on_real_euroc(euroc_v101: Path) -> None:
    out = run("info", str(euroc_v101))
    assert out.returncode == 0, out.stderr
    assert "95 frames" in out.stdout and "29120 samples" in out.stdout


def test_usage_errors_exit_2() -> None:
    assert run("eval").returncode == 2
    assert run("no-such-command").returncode == 2


def test_validation_errors_are_reported_on_one_line() -> None:
    from mavcore.config import ConfigModel
    from mavcore.errors import one_line_reason
    from pydantic import Field, ValidationError

    class Options(ConfigModel):
        rate: float = Field(1.0, gt=0)
        count: int = 1

    try:
        Options(rate=-1.0, count="many")  # type: ignore[arg-type]
    except ValidationError as exc:
        reason = one_line_reason(exc)
    assert "\n" not in reason
    assert reason.startswith("Options: rate: ") and "greater than 0" in reason
    assert reason.endswith("(and 1 more)")


def test_demo_refuses_a_bad_mode_before_rendering(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from mavcore.cli.main import app
    from pydantic import ValidationError
    from typer.testing import CliRunner

    monkeypatch.setenv("MAVCORE_CACHE", str(tmp_path / "cache"))
    result = CliRunner().invoke(app, ["demo", "--mode", "bogus", "--out", str(tmp_path)])
    assert isinstance(result.exception, ValidationError)
    assert "mode" in str(result.exception)
    assert not (tmp_path / "cache" / "synth").exists()  # nothing rendered first


def test_eval_reads_asl_csv_ground_truth(euroc_v101: Path) -> None:
    # The same vicon2gt trajectory in ASL csv (ns, q_wxyz) and TUM txt (s, q_xyzw): a
    # reader that mixed the quaternion order or the time unit would leave pairs unmatched
    # or an error far above the files' 6-digit rounding (no alignment to hide it).
    import re

    from mavcore.io.euroc import read_asl_groundtruth
    from scipy.spatial.transform import Rotation

    gt = euroc_v101 / "groundtruth" / "V1_01_easy_vicon2gt_asl.csv"
    tum = euroc_v101 / "groundtruth" / "V1_01_easy_vicon2gt_tum.txt"
    out = run("eval", str(gt), str(tum), "--align", "none")
    assert out.returncode == 0, out.stderr
    cells = r"\s*│\s*([\d.]+)" * 4 + r"\s*│\s*(\d+)"
    rows = {
        name: [float(v) for v in values[:4]] + [int(values[4])]
        for name, *values in re.findall(r"(ATE|RPE / frame)" + cells, out.stdout)
    }
    assert rows["ATE"] == [0.0, 0.0, 0.0, 0.0, 2895], out.stdout  # every pose paired
    assert rows["RPE / frame"] == [0.0, 0.0, 0.0, 0.0, 2894], out.stdout
    # The first row's values, as written in the csv.
    traj, velocity = read_asl_groundtruth(gt)
    assert len(traj) == 2895
    assert traj.timestamps[0] == pytest.approx(1403715273.262142976, abs=1e-6)
    np.testing.assert_allclose(traj.poses[0, :3, 3], [0.878895, 2.1834, 0.948427])
    q_xyzw = [-0.824237, -0.106942, -0.551702, 0.069433]
    np.testing.assert_allclose(
        traj.poses[0, :3, :3], Rotation.from_quat(q_xyzw).as_matrix(), atol=1e-6
    )
    np.testing.assert_allclose(velocity[0], [0.00157587, 0.00179383, -0.00231615])
