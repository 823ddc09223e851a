"""``mavcore scenario replan|wide-area|inspection|docking`` (thesis 3.6): closed-loop runs
of the supervisor and planner, tables with the thesis' values beside ours, metrics.yaml,
per-run CSV and path plots."""

from __future__ import annotations

from pathlib import Path

import typer

from mavcore.cli.options import no_progress_option, out_option


def _run_all(label: str, jobs: list, fn, progress: bool = True):
    from mavcore.report import progress_bar

    results = []
    with progress_bar(progress) as bar:
        task = bar.add_task(label, total=len(jobs))
        for job in jobs:
            results.append(fn(*job))
            bar.advance(task)
    return results


def register(app: typer.Typer, scenario_app: typer.Typer) -> None:
    @scenario_app.command("replan")
    def replan(
        out: Path = out_option(Path("out/replan")),
        no_progress: bool = no_progress_option(),
        runs: int = typer.Option(10, "--runs", min=1, help="runs per test"),
        seed: int = typer.Option(0, "--seed", help="seed of the first run"),
        planner: str = typer.Option("dstar_lite", "--planner", help="dstar_lite | rrt_connect"),
    ) -> None:
        """Table 3.5: 4x4x3 m room, Tests 1 and 2, hidden obstacle found by the camera."""
        from mavcore.supervisor.report import (
            TABLE_3_5_COLUMNS,
            metrics,
            plot_room_test,
            table_3_5_rows,
            write_runs_csv,
            write_table,
            write_yaml,
        )
        from mavcore.supervisor.scenarios import run_replan

        out.mkdir(parents=True, exist_ok=True)
        rows, all_metrics, every = [], {}, []
        for test in (1, 2):
            jobs = [(test, seed + k, planner) for k in range(runs)]
            res = _run_all(f"Test {test}", jobs, run_replan, not no_progress)
            rows += table_3_5_rows(test, res)
            write_runs_csv(out, res, [f"test{test}_seed{seed + k}" for k in range(runs)])
            (out / "runs.csv").rename(out / f"runs_test{test}.csv")
            all_metrics[f"test{test}"] = metrics(res)
            every += res
            plot_room_test(out / f"paths_test{test}.png", test, res[0], seed)
        cols = TABLE_3_5_COLUMNS
        md = write_table(
            out,
            "table_3_5",
            cols,
            rows,
            "Table 3.5 (times in s, lengths in m; N_r replanning episodes)",
        )
        # the required keys over all runs at the top, then per test
        write_yaml(out / "metrics.yaml", {**metrics(every), **all_metrics})
        typer.echo(md)
        typer.echo(f"wrote {out}")

    @scenario_app.command("wide-area")
    def wide_area(
        out: Path = out_option(Path("out/wide-area")),
        no_progress: bool = no_progress_option(),
        runs: int = typer.Option(10, "--runs", min=1, help="runs per case"),
        seed: int = typer.Option(0, "--seed", help="seed of the first run"),
        cases: str = typer.Option("LL,LH,HL,HH", "--cases", help="comma-separated cases"),
        planner: str = typer.Option("dstar_lite", "--planner", help="dstar_lite | rrt_connect"),
    ) -> None:
        """Table 3.6: 100x100x50 m, 4 / 9 obstacles, visibility horizon 15 / 25 m."""
        from mavcore.supervisor.report import (
            TABLE_3_6_COLUMNS,
            metrics,
            plot_wide_area_case,
            table_3_6_rows,
            write_runs_csv,
            write_table,
            write_yaml,
        )
        from mavcore.supervisor.scenarios import THESIS_TABLE_3_6, run_wide_area

        out.mkdir(parents=True, exist_ok=True)
        rows, all_metrics, every = [], {}, []
        for case in [c.strip() for c in cases.split(",") if c.strip()]:
            if case not in THESIS_TABLE_3_6:
                raise typer.BadParameter(f"unknown case {case!r} (LL, LH, HL, HH)")
            res = _run_all(
                case,
                [(case, seed + k, planner) for k in range(runs)],
                run_wide_area,
                not no_progress,
            )
            rows += table_3_6_rows(case, res)
            write_runs_csv(out, res, [f"{case}_seed{seed + k}" for k in range(runs)])
            (out / "runs.csv").rename(out / f"runs_{case}.csv")
            all_metrics[case] = metrics(res)
            every += res
            plot_wide_area_case(out / f"paths_{case}.png", case, res[0])
        cols = TABLE_3_6_COLUMNS
        md = write_table(
            out,
            "table_3_6",
            cols,
            rows,
            "Table 3.6 (times in s, lengths in m; N_r replanning episodes)",
        )
        write_yaml(out / "metrics.yaml", {**metrics(every), **all_metrics})
        typer.echo(md)
        typer.echo(f"wrote {out}")

    @scenario_app.command("inspection")
    def inspection(
        out: Path = out_option(Path("out/inspection")),
        no_progress: bool = no_progress_option(),
        runs: int = typer.Option(4, "--runs", min=1, help="runs (speeds 0.1-0.4 m/s cycled)"),
        seed: int = typer.Option(0, "--seed", help="seed of the first run"),
    ) -> None:
        """3.6.3: coarse scan, wall fitted from the cube map, fine serpentine, coverage."""
        from mavcore.supervisor.report import (
            metrics,
            plot_paths,
            write_runs_csv,
            write_table,
            write_yaml,
        )
        from mavcore.supervisor.scenarios import WALL_CENTRE, WALL_SIZE, run_inspection

        out.mkdir(parents=True, exist_ok=True)
        speeds = [0.4, 0.3, 0.2, 0.1]
        jobs = [(seed + k, speeds[k % 4]) for k in range(runs)]
        res = _run_all("inspection", jobs, run_inspection, not no_progress)
        write_runs_csv(out, res, [f"seed{s}_v{v}" for s, v in jobs])
        cov = [r.extra["coverage"] for r in res]
        data = metrics(
            res,
            coverage=float(min(cov)),
            coverage_mean=float(sum(cov) / len(cov)),
            coverage_per_run=cov,
            speeds=[v for _, v in jobs],
            wall_estimates=[r.extra["wall_estimate"] for r in res],
        )
        data["success_ratio"] = data["successes"] / data["runs"]
        data["success_ratio_thesis"] = 1.0
        write_yaml(out / "metrics.yaml", data)
        write_table(
            out,
            "inspection",
            ["quantity", "thesis", "ours", "target"],
            [
                ["success ratio", 1.0, data["success_ratio"], 1.0],
                ["coverage at standoff +- 5 cm, min", None, data["coverage"], 0.95],
                ["coverage at standoff +- 5 cm, mean", None, data["coverage_mean"], 0.95],
                ["speeds (m/s)", "0.1-0.4", " ".join(f"{v:g}" for _, v in jobs), None],
            ],
            "Wall inspection (thesis 3.6.3)",
        )
        wall = [
            (
                WALL_CENTRE[0],
                WALL_CENTRE[1] - WALL_SIZE[0] / 2,
                WALL_CENTRE[0] + 0.05,
                WALL_CENTRE[1] + WALL_SIZE[0] / 2,
            )
        ]
        b = res[0].extra["bump"]
        wall.append((b[0] - 0.25, b[1] - 0.2, b[0] + 0.25, b[1] + 0.2))
        plot_paths(out / "paths.png", res[0], "wall inspection (top view)", wall, (0, 4, 0, 4))
        typer.echo(f"successes {data['successes']}/{len(res)}, coverage min {min(cov):.3f}")
        typer.echo(f"wrote {out}")

    @scenario_app.command("docking")
    def docking(
        out: Path = out_option(Path("out/docking")),
        no_progress: bool = no_progress_option(),
        runs: int = typer.Option(3, "--runs", min=1, help="runs"),
        seed: int = typer.Option(0, "--seed", help="seed of the first run"),
    ) -> None:
        """3.6.2: MoveTo(approach), Approach, Dock, Manipulate (write "Hi"), UnDock."""
        import numpy as np

        from mavcore.supervisor.report import (
            metrics,
            plot_paths,
            write_runs_csv,
            write_table,
            write_yaml,
        )
        from mavcore.supervisor.scenarios import run_docking

        out.mkdir(parents=True, exist_ok=True)
        res = _run_all("docking", [(seed + k,) for k in range(runs)], run_docking, not no_progress)
        write_runs_csv(out, res, [f"seed{seed + k}" for k in range(runs)])
        approach_s = [r.extra["macro_starts"]["MakeContact"][0] for r in res]
        data = metrics(
            res,
            approach_time_s_mean=float(sum(approach_s) / len(res)),
            approach_time_s_thesis=25.0,
            first_planning_s_mean=float(
                np.mean([r.planning_ms[:1] or [np.nan] for r in res]) / 1e3
            ),
            first_planning_s_thesis=0.05,
            modes=res[0].extra["modes"],
            max_contact_force_n=[r.extra["max_contact_force_n"] for r in res],
        )
        write_yaml(out / "metrics.yaml", data)
        write_table(
            out,
            "docking",
            ["quantity", "thesis", "ours"],
            [
                ["successes / runs", None, f"{data['successes']}/{data['runs']}"],
                ["first planning (s)", 0.05, data["first_planning_s_mean"]],
                ["replanning episodes per run", ">= 1", data["replans_mean"]],
                ["approach until docking starts (s)", 25.0, data["approach_time_s_mean"]],
            ],
            "Physical inspection (thesis 3.6.2): approach, dock, write, undock",
        )
        rects = [(1.0, 1.8, 2.0, 1.9), (0.65, 0.85, 0.95, 1.15)]
        plot_paths(out / "paths.png", res[0], "docking (top view)", rects, (0, 4, 0, 4))
        typer.echo(
            f"successes {data['successes']}/{len(res)}, approach "
            f"{data['approach_time_s_mean']:.1f} s (thesis about 25 s)"
        )
        typer.echo(f"wrote {out}")
