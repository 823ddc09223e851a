"""``mavcore demo``: the main job on the embedded default sequence.

Renders the default sequence once (recipe ``data/default_sequence.yaml``, cached), tracks
it with the RGB-D SLAM, evaluates the trajectory against the ground truth, and builds the
dense, sparse, occupancy and cube maps from the SLAM poses.
"""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console

from mavcore.cli.options import no_progress_option, out_option

console = Console()


def demo(
    out: Path = out_option(Path("out/demo")),
    mode: str = typer.Option(
        "rgbd", "--mode", "-m", help="SLAM use of depth (see `mavcore slam --help`)."
    ),
    no_progress: bool = no_progress_option(),
) -> None:
    """Render (once) the embedded default sequence, run SLAM on it, evaluate, and map it."""
    from mavcore.geometry import FIRST_CAMERA
    from mavcore.io.sequence import open_sequence
    from mavcore.mapping.builder import build_from_sequence
    from mavcore.report import metrics_table
    from mavcore.slam import SlamConfig
    from mavcore.slam.report import SUMMARY_KEYS, write_outputs
    from mavcore.slam.run import run_slam
    from mavcore.synth import default_sequence

    config = SlamConfig(mode=mode)  # type: ignore[arg-type]  # a bad --mode fails before rendering
    sequence = default_sequence(progress=not no_progress)
    console.print(f"default sequence: {sequence}")
    data = open_sequence(sequence)
    run = run_slam(data, config, progress=not no_progress)
    slam_out = out / "slam"
    metrics = write_outputs(run, data, slam_out)
    if run.count("ok") < 2:
        raise ValueError(f"{sequence}: SLAM tracked {run.count('ok')} frames, too few to map")
    builder = build_from_sequence(data, run.trajectory, progress=not no_progress)
    # The SLAM world is the first camera's frame (y down): its -y is the picture's "up".
    map_paths = builder.write(out / "map", run.slam.points(), up=FIRST_CAMERA.up)

    table = metrics_table(
        f"mavcore demo: {data.name} [{mode}]", metrics, SUMMARY_KEYS, header=False
    )
    table.add_row("SLAM outputs", str(slam_out))
    for name, path in map_paths.items():
        table.add_row(name, str(path))
    console.print(table)
    console.print(f"outputs in {out.resolve()}")


def register(app: typer.Typer, scenario_app: typer.Typer) -> None:
    app.command("demo")(demo)
