"""``mavcore slam SEQ``: RGB-D keyframe SLAM over a TUM or EuRoC folder."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from mavcore.cli.options import no_progress_option, out_option
from mavcore.slam.config import MODES


def register(app: typer.Typer, scenario_app: typer.Typer) -> None:
    """Add ``mavcore slam`` to the CLI."""

    @app.command("slam")
    def slam(
        seqs: Optional[list[Path]] = typer.Argument(
            None,
            help="TUM-format RGB-D folder or EuRoC/ASL folder [default: the embedded "
            "sequence]; several: one vehicle each, tracked in one map",
        ),
        mode: Optional[str] = typer.Option(
            None, "--mode", "-m", help=f"use of depth: {', '.join(MODES)} [default: rgbd]"
        ),
        config: Optional[Path] = typer.Option(None, "--config", "-c", help="SlamConfig YAML file"),
        out: Optional[Path] = out_option(None, "default: ./slam-<sequence>-<mode>"),
        frames: Optional[int] = typer.Option(
            None, "--frames", "-n", min=1, help="first N frames only"
        ),
        save_map: Optional[Path] = typer.Option(
            None, "--save-map", help="write the final map here"
        ),
        no_progress: bool = no_progress_option(),
    ) -> None:
        """Track a sequence with the RGB-D keyframe SLAM (thesis 3.1-3.2); writes the
        trajectory, per-frame timings, ATE/RPE and a plot when ground truth exists.
        Several sequences are vehicles sharing one map (thesis 3.1.3), frames
        interleaved by timestamp: the first starts the map, the others join it by
        relocalization; outputs per vehicle in OUT/vehicle<N>/ and the map in OUT."""
        from rich.console import Console

        from mavcore.io.sequence import open_sequence
        from mavcore.report import metrics_table
        from mavcore.slam.config import SlamConfig
        from mavcore.slam.report import write_outputs
        from mavcore.slam.run import run_slam

        cfg = SlamConfig.load(config)
        if mode is not None:
            if mode not in MODES:
                raise typer.BadParameter(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
            cfg.mode = mode  # type: ignore[assignment]
        if len(seqs or []) > 1:
            from mavcore.slam.vehicles import run_vehicles_cli

            run_vehicles_cli(seqs or [], cfg, out, frames, save_map, not no_progress)
            return
        if not seqs:
            from mavcore.synth import default_sequence

            seqs = [default_sequence(progress=not no_progress)]
        data = open_sequence(seqs[0], max_frames=frames)
        out = out or Path(f"slam-{data.name}-{cfg.mode}")
        run = run_slam(data, cfg, progress=not no_progress)
        metrics = write_outputs(run, data, out)
        if save_map is not None:
            run.slam.save(save_map)
        shown = [key for key in metrics if key not in ("sequence", "mode")]
        Console().print(metrics_table(f"mavcore slam {data.name} [{cfg.mode}]", metrics, shown))
        typer.echo(f"outputs in {out}")
