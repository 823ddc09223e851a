"""Pictures of a map: top view and 3D view with the camera path (matplotlib, Agg)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from mavcore.mapping.cubes import Cubes, CubeState

_MAX_PLOTTED = 40_000  # points drawn per panel; more only slows the picture down


def plot_map(
    path: str | Path,
    points: NDArray,
    colors: NDArray | None,
    camera_path: NDArray,
    cubes: Cubes | None = None,
    title: str = "mavcore map",
) -> Path:
    """Write a PNG: left the top view (x-y) of the dense map with the camera path and the
    obstacle cubes, right a 3D view of the same."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rng = np.random.default_rng(0)
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    keep = (
        rng.choice(len(pts), _MAX_PLOTTED, replace=False)
        if len(pts) > _MAX_PLOTTED
        else slice(None)
    )
    pts = pts[keep]
    col = None if colors is None else np.asarray(colors)[keep] / 255.0
    track = np.asarray(camera_path, dtype=float).reshape(-1, 3)

    fig = plt.figure(figsize=(13, 6))
    top = fig.add_subplot(1, 2, 1)
    top.scatter(
        pts[:, 0],
        pts[:, 1],
        s=1.0,
        c=col if col is not None else pts[:, 2],
        cmap=None if col is not None else "viridis",
        linewidths=0,
    )
    if cubes is not None and len(cubes):
        obstacle = cubes.centres[cubes.states == CubeState.OBSTACLE]
        top.scatter(
            obstacle[:, 0],
            obstacle[:, 1],
            s=4,
            marker="s",
            facecolors="none",
            edgecolors="red",
            linewidths=0.3,
            label=f"obstacle cubes ({len(obstacle)})",
        )
    top.plot(track[:, 0], track[:, 1], "b-", lw=1.5, label="camera path")
    if len(track):
        top.plot(track[:1, 0], track[:1, 1], "bo", ms=5, label="first camera")
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m)")
    top.set_aspect("equal", adjustable="datalim")
    top.set_title("top view")
    top.legend(loc="upper right", fontsize=8)

    view = fig.add_subplot(1, 2, 2, projection="3d")
    view.scatter(
        pts[:, 0],
        pts[:, 1],
        pts[:, 2],
        s=0.3,
        c=col if col is not None else pts[:, 2],
        linewidths=0,
    )
    view.plot(track[:, 0], track[:, 1], track[:, 2], "b-", lw=1.5)
    view.set_xlabel("x (m)")
    view.set_ylabel("y (m)")
    view.set_zlabel("z (m)")
    if len(pts):
        extent = np.ptp(np.vstack([pts, track]), axis=0)
        view.set_box_aspect(np.maximum(extent, 0.05 * extent.max()))  # metres look like metres
    view.set_title("3D view")
    fig.suptitle(f"{title}: {len(points)} points")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
