"""Scenario of thesis 4.4: time laws, circle, configuration, outputs, CLI, batch/dropout."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mavcore.fusion.models import ImuNoise, Measurements, VisionNoise, simulate_measurements
from mavcore.fusion.report import write_outputs
from mavcore.fusion.runner import run_pareto, run_sckf
from mavcore.fusion.scenario import FusionScenarioConfig, run_scenario
from mavcore.fusion.trajectories import TIME_LAWS, circle_motion, time_law
from typer.testing import CliRunner


@pytest.mark.parametrize("law", TIME_LAWS)
def test_time_laws_go_rest_to_rest_with_consistent_derivatives(law: str) -> None:
    tau = np.linspace(0, 1, 20001)
    s, ds, dds = time_law(law, tau)  # type: ignore[arg-type]
    assert s[0] == pytest.approx(0) and s[-1] == pytest.approx(1)
    assert ds[0] == pytest.approx(0, abs=1e-12) and ds[-1] == pytest.approx(0, abs=1e-12)
    np.testing.assert_allclose(np.gradient(s, tau), ds, atol=2e-3)
    inner = slice(10, -10)  # the trapezoid's acceleration jumps; compare away from the ends
    np.testing.assert_allclose(
        np.gradient(ds, tau)[inner][::50], dds[inner][::50], atol=0.05 * np.abs(dds).max()
    )


def test_circle_is_closed_and_acceleration_is_second_derivative() -> None:
    truth = circle_motion("quintic", 30.0, 0.01, radius=1.5, tilt=np.pi / 9)
    np.testing.assert_allclose(truth.position[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(truth.position[-1], 0.0, atol=1e-9)
    acc = np.gradient(np.gradient(truth.position, 0.01, axis=0), 0.01, axis=0)
    np.testing.assert_allclose(acc[5:-5], truth.acceleration[5:-5], atol=1e-4)
    centre = np.array([-1.5, 0.0, 0.0])
    np.testing.assert_allclose(np.linalg.norm(truth.position - centre, axis=1), 1.5, atol=1e-12)


def test_config_presets_validation_and_yaml(tmp_path: Path) -> None:
    a = FusionScenarioConfig.preset("async")
    assert a.samples_per_frame == 10 and a.sigma_v_max == 4e-4
    assert FusionScenarioConfig.preset("sync").samples_per_frame == 1
    with pytest.raises(ValueError, match="unknown mode"):
        FusionScenarioConfig.preset("fast")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="whole multiple"):
        _ = FusionScenarioConfig(dt_imu=0.03).samples_per_frame
    a.to_yaml(tmp_path / "c.yaml")
    assert FusionScenarioConfig.from_yaml(tmp_path / "c.yaml") == a


def test_small_scenario_writes_tables_and_figures(tmp_path: Path) -> None:
    cfg = FusionScenarioConfig.preset("async").model_copy(update={"runs": 3, "duration_s": 6.0})
    res = run_scenario(cfg, laws=("cubic",), timing=False, prior_sweep=False)
    law = res.laws[0]
    for key in ("vision", "pareto", "sckf", "sckf_known", "vision_debiased"):
        assert law.mean_error[key].shape == (3,) and np.all(np.isfinite(law.mean_error[key]))
    # the visual bias drifts: vision-only error grows about linearly, ~ sqrt(3) b_V per frame
    drift = law.error_norm["vision"][:, -1].mean() / (len(law.t_frames) - 1)
    assert drift == pytest.approx(np.sqrt(3) * cfg.vision_bias, rel=0.2)
    tables, figures = write_outputs(res, tmp_path)
    assert {t.name for t in tables} == {"table4_2", "table4_3", "table_knee_async"}
    for t in tables:
        assert (tmp_path / f"{t.name}.md").read_text().count("\n") == len(t.rows) + 4
        assert (tmp_path / f"{t.name}.csv").is_file()
    assert all(p.is_file() and p.stat().st_size > 10_000 for p in figures)


def _two_runs_with_dropout() -> Measurements:
    truth = circle_motion("cubic", 4.0, 0.02)
    meas = simulate_measurements(
        truth,
        5,
        ImuNoise(0.3, [0.02, 0.03, 0.01]),
        VisionNoise(1e-4, 4e-4, 3e-4, 0.0, 5.0),
        [1.5, 3.0, 0.0],
        2,
        np.random.default_rng(4),
        dropout=0.3,
    )
    assert np.isnan(meas.vision[0]).any() and not np.array_equal(
        np.isnan(meas.vision[0]), np.isnan(meas.vision[1])
    )
    return meas


def _single(meas: Measurements, b: int) -> Measurements:
    pick = slice(b, b + 1)
    return Measurements(
        meas.dt_imu,
        meas.samples_per_frame,
        meas.acc_body[pick],
        meas.euler[pick],
        meas.imu_noise,
        meas.vision[pick],
        meas.vision_var[pick],
        meas.vision_bias,
    )


def test_batched_runs_with_dropouts_equal_single_runs() -> None:
    # each run's missing frames are its own: batching must not mix them
    meas = _two_runs_with_dropout()
    for run in (run_pareto, lambda m: run_sckf(m, 0.0, 1e-3)):
        batch = run(meas)
        for b in range(2):
            np.testing.assert_allclose(
                batch.positions[b], run(_single(meas, b)).positions[0], atol=1e-13
            )


def test_cli_fusion_smoke(tmp_path: Path) -> None:
    from mavcore.cli.main import app

    result = CliRunner().invoke(
        app,
        [
            "scenario",
            "fusion",
            "--runs",
            "2",
            "--no-timing",
            "--recursion-runs",
            "1000",
            "--out",
            str(tmp_path),
        ],
    )
    assert result.exit_code == 0, result.output
    assert (tmp_path / "table4_1.md").is_file() and (tmp_path / "fig4_5_sync_error.png").is_file()
    assert "Table 4.1" in result.output


def test_cli_bad_options_are_value_errors(tmp_path: Path) -> None:
    from mavcore.cli.main import app

    runner = CliRunner()
    bad = runner.invoke(
        app, ["scenario", "fusion-euroc", "--biases", "abc", "--out", str(tmp_path)]
    )
    assert isinstance(bad.exception, ValueError) and "--biases" in str(bad.exception)
    both = runner.invoke(
        app, ["scenario", "fusion", "--both", "--config", str(tmp_path / "c.yaml")]
    )
    assert isinstance(both.exception, ValueError) and "one case" in str(both.exception)


def _fusion_only_app():  # noqa: ANN202 - the fusion commands alone, as main.py registers them
    import typer
    from mavcore.fusion import cli as fusion_cli

    app, scenario_app = typer.Typer(), typer.Typer()
    app.add_typer(scenario_app, name="scenario")
    fusion_cli.register(app, scenario_app)
    return app


def test_cli_config_values_are_not_overridden_by_option_defaults(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # runs/seed/dropout from --config used to be replaced by the options' defaults (50, 0, 0)
    import mavcore.fusion.scenario as scenario

    class Stop(Exception):
        pass

    used: list[FusionScenarioConfig] = []

    def capture(cfg: FusionScenarioConfig, **_: object) -> None:
        used.append(cfg)
        raise Stop  # the configuration is what is under test, not the (long) run

    monkeypatch.setattr(scenario, "run_scenario", capture)
    FusionScenarioConfig(runs=2, seed=5, dropout=0.2).to_yaml(tmp_path / "c.yaml")
    args = ["scenario", "fusion", "--config", str(tmp_path / "c.yaml"), "--out", str(tmp_path)]
    for extra, expected in (([], (2, 5, 0.2)), (["--runs", "3"], (3, 5, 0.2))):
        result = CliRunner().invoke(_fusion_only_app(), args + extra)
        assert isinstance(result.exception, Stop), result.output
        assert (used[-1].runs, used[-1].seed, used[-1].dropout) == expected
    # the help still names the defaults that apply without --config
    wide = {"COLUMNS": "200", "TERMINAL_WIDTH": "200"}
    usage = CliRunner().invoke(_fusion_only_app(), ["scenario", "fusion", "--help"], env=wide)
    usage = usage.output
    assert "(default 50)" in usage and "(default 0)" in usage
    # and a contradicting --async is an error, not silently ignored
    bad = CliRunner().invoke(_fusion_only_app(), args + ["--async"])
    assert isinstance(bad.exception, ValueError) and "--async" in str(bad.exception)


def test_cli_empty_bias_list_is_a_value_error(tmp_path: Path) -> None:
    bad = CliRunner().invoke(
        _fusion_only_app(),
        ["scenario", "fusion-euroc", "--sequence", str(tmp_path), "--biases", ","],
    )
    assert isinstance(bad.exception, ValueError) and "--biases" in str(bad.exception)


def test_step_times_are_thread_cpu_time_around_each_whole_step(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # Table 4.4 compares ~0.05 ms steps on a shared machine: the clock is the thread's
    # CPU time (time descheduled or asleep does not count), read before the step's
    # moments, after them and after the update. Checked exactly with a clock that
    # ticks once per reading instead of against the wall clock.
    import itertools
    import time

    import mavcore.fusion.runner as runner

    assert runner._clock is time.thread_time
    meas = _single(_two_runs_with_dropout(), 0)
    for run in (run_pareto, lambda m: run_sckf(m, 0.0, 1e-3)):
        ticks = itertools.count()
        monkeypatch.setattr(runner, "_clock", lambda ticks=ticks: float(next(ticks)))
        est = run(meas)
        np.testing.assert_array_equal(est.moment_seconds, 1.0)
        np.testing.assert_array_equal(est.step_seconds, 2.0)
        assert next(ticks) == 3 * meas.frames  # no other reading, none skipped


def test_real_imu_figures_name_their_bias_and_dropout(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # the CLI runs three visual biases and plots the first: a figure must say which
    import matplotlib.figure
    from mavcore.fusion.realimu import RealImuConfig, RealImuResult, plot_real_imu

    t = np.arange(5) * 0.05
    paths = np.zeros((5, 3))
    methods = ("vision", "pareto", "sckf", "sckf_known")
    res = RealImuResult(
        config=RealImuConfig(vision_bias=-3e-4, dropout=0.1),
        data=None,  # type: ignore[arg-type]  # the plots use the frames only
        t_frames=t,
        truth_frames=paths,
        error_norm={k: np.ones((2, 5)) for k in methods},
        first_run_positions={k: paths for k in methods},
        step_ms={},
    )
    titles: list[str] = []
    save = matplotlib.figure.Figure.savefig

    def record(fig: matplotlib.figure.Figure, *args: object, **kwargs: object) -> None:
        titles.append(fig.axes[0].get_title())
        save(fig, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", record)
    assert all(p.is_file() for p in plot_real_imu(res, tmp_path))
    assert len(titles) == 2 and all("b_V = -0.30 mm, dropout 10%" in s for s in titles)
