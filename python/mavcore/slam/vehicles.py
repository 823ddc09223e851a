"""``mavcore slam SEQ1 SEQ2 ...``: several vehicles tracked in one map (thesis 3.1.3)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from mavcore.cli.options import no_progress_option
from mavcore.slam.config import SlamConfig

#: The per-vehicle metrics of the table printed (and written as vehicles.md/csv).
VEHICLE_COLUMNS = (
    "frames",
    "tracked",
    "first_pose_frame",
    "first_pose_s",
    "keyframes_of_vehicle",
    "ate_rmse_m",
    "ate_shared_frame_m",
)


def run_vehicles_cli(
    paths: list[Path],
    config: SlamConfig,
    out: Path | None,
    frames: int | None,
    save_map: Path | None,
    progress: bool,
    submaps: bool = False,
) -> dict[str, Any]:
    """Open every sequence, track them in one map, write the outputs (plus
    ``vehicles.md``/``.csv``) and print one table row per vehicle. Returns the metrics."""
    from rich.console import Console

    from mavcore.io.sequence import open_sequence
    from mavcore.report import TableData
    from mavcore.slam.report import write_vehicle_outputs
    from mavcore.slam.run import run_slam_vehicles

    seqs = [open_sequence(p, max_frames=frames) for p in paths]
    out = out or Path(f"slam-{'+'.join(s.name for s in seqs)}-{config.mode}")
    run = run_slam_vehicles(seqs, config, progress=progress, submaps=submaps)
    metrics = write_vehicle_outputs(run, seqs, out)
    if save_map is not None:
        run.slam.save(save_map)
    rows = [
        {"vehicle": name, "sequence": m["sequence"], **{c: m.get(c) for c in VEHICLE_COLUMNS}}
        for name, m in metrics["vehicles"].items()
    ]
    title = f"mavcore slam, {len(seqs)} vehicles in one map [{config.mode}]"
    table = TableData.from_dicts("vehicles", title, rows, float_format=".4g")
    table.write(out)
    Console().print(table.rich())
    for v, events in run.submap_events.items():
        for e in events:
            print(f"vehicle {v + 1}: sub-map {e.kind} at its frame {e.frame} {e.detail}".rstrip())
    print(f"outputs in {out}")
    return metrics


def register(app: typer.Typer, scenario_app: typer.Typer) -> None:
    """Add ``mavcore scenario cooperative``."""

    @scenario_app.command("cooperative")
    def cooperative(
        out: Path = typer.Option(Path("scenario-cooperative"), "--out", "-o", help="output folder"),
        seeds: int = typer.Option(1, "--seeds", min=1, help="seeds 0..N-1 of every experiment"),
        jobs: int = typer.Option(
            1, "--jobs", "-j", min=1, help="worker processes (one (seed, experiment) each)"
        ),
        no_progress: bool = no_progress_option(),
    ) -> None:
        """Thesis Table 3.3 / Fig 3.10: four generated two-vehicle flights (vehicle 2
        joins vehicle 1's map by relocalization), depth at the first frame and
        continuously, each vehicle also alone. Renders 8 sequences per seed (about 5 min
        of one core, 80 % of it rendering; kept in OUT/data for the next run)."""
        from rich.console import Console

        from mavcore.slam.cooperative import run_cooperative, table_3_3

        rows = run_cooperative(out, list(range(seeds)), progress=not no_progress, jobs=jobs)
        Console().print(table_3_3(rows).rich())
        print(f"outputs in {out}")
