"""``mavcore scenario fusion`` and ``mavcore scenario fusion-euroc``: thesis 4.4 tables and
figures, and the same estimators on the real EuRoC IMU."""

from __future__ import annotations

from pathlib import Path
from typing import Literal, Optional

import typer

from mavcore.cli.options import no_progress_option, out_option


def register(app: typer.Typer, scenario_app: typer.Typer) -> None:
    """Add the fusion scenarios to the CLI. Bad options raise ValueError, which the
    entry point turns into a one-line error."""

    @scenario_app.command("fusion")
    def fusion(
        asynchronous: bool = typer.Option(
            False, "--async", help="asynchronous case (T_i = 0.01 s, T_V = 0.1 s)"
        ),
        both: bool = typer.Option(
            False, "--both", help="run the synchronous and the asynchronous case"
        ),
        runs: Optional[int] = typer.Option(
            None, "--runs", "-n", min=1, help="Monte-Carlo runs per time law (default 50)"
        ),
        out: Path = out_option(Path("out/fusion"), "tables, figures, config"),
        seed: Optional[int] = typer.Option(
            None, "--seed", min=0, help="seed of all random draws (default 0)"
        ),
        dropout: Optional[float] = typer.Option(
            None,
            "--dropout",
            min=0.0,
            max=0.9,
            help="probability of a missing visual displacement (default 0)",
        ),
        config: Optional[Path] = typer.Option(
            None,
            "--config",
            help="YAML FusionScenarioConfig, replaces the preset (--runs/--seed/--dropout, "
            "when given, override its values)",
        ),
        timing: bool = typer.Option(
            True, "--timing/--no-timing", help="measure Table 4.4 (single-run step times)"
        ),
        recursion_runs: int = typer.Option(
            20_000,
            "--recursion-runs",
            min=0,
            help="Monte-Carlo runs of the P1/P2 recursion check (0 = skip; batches of 20000; "
            "the sync case needs ~500000 to resolve 5 % of P1)",
        ),
        no_progress: bool = no_progress_option(),
    ) -> None:
        """Monte-Carlo comparison of vision only, Pareto fusion and SC-KF on a 3D circle under
        three time laws: Tables 4.1 (sync), 4.2 and 4.3 (async), 4.4 (time per step) as
        markdown + CSV, Figs 4.2-4.7 as PNG, the configuration as YAML; the Monte-Carlo
        check of the bias/variance recursions and the knee comparison."""
        from rich.console import Console

        from mavcore.fusion.report import recursion_table, timing_table, write_outputs
        from mavcore.fusion.scenario import FusionScenarioConfig, run_scenario
        from mavcore.report import TableData, progress_bar

        modes: list[Literal["sync", "async"]] = (
            ["sync", "async"] if both else (["async"] if asynchronous else ["sync"])
        )
        if config is not None and both:
            raise ValueError("--config describes one case; drop --both")
        console = Console()
        timings: dict[str, dict[str, float]] = {}
        all_tables: list[TableData] = []
        with progress_bar(not no_progress) as bar:
            task = bar.add_task(
                "fusion", total=len(modes) * (4 + int(timing) + int(recursion_runs > 0))
            )
            for mode in modes:
                cfg = (
                    FusionScenarioConfig.from_yaml(config)
                    if config
                    else FusionScenarioConfig.preset(mode)
                )
                if config and asynchronous and cfg.mode != "async":
                    raise ValueError(f"--async contradicts mode {cfg.mode!r} in {config}")
                # only the options given on the command line replace the config's values
                given = {"runs": runs, "seed": seed, "dropout": dropout}
                cfg = cfg.model_copy(update={k: v for k, v in given.items() if v is not None})
                res = run_scenario(
                    cfg, advance=lambda d: bar.update(task, advance=1, description=d), timing=timing
                )
                tables, figures = write_outputs(res, out)
                all_tables += [t for t in tables if not t.name.startswith("table4_4")]
                if recursion_runs > 0:
                    rec = recursion_table(cfg, runs=recursion_runs)
                    rec.write(out)
                    all_tables.append(rec)
                    bar.update(task, advance=1, description=f"{mode} recursions")
                timings.update(res.timing_ms)
                agreement = max(r.knee_agreement for r in res.laws)
                console.log(
                    f"{mode}: closed-form and grid (T_rho = {cfg.rho_step}) knees differ by up "
                    f"to {agreement:.2e} in beta"
                )
                console.log(
                    f"{mode}: wrote {len(tables)} tables and {len(figures)} figures to {out}"
                )
        if timings:
            t44 = timing_table(timings)
            t44.write(out)
            all_tables.append(t44)
        for t in all_tables:
            console.print(t.rich())

    @scenario_app.command("fusion-euroc")
    def fusion_euroc(
        sequence: Optional[Path] = typer.Option(
            None, "--sequence", help="EuRoC V1_01_easy folder [default: the shared data]"
        ),
        runs: int = typer.Option(
            20, "--runs", "-n", min=1, help="draws of the simulated attitude and vision noise"
        ),
        out: Path = out_option(Path("out/fusion"), "tables, figures, config"),
        dropout: float = typer.Option(
            0.0, "--dropout", min=0.0, max=0.9, help="probability of a missing visual displacement"
        ),
        biases_mm: str = typer.Option(
            "0.3,0,-0.3", "--biases", help="visual biases E{w_V} to run, mm, comma-separated"
        ),
        seed: int = typer.Option(0, "--seed", min=0),
        no_progress: bool = no_progress_option(),
    ) -> None:
        """Pareto fusion and SC-KF on the real 200 Hz EuRoC V1_01 IMU (145 s) with 20 Hz
        visual displacements simulated from the ground truth (thesis noise model)."""
        from rich.console import Console

        from mavcore.fusion.realimu import (
            RealImuConfig,
            plot_real_imu,
            real_imu_table,
            run_real_imu,
        )
        from mavcore.paths import shared_data_dir
        from mavcore.report import progress_bar

        if sequence is None:
            data = shared_data_dir()
            if data is None:
                raise ValueError("no shared data found: set MAVCORE_DATA or pass --sequence")
            sequence = data / "euroc" / "V1_01_easy"
        try:
            biases = [float(b) * 1e-3 for b in biases_mm.split(",") if b.strip()]
        except ValueError:
            biases = []
        if not biases:
            raise ValueError(f"--biases: not a comma-separated list of numbers: {biases_mm!r}")
        console = Console()
        results = []
        with progress_bar(not no_progress) as bar:
            task = bar.add_task("EuRoC V1_01", total=len(biases))
            for b in biases:
                cfg = RealImuConfig(runs=runs, dropout=dropout, vision_bias=b, seed=seed)
                results.append(run_real_imu(sequence, cfg))
                bar.update(task, advance=1, description=f"b_V = {b * 1e3:+.2f} mm")
        d = results[0].data
        console.log(
            f"accelerometer bias at rest ({d.rest_seconds:.1f} s): {d.acc_bias.round(4)} m/s^2; "
            f"noise std in flight: {d.sigma_acc.round(3)} m/s^2; official orientation corrected by "
            f"{d.orientation_offset_deg:.2f} deg"
        )
        table = real_imu_table(results)
        table.write(out)
        figures = plot_real_imu(results[0], out)
        console.print(table.rich())
        console.log(f"wrote {table.name}.md/.csv and {len(figures)} figures to {out}")
