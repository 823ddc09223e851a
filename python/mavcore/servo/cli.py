"""``mavcore scenario swoop|hover|moving-target``: the IBVS grasping scenarios (thesis 2.9-2.10)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional

import typer
from rich.console import Console
from rich.table import Table

from mavcore.cli.options import no_progress_option, out_option

if TYPE_CHECKING:
    from mavcore.servo.scenarios import ScenarioName

console = Console()


def _run(
    name: ScenarioName,
    out: Path,
    config: Optional[Path],
    tracker: Optional[bool],
    delay_ms: Optional[float],
    noise: Optional[float],
    initial_error: Optional[float],
    sweep: bool,
    no_progress: bool = False,
) -> None:
    from mavcore.servo.report import write_outputs
    from mavcore.servo.scenarios import (
        ServoScenarioConfig,
        robustness_sweep,
        run_scenario,
    )

    cfg = ServoScenarioConfig.load(config)
    # The swoop flies with the tracker in the loop unless told otherwise (thesis 2.10).
    if tracker is None and name == "swoop" and config is None:
        tracker = True
    updates: dict[str, Any] = {} if tracker is None else {"tracker": tracker}
    if delay_ms is not None:
        updates["delay"] = delay_ms / 1e3
    if noise is not None:
        updates["noise"] = noise
    if initial_error is not None:
        updates["initial_error"] = initial_error
    cfg = ServoScenarioConfig.model_validate({**cfg.model_dump(), **updates})
    from mavcore.report import progress_bar
    from mavcore.servo.scenarios import build_trajectory

    duration = build_trajectory(name, cfg).duration + (cfg.hold if name == "swoop" else 0.0)
    with progress_bar(not no_progress, transient=True) as bar:
        task = bar.add_task(
            f"{name} ({'tracker' if cfg.tracker else 'geometric'} measurement), sim s",
            total=duration,
        )
        outcome = run_scenario(name, cfg, progress=lambda t: bar.update(task, completed=t))
    files = write_outputs(outcome, cfg, out)
    table = Table(title=f"mavcore scenario {name}")
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key, value in outcome.metrics.items():
        table.add_row(key, f"{value:.4g}" if isinstance(value, float) else str(value))
    console.print(table)
    if outcome.result.failed:
        console.print(f"[red]run stopped: {outcome.result.failed}[/red]")
    console.print("stability conditions (sufficient, thesis A.1):\n" + str(outcome.stability))
    if sweep:
        delays = [0.0, 0.01, 0.02, 0.04, 0.06, 0.08, 0.1, 0.15]
        noises = [0.0, 3e-4, 1e-3, 2e-3, 3e-3]
        with progress_bar(not no_progress, transient=True) as bar:
            task = bar.add_task("delay x noise sweep", total=len(delays) * len(noises))
            rows = robustness_sweep(cfg, delays, noises, name, progress=lambda: bar.advance(task))
        sweep_table = Table(title="converged? (image RMSE) by delay and noise")
        sweep_table.add_column("delay [ms]")
        for n in noises:
            sweep_table.add_column(f"noise {n:g}", justify="right")
        lines = ["delay_ms,noise,converged,image_rmse,z_rmse,failure"]
        for d in delays:
            cells = []
            for r in rows:
                if r["delay_ms"] == 1e3 * d:
                    cells.append(
                        f"yes ({r['image_rmse']:.2g})" if r["converged"] else "[red]no[/red]"
                    )
                    lines.append(
                        f"{r['delay_ms']:g},{r['noise']:g},{r['converged']},{r['image_rmse']:.6g},"
                        f'{r["z_rmse"]:.6g},"{r["failure"]}"'
                    )
            sweep_table.add_row(f"{1e3 * d:g}", *cells)
        console.print(sweep_table)
        (out / "robustness.csv").write_text("\n".join(lines) + "\n")
        files.append(out / "robustness.csv")
    console.print("wrote " + ", ".join(str(f) for f in files))


def register(app: typer.Typer, scenario_app: typer.Typer) -> None:
    """Add the servo scenarios to ``mavcore scenario``."""

    def make(name: ScenarioName, help_text: str):
        def command(
            out: Path = out_option(Path(f"out/{name}")),
            config: Optional[Path] = typer.Option(
                None, "--config", "-c", help="ServoScenarioConfig YAML."
            ),
            tracker: Optional[bool] = typer.Option(
                None,
                "--tracker/--no-tracker",
                help="Render images and track the cylinder with the ViSP "
                "tracker in the loop, or measure the exact geometry (default: tracker for swoop).",
            ),
            delay_ms: Optional[float] = typer.Option(
                None, "--delay-ms", help="Measurement delay [ms]."
            ),
            noise: Optional[float] = typer.Option(
                None, "--noise", help="Std of measured calibrated edges."
            ),
            initial_error: Optional[float] = typer.Option(
                None, "--initial-error", help="Initial error per image coordinate."
            ),
            sweep: bool = typer.Option(
                False,
                "--sweep",
                help="Also sweep delay x noise (geometric "
                "measurement) and report where the loop stops converging.",
            ),
            no_progress: bool = no_progress_option(),
        ) -> None:
            _run(name, out, config, tracker, delay_ms, noise, initial_error, sweep, no_progress)

        command.__doc__ = help_text
        scenario_app.command(name)(command)

    make("swoop", "Swooping grasp (Figs 2.16-2.18): 0.5 m of x, 1 m of z, planned in image space.")
    make("hover", "Hover above the cylinder from an initial image error (Fig 2.16).")
    make("moving-target", "Hover above a cylinder moving sinusoidally along x (thesis 2.10).")
