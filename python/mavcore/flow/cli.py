"""``mavcore scenario corridor`` and ``mavcore scenario velocity`` (thesis 2.1-2.3)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer
from rich.progress import TaskID

from mavcore.cli.options import no_progress_option, out_option


def register(app: typer.Typer, scenario_app: typer.Typer) -> None:
    """Add the flow-navigation scenarios to the CLI."""

    @scenario_app.command("corridor")
    def corridor(
        out: Path = out_option(Path("out/corridor"), "metrics, CSV, PNG"),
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
        no_progress: bool = no_progress_option(),
    ) -> None:
        """Fly the 25 m corridor of thesis 2.3 with flow-based reactive navigation.

        Writes path.png (Figs 2.8/2.10), speed.png (2.9/2.11), direction_correction.png
        (2.12), metrics.yaml (clearance, collisions, speeds, completion time) and CSVs."""
        from rich.console import Console
        from rich.table import Table

        from mavcore.flow.corridor import CorridorConfig, run_corridor
        from mavcore.flow.report import write_corridor_outputs
        from mavcore.report import format_value, progress_bar

        base = CorridorConfig.load(config)
        base.seed = seed
        base.corridor = "narrow" if narrow else base.corridor
        base.sensing = "camera" if camera else base.sensing
        modes = [not no_direction_correction] + ([no_direction_correction] if compare else [])
        runs = []
        with progress_bar(not no_progress) as progress:
            for dc in modes:
                cfg = base.model_copy(deep=True)
                cfg.navigation.direction_correction = dc
                label = f"{'with' if dc else 'without'} correction"
                task = progress.add_task(label, total=1.0)

                def advance(fraction: float, task: TaskID = task) -> None:
                    progress.update(task, completed=fraction)

                runs.append(run_corridor(cfg, progress=advance))
                progress.update(task, completed=1.0)
        metrics = write_corridor_outputs(runs, out)
        table = Table(
            title=f"corridor '{base.corridor}', {runs[0].config.sensing_label}, seed {seed}"
        )
        table.add_column("metric")
        for name in metrics:
            table.add_column(name.replace("_", " "))
        for key in next(iter(metrics.values())):
            table.add_row(key, *[format_value(m[key], ".3f") for m in metrics.values()])
        Console().print(table)
        typer.echo(f"wrote {out}")

    @scenario_app.command("velocity")
    def velocity(
        out: Path = out_option(Path("out/velocity"), "rmse.yaml, velocity_cases.png"),
        seeds: int = typer.Option(5, "--seeds", min=1, help="random trajectories per case"),
        bearing_noise: float = typer.Option(
            2e-4, "--bearing-noise", min=0.0, help="feature noise (rad)"
        ),
        acc_noise: float = typer.Option(
            0.02, "--acc-noise", min=0.0, help="accelerometer noise (m/s^2)"
        ),
        gyro_noise: float = typer.Option(0.002, "--gyro-noise", min=0.0, help="gyro noise (rad/s)"),
        no_progress: bool = no_progress_option(),
    ) -> None:
        """Fig 2.5: closed-form velocity for (n_s, n_f) = (2,1), (2,2), (3,1), T = 10 ms, N = 10.

        Also solves a noise-weighted, bias-corrected (3,8) case. Writes velocity_cases.png
        (estimate and error over time) and rmse.yaml (the table printed)."""
        import yaml
        from rich.console import Console
        from rich.table import Table

        from mavcore.flow.plots import plot_velocity_cases
        from mavcore.flow.velocity_scenario import VelocityScenarioConfig, run_velocity_scenario
        from mavcore.report import format_value, progress_bar

        cfg = VelocityScenarioConfig(
            seeds=seeds, bearing_noise_rad=bearing_noise, acc_noise=acc_noise, gyro_noise=gyro_noise
        )
        with progress_bar(not no_progress) as progress:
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
            table.add_row(*[format_value(v, ".3f") for v in row.values()])
        Console().print(table)
        typer.echo(f"wrote {out}")
