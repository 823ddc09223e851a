"""``mavcore synth``: render a synthetic TUM-format RGB-D + IMU sequence."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Optional

import typer

from mavcore.cli.options import no_progress_option, out_option
from mavcore.synth.presets import PRESETS


def _camera(spec: str):
    from mavcore.camera import PinholeCamera

    if spec.endswith((".yaml", ".yml")):
        return PinholeCamera.from_yaml(spec)
    return PinholeCamera.preset(spec)


def register(app: typer.Typer, scenario_app: typer.Typer) -> None:
    """Add ``mavcore synth`` to the CLI."""

    @app.command("synth")
    def synth(
        preset: Optional[str] = typer.Argument(
            None, help=f"trajectory preset: {', '.join(PRESETS)} (or give --recipe)"
        ),
        out: Path = out_option(..., "TUM layout"),
        frames: Optional[int] = typer.Option(
            None, "--frames", "-n", min=1, help="RGB-D frames per vehicle [default: the preset's]"
        ),
        seed: Optional[int] = typer.Option(
            None, "--seed", "-s", min=0, help="seed of all random draws [default: 0]"
        ),
        camera: str = typer.Option(
            "ros_default", "--camera", help="ros_default, freiburg1/2/3, or a camera.yaml file"
        ),
        no_noise: bool = typer.Option(
            False, "--no-noise", help="exact data: no depth, image or IMU noise, no blur"
        ),
        no_kinect_noise: bool = typer.Option(
            False, "--no-kinect-noise", help="exact depth, other noise kept"
        ),
        motion_blur: float = typer.Option(
            0.0,
            "--motion-blur",
            min=0.0,
            max=0.033,
            help="exposure time (s) of motion blur; 0 = off",
        ),
        image_noise: float = typer.Option(
            2.0, "--image-noise", min=0.0, help="RGB noise std in grey levels"
        ),
        recipe: Optional[Path] = typer.Option(
            None,
            "--recipe",
            help="render this recipe (a folder's synth.yaml or data/default_sequence.yaml); "
            "only --frames and --seed override it",
        ),
        plot: bool = typer.Option(
            True, "--plot/--no-plot", help="write overview.png (top view, altitude, frames)"
        ),
        overwrite: bool = typer.Option(
            False, "--overwrite", help="replace a non-empty output folder"
        ),
        no_progress: bool = no_progress_option(),
    ) -> None:
        """Render a synthetic TUM-format RGB-D + IMU sequence of the photo-textured lab room.

        Writes rgb/, depth/ (16-bit PNG, 5000 per metre), rgb.txt, depth.txt,
        groundtruth.txt (T_world_cam, 200 Hz), imu.txt (200 Hz), accelerometer.txt,
        camera.yaml, imu.yaml and the recipe synth.yaml; two_vehicles writes vehicle1/
        and vehicle2/. Presets: xyz (hand-held, facing a desk), floor (hand-held,
        looking down), mav (quadrotor take-off, loops, climb 0.55 -> 2.5 m),
        two_vehicles (two quadrotors over the same floor)."""
        from mavcore.synth.sequence import generate_sequence, read_recipe_file

        started = time.perf_counter()
        if recipe is not None:
            # The recipe fixes everything else; an option it would override silently is an error.
            ignored = [
                name
                for name, given in (
                    ("PRESET", preset is not None),
                    ("--camera", camera != "ros_default"),
                    ("--no-noise", no_noise),
                    ("--no-kinect-noise", no_kinect_noise),
                    ("--motion-blur", motion_blur != 0.0),
                    ("--image-noise", image_noise != 2.0),
                )
                if given
            ]
            if ignored:
                raise ValueError(
                    f"--recipe fixes the rendering; {', '.join(ignored)} would be ignored "
                    "(only --frames and --seed override a recipe)"
                )
            config, _ = read_recipe_file(recipe)
            overrides = {"n_frames": frames, "seed": seed}
            config = config.model_copy(update={k: v for k, v in overrides.items() if v is not None})
            path = generate_sequence(
                config.preset, out, config=config, progress=not no_progress, overwrite=overwrite
            )
        elif preset is None:
            raise ValueError("mavcore synth needs a PRESET or --recipe FILE")
        else:
            path = generate_sequence(
                preset,
                out,
                seed=seed or 0,
                n_frames=frames,
                kinect_noise=not no_kinect_noise,
                noise=not no_noise,
                camera=_camera(camera),
                motion_blur_exposure_s=motion_blur,
                image_noise_levels=image_noise,
                progress=not no_progress,
                overwrite=overwrite,
            )
        typer.echo(f"wrote {path} ({time.perf_counter() - started:.1f} s)")
        if plot:
            from mavcore.synth.plots import plot_overview
            from mavcore.synth.sequence import load_scene, vehicle_folders

            picture = plot_overview(path, load_scene(path), vehicle_folders(path))
            typer.echo(f"overview: {picture}")
