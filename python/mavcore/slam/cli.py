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
        connect: Optional[list[str]] = typer.Option(
            None,
            "--connect",
            help="map server endpoint (e.g. tcp/127.0.0.1:7447): track as a vehicle of the "
            "distributed map (mavcore serve) instead of mapping here",
        ),
        vehicle: Optional[str] = typer.Option(
            None, "--vehicle", help="this vehicle's name on the map server (with --connect)"
        ),
        keyframe_codec: Optional[str] = typer.Option(
            None,
            "--keyframe-codec",
            help="with --connect: keyframes as compact (lossy WebP image, depth only where "
            "the server reads it) or lossless (PNG image and depth) messages [default: compact]",
        ),
        fps: Optional[float] = typer.Option(
            None,
            "--fps",
            min=0.1,
            help="with --connect: feed the frames at this rate, as a camera would "
            "[default: as fast as they are tracked]",
        ),
        submaps: bool = typer.Option(
            False,
            "--submaps",
            help="several vehicles: one that does not relocalize maps on its own and its "
            "sub-map is merged into the shared map when it does",
        ),
        no_progress: bool = no_progress_option(),
    ) -> None:
        """Track a sequence with the RGB-D keyframe SLAM (thesis 3.1-3.2); writes the
        trajectory, per-frame timings, ATE/RPE and a plot when ground truth exists.
        Several sequences are vehicles sharing one map (thesis 3.1.3), frames
        interleaved by timestamp: the first starts the map, the others join it by
        relocalization; outputs per vehicle in OUT/vehicle<N>/ and the map in OUT.
        With --connect, one sequence is tracked as vehicle --vehicle of a map server
        (--config may hold a net: section: user, password); metrics.yaml gains the
        keyframes sent, acknowledged and resent."""
        from rich.console import Console

        from mavcore.io.sequence import open_sequence
        from mavcore.report import metrics_table
        from mavcore.slam.config import SlamConfig
        from mavcore.slam.report import write_outputs
        from mavcore.slam.run import run_slam

        if connect:
            from mavcore.net.config import load_configs

            cfg, net = load_configs(
                config, mode="client", connect=connect, keyframe_codec=keyframe_codec
            )
        else:
            cfg = SlamConfig.load(config)
        if mode is not None:
            if mode not in MODES:
                raise typer.BadParameter(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
            cfg.mode = mode  # type: ignore[assignment]
        if connect:
            if len(seqs or []) != 1 or not vehicle:
                raise typer.BadParameter("--connect tracks one sequence and needs --vehicle NAME")
            _run_connected((seqs or [])[0], cfg, net, vehicle, out, frames, not no_progress, fps)
            return
        if len(seqs or []) > 1:
            from mavcore.slam.vehicles import run_vehicles_cli

            run_vehicles_cli(seqs or [], cfg, out, frames, save_map, not no_progress, submaps)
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

    def _run_connected(seq_path, cfg, net, vehicle, out, frames, progress, fps) -> None:
        from rich.console import Console

        from mavcore.io.sequence import open_sequence
        from mavcore.net.run import run_vehicle, write_link_metrics
        from mavcore.net.transport import TransportError
        from mavcore.report import metrics_table
        from mavcore.slam.report import write_outputs

        data = open_sequence(seq_path, max_frames=frames)
        out = out or Path(f"slam-{data.name}-{vehicle}")
        try:
            run, link = run_vehicle(data, cfg, vehicle, net, progress=progress, fps=fps)
        except TransportError as exc:
            typer.secho(f"mavcore: error: {exc}", err=True, fg=typer.colors.RED)
            raise typer.Exit(3) from None
        write_outputs(run, data, out)
        metrics = write_link_metrics(out, link)
        shown = [key for key in metrics if key not in ("sequence", "mode")]
        Console().print(metrics_table(f"mavcore slam {data.name} as {vehicle}", metrics, shown))
        typer.echo(f"outputs in {out}")

    @scenario_app.command("kidnap")
    def kidnap(
        trials: int = typer.Option(20, "--trials", "-t", min=1, help="kidnap trials (seeds)"),
        seed: int = typer.Option(0, "--seed", help="seed of the first trial"),
        after: float = typer.Option(
            0.5,
            "--after",
            min=0.1,
            help="seconds rendered after the blackout (recovery within 3 frames needs 0.1)",
        ),
        fps: float = typer.Option(30.0, "--fps", min=5.0, help="frame rate of the rendered trials"),
        scale: float = typer.Option(
            1.0,
            "--scale",
            min=0.25,
            max=1.0,
            help="image size of the rendered camera (0.5: 320x240)",
        ),
        mode: str = typer.Option("rgbd", "--mode", "-m", help=f"use of depth: {', '.join(MODES)}"),
        config: Optional[Path] = typer.Option(None, "--config", "-c", help="SlamConfig YAML file"),
        realtime: bool = typer.Option(
            False,
            "--realtime",
            help="asynchronous mapper as in normal use (default: deterministic, the tracker "
            "waits for the mapper at each keyframe)",
        ),
        out: Path = out_option(Path("kidnap"), "metrics.yaml, trials.csv/md"),
        no_progress: bool = no_progress_option(),
    ) -> None:
        """Kidnapped camera (thesis 3.1.3 relocalization): generated sequences map part
        of the room, cover the lens and carry the camera elsewhere in the mapped part;
        measures the frames to recover, wrong poses and relocalization time."""
        import math

        import yaml
        from rich.console import Console

        from mavcore.atomic import write_text_atomic
        from mavcore.camera import PinholeCamera
        from mavcore.paths import cache_dir
        from mavcore.report import TableData, format_value, metrics_table, progress_bar
        from mavcore.slam.config import SlamConfig
        from mavcore.slam.kidnap import kidnap_metrics, kidnap_trial_rows, run_kidnap_trials
        from mavcore.synth.presets import KIDNAP_BLACKOUT_S
        from mavcore.synth.sequence import CameraSpec, SynthConfig, generate_trials

        if mode not in MODES:
            raise typer.BadParameter(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
        cfg = SlamConfig.load(config)
        cfg.mode = mode  # type: ignore[assignment]
        cfg.mapper.synchronous = not realtime
        # Only the frames up to `after` past the blackout are rendered and tracked: the
        # mapping sweep, the blackout and the recovery (rendering dominates the run).
        probe = SynthConfig(preset="kidnap", seed=seed, fps=fps)
        if scale != 1.0:
            camera = PinholeCamera.preset("ros_default").scaled(scale)
            probe = probe.model_copy(update={"camera": CameraSpec.of(camera)})
        n_frames = math.ceil((KIDNAP_BLACKOUT_S[1] + after - probe.first_frame_s) * probe.fps)
        recipe = probe.model_copy(update={"n_frames": n_frames})
        folder = cache_dir() / "kidnap" / f"{recipe.digest()}-{trials}"
        folders = sorted(p for p in folder.glob("trial-*") if (p / "kidnap.yaml").is_file())
        if len(folders) != trials:
            typer.echo(f"rendering {trials} kidnap sequences into {folder} (once)")
            folders = generate_trials(
                folder, recipe, trials, progress=not no_progress, overwrite=True
            )
        with progress_bar(not no_progress) as bar:
            task = bar.add_task(f"kidnap [{mode}]", total=len(folders))
            results = run_kidnap_trials(folders, cfg, lambda i, t: bar.advance(task))
        metrics = kidnap_metrics(results)
        out.mkdir(parents=True, exist_ok=True)
        rows = kidnap_trial_rows(results)
        header = list(rows[0])
        TableData(
            "trials",
            f"Kidnap trials [{mode}]",
            header,
            [[format_value(r[k], ".3f") for k in header] for r in rows],
        ).write(out)
        write_text_atomic(out / "metrics.yaml", yaml.safe_dump(metrics, sort_keys=False))
        cfg.to_yaml(out / "config.yaml")
        Console().print(metrics_table(f"mavcore scenario kidnap [{mode}]", metrics))
        typer.echo(f"outputs in {out}")
