"""``mavcore scenario corridor`` and ``mavcore scenario velocity`` (thesis 2.1-2.3)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer


def _progress_bar():
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.percentage:>3.0f}%"),
        TimeElapsedColumn(),
    )


def _fmt(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.3f}"
    return str(value)


def write_corridor_outputs(runs: list, out: Path) -> dict:
    """metrics.yaml, one CSV per run and the PNG figures of thesis 2.3."""
    import numpy as np
    import yaml

    from mavcore.flow.plots import (
        plot_corridor_path,
        plot_corridor_speed,
        plot_direction_correction,
    )

    out.mkdir(parents=True, exist_ok=True)
    metrics = {}
    for run in runs:
        name = (
            "with_correction"
            if run.config.navigation.direction_correction
            else "without_correction"
        )
        metrics[name] = run.metrics
        table = np.column_stack([run.t, run.p, run.v])
        np.savetxt(
            out / f"{name}_state.csv",
            table,
            delimiter=",",
            fmt="%.6f",
            header="t,x,y,z,vx,vy,vz (true, world frame: x along, y right, z down)",
        )
        frames = np.column_stack(
            [
                run.frame_t,
                run.frame_p[:, :2],
                run.v_true,
                run.v_est,
                run.d_left,
                run.d_right,
                run.e_lateral,
                run.delta_psi,
                run.psi_planned,
                run.f_cruise,
                run.f_lateral,
            ]
        )
        np.savetxt(
            out / f"{name}_frames.csv",
            frames,
            delimiter=",",
            fmt="%.6f",
            header="t,x,y,v_true_x,v_true_y,v_true_z,v_est_x,v_est_y,v_est_z,d_left,d_right,"
            "e_lateral,delta_psi,psi_planned,f_cruise,f_lateral (body frame velocities)",
        )
    (out / "metrics.yaml").write_text(yaml.safe_dump(metrics, sort_keys=False))
    runs[0].config.to_yaml(out / "config.yaml")
    plot_corridor_path(runs, out / "path.png")
    plot_corridor_speed(runs, out / "speed.png")
    if any(r.config.navigation.direction_correction for r in runs):
        plot_direction_correction(runs, out / "direction_correction.png")
    return metrics


def register(app: typer.Typer, scenario_app: typer.Typer) -> None:
    """Add the flow-navigation scenarios to the CLI."""

    @scenario_app.command("corridor")
    def corridor(
        out: Path = typer.Option(..., "--out", "-o", help="output folder (metrics, CSV, PNG)"),
        no_direction_correction: bool = typer.Option(
            False, "--no-direction-correction", help="lateral control only, no (2.20)-(2.21)"
        ),
        narrow: bool = typer.Option(
            False, "--narrow", help="the narrower corridor of Figs 2.10-2.11"
        ),
        camera: bool = typer.Option(
            False,
            "--camera",
            help="camera in the loop: rendered walls + LK instead of simulated points",
        ),
        compare: bool = typer.Option(
            True, "--compare/--no-compare", help="also fly the other direction-correction mode"
        ),
        seed: int = typer.Option(0, "--seed", "-s", min=0, help="seed of features and noise"),
        config: Optional[Path] = typer.Option(
            None, "--config", "-c", help="CorridorConfig YAML (flags override it)"
        ),
    ) -> None:
        """Fly the 25 m corridor of thesis 2.3 with flow-based reactive navigation.

        Writes path.png (Figs 2.8/2.10), speed.png (2.9/2.11), direction_correction.png
        (2.12), metrics.yaml (clearance, collisions, speeds, completion time) and CSVs."""
        from rich.console import Console
        from rich.table import Table

        from mavcore.flow.corridor import CorridorConfig, run_corridor

        base = CorridorConfig.from_yaml(config) if config else CorridorConfig()
        base.seed = seed
        base.corridor = "narrow" if narrow else base.corridor
        base.sensing = "camera" if camera else base.sensing
        modes = [not no_direction_correction] + ([no_direction_correction] if compare else [])
        runs = []
        with _progress_bar() as progress:
            for dc in modes:
                cfg = base.model_copy(deep=True)
                cfg.navigation.direction_correction = dc
                label = f"{'with' if dc else 'without'} correction"
                task = progress.add_task(label, total=1.0)
                runs.append(
                    run_corridor(cfg, progress=lambda f, t=task: progress.update(t, completed=f))
                )
                progress.update(task, completed=1.0)
        metrics = write_corridor_outputs(runs, out)
        table = Table(
            title=f"corridor '{base.corridor}', {runs[0].config.sensing_label}, seed {seed}"
        )
        table.add_column("metric")
        for name in metrics:
            table.add_column(name.replace("_", " "))
        for key in next(iter(metrics.values())):
            table.add_row(key, *[_fmt(m[key]) for m in metrics.values()])
        Console().print(table)
        typer.echo(f"wrote {out}")

    @scenario_app.command("velocity")
    def velocity(
        out: Path = typer.Option(Path("out/velocity"), "--out", "-o", help="output folder"),
        seeds: int = typer.Option(5, "--seeds", min=1, help="random trajectories per case"),
        bearing_noise: float = typer.Option(
            2e-4, "--bearing-noise", min=0.0, help="feature noise (rad)"
        ),
        acc_noise: float = typer.Option(
            0.02, "--acc-noise", min=0.0, help="accelerometer noise (m/s^2)"
        ),
        gyro_noise: float = typer.Option(0.002, "--gyro-noise", min=0.0, help="gyro noise (rad/s)"),
    ) -> None:
        """Fig 2.5: closed-form velocity for (n_s, n_f) = (2,1), (2,2), (3,1), T = 10 ms, N = 10.

        Also solves a noise-weighted, bias-corrected (3,8) case. Writes velocity_cases.png
        (estimate and error over time) and rmse.yaml (the table printed)."""
        import yaml
        from rich.console import Console
        from rich.table import Table

        from mavcore.flow.plots import plot_velocity_cases
        from mavcore.flow.velocity_scenario import VelocityScenarioConfig, run_velocity_scenario

        cfg = VelocityScenarioConfig(
            seeds=seeds, bearing_noise_rad=bearing_noise, acc_noise=acc_noise, gyro_noise=gyro_noise
        )
        with _progress_bar() as progress:
            task = progress.add_task("Fig 2.5 cases", total=1.0)
            results = run_velocity_scenario(
                cfg, progress=lambda f: progress.update(task, completed=f)
            )
        out.mkdir(parents=True, exist_ok=True)
        rows = [r.summary() for r in results]
        (out / "rmse.yaml").write_text(
            yaml.safe_dump({"config": cfg.model_dump(mode="json"), "cases": rows}, sort_keys=False)
        )
        plot_velocity_cases(results, out / "velocity_cases.png")
        table = Table(title=f"closed-form velocity, {seeds} trajectories x 10 s (errors in m/s)")
        for col in rows[0]:
            table.add_column(col)
        for row in rows:
            table.add_row(*[_fmt(v) for v in row.values()])
        Console().print(table)
        typer.echo(f"wrote {out}")
