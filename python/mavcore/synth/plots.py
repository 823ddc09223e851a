"""Overview picture of a generated sequence: the room from above with the trajectories,
the altitude over time, and the first and last RGB-D frames."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mavcore.errors import DataFormatError
from mavcore.io.tum import TumSequence
from mavcore.synth.scene import Box, Cylinder, Scene


def _draw_scene_top(ax, scene: Scene) -> None:
    from matplotlib.patches import Circle, Polygon, Rectangle

    (x0, y0, _), (x1, y1, _) = scene.bounds
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, lw=1.5, color="0.3"))
    for prim in scene.primitives:
        if isinstance(prim, Box):
            c, s = np.cos(prim.yaw), np.sin(prim.yaw)
            hx, hy = prim.size[0] / 2, prim.size[1] / 2
            local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
            world = local @ np.array([[c, s], [-s, c]]) + np.asarray(prim.center[:2])
            ax.add_patch(Polygon(world, closed=True, color="tab:brown", alpha=0.5))
        elif isinstance(prim, Cylinder):
            ax.add_patch(Circle(prim.base[:2], prim.radius, color="tab:gray", alpha=0.6))
    ax.set_xlim(x0 - 0.2, x1 + 0.2)
    ax.set_ylim(y0 - 0.2, y1 + 0.2)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def plot_overview(out_dir: str | Path, scene: Scene, folders: list[Path]) -> Path:
    """Write ``overview.png`` into ``out_dir`` for the vehicle sequence ``folders``."""
    from mavcore.report import pyplot

    plt = pyplot()

    sequences = [TumSequence(f) for f in folders]
    fig = plt.figure(figsize=(14, 6.5), constrained_layout=True)
    grid = fig.add_gridspec(2, 4)
    top = fig.add_subplot(grid[:, 0:2])
    _draw_scene_top(top, scene)
    alt = fig.add_subplot(grid[0, 2])
    for k, seq in enumerate(sequences):
        gt = seq.groundtruth
        if gt is None:
            raise DataFormatError(folders[k], "no groundtruth.txt: not a mavcore synth output")
        label = folders[k].name if len(folders) > 1 else "camera"
        top.plot(gt.positions[:, 0], gt.positions[:, 1], lw=1.5, label=label)
        top.plot(*gt.positions[0, :2], "o", color=top.lines[-1].get_color())
        alt.plot(gt.timestamps - gt.timestamps[0], gt.positions[:, 2], label=label)
    top.legend(loc="upper right")
    top.set_title("top view: room, boxes, cylinders, camera path (o = start)")
    alt.set_xlabel("time [s]")
    alt.set_ylabel("camera height [m]")
    alt.grid(True, alpha=0.3)
    seq = sequences[0]
    panels = [
        (grid[0, 3], seq.load_rgb(0), "first RGB", None),
        (grid[1, 2], seq.load_rgb(len(seq) - 1), "last RGB", None),
        (grid[1, 3], seq.load_depth(len(seq) - 1), "last depth [m] (0 = none)", "turbo"),
    ]
    for spec, image, title, cmap in panels:
        ax = fig.add_subplot(spec)
        shown = ax.imshow(image, cmap=cmap)
        if cmap is not None:
            fig.colorbar(shown, ax=ax, fraction=0.04)
        ax.set_title(title)
        ax.axis("off")
    path = Path(out_dir) / "overview.png"
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
