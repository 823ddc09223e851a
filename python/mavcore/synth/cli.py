"""``mavcore synth``: render a synthetic TUM-format RGB-D + IMU sequence."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Optional

import typer

from mavcore.cli.options import no_progress_option, out_option
from mavcore.synth.presets import PRESETS


def _camera_spec(spec: str):
    from mavcore.camera import PinholeCamera
    from mavcore.synth.sequence import CameraSpec

    if spec.endswith((".yaml", ".yml")):
        return CameraSpec.of(PinholeCamera.from_yaml(spec))
    return CameraSpec.of(PinholeCamera.preset(spec))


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
            False,
            "--no-noise",
            help="exact data: no depth, image or IMU noise, no blur, global shutter, PNG",
        ),
        no_kinect_noise: bool = typer.Option(
            False, "--no-kinect-noise", help="exact depth, other noise kept"
        ),
        motion_blur: Optional[float] = typer.Option(
            None,
            "--motion-blur",
            min=0.0,
            max=0.033,
            help="exposure time (s) of motion blur; 0 = sharp [default: 0.016]",
        ),
        rolling_shutter: Optional[float] = typer.Option(
            None,
            "--rolling-shutter",
            min=0.0,
            max=0.033,
            help="colour readout time (s), top row to bottom; 0 = global [default: 0.025]",
        ),
        image_noise: Optional[float] = typer.Option(
            None, "--image-noise", min=0.0, help="RGB read noise std in grey levels [default: 2]"
        ),
        jpeg_quality: Optional[int] = typer.Option(
            None,
            "--jpeg-quality",
            min=0,
            max=100,
            help="colour files as JPEG of this quality; 0 = PNG [default: 85]",
        ),
        no_auto_exposure: bool = typer.Option(
            False, "--no-auto-exposure", help="fixed gain 1 (no auto-exposure drift or steps)"
        ),
        trials: Optional[int] = typer.Option(
            None,
            "--trials",
            min=1,
            help="render N sequences with seeds S, S+1, ... into OUT/trial-000, ... (kidnap: "
            "N relocation targets)",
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

        Writes rgb/ (JPEG, as 7-Scenes), depth/ (16-bit PNG, 5000 per metre), rgb.txt,
        depth.txt, groundtruth.txt (T_world_cam, 200 Hz), imu.txt (200 Hz),
        accelerometer.txt, camera.yaml, imu.yaml and the recipe synth.yaml (kidnap also
        kidnap.yaml: the covered frames and the first frame after); two_vehicles writes
        vehicle1/ and vehicle2/. Depth is a Kinect v1's (disparity steps, correlated
        noise, holes at edges and on dark or shiny surfaces, IR camera registered to the
        colour one); colour has motion blur, rolling shutter, auto exposure, sensor noise and JPEG.
        Presets: xyz (hand-held, facing a desk), floor (hand-held, looking down), mav
        (quadrotor take-off, loops, climb 0.55 -> 2.5 m), two_vehicles (two quadrotors
        over the same floor), handheld (weakly textured start, 60 deg/s turns), kidnap
        (mapping sweep, 1 s blackout, relocated camera)."""
        from mavcore.synth.sequence import SynthConfig, generate_sequence, read_recipe_file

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
                    ("--motion-blur", motion_blur is not None),
                    ("--rolling-shutter", rolling_shutter is not None),
                    ("--image-noise", image_noise is not None),
                    ("--jpeg-quality", jpeg_quality is not None),
                    ("--no-auto-exposure", no_auto_exposure),
                )
                if given
            ]
            if ignored:
                raise ValueError(
                    f"--recipe fixes the rendering; {', '.join(ignored)} would be ignored "
                    "(only --frames, --seed and --trials override a recipe)"
                )
            config, _ = read_recipe_file(recipe)
            overrides = {"n_frames": frames, "seed": seed}
            config = config.model_copy(update={k: v for k, v in overrides.items() if v is not None})
        elif preset is None:
            raise ValueError("mavcore synth needs a PRESET or --recipe FILE")
        else:
            options = {
                "motion_blur_exposure_s": motion_blur,
                "rolling_shutter_s": rolling_shutter,
                "image_noise_levels": image_noise,
                "jpeg_quality": jpeg_quality,
            }
            fields: dict[str, object] = {k: v for k, v in options.items() if v is not None}
            if no_auto_exposure:
                fields["auto_exposure"] = {"enabled": False}
            config = SynthConfig(
                preset=preset,
                seed=seed or 0,
                n_frames=frames,
                kinect_noise=not no_kinect_noise,
                camera=_camera_spec(camera),
            )
            if no_noise:
                config = config.without_noise()
            # Options given explicitly win over --no-noise.
            config = SynthConfig.model_validate({**config.model_dump(), **fields})
        if trials is None:
            path = generate_sequence(
                config.preset, out, config=config, progress=not no_progress, overwrite=overwrite
            )
            outputs = [path]
        else:
            from mavcore.synth.sequence import generate_trials

            outputs = generate_trials(
                out, config, trials, progress=not no_progress, overwrite=overwrite
            )
            path = out
        typer.echo(f"wrote {path} ({time.perf_counter() - started:.1f} s)")
        if plot:
            from mavcore.synth.plots import plot_overview
            from mavcore.synth.sequence import load_scene, vehicle_folders

            for folder in outputs:
                picture = plot_overview(folder, load_scene(folder), vehicle_folders(folder))
                typer.echo(f"overview: {picture}")
