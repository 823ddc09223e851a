"""Pictures of a map: top view and 3D view with the camera path (matplotlib, Agg)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore.mapping.cubes import Cubes, CubeState

_MAX_PLOTTED = 40_000  # points drawn per panel; more only slows the picture down
_AXES = np.eye(3)


def _axis_name(v: NDArray) -> str | None:
    """'x', '-y', ... for a world axis, None for any other direction."""
    for i, name in enumerate("xyz"):
        for sign, prefix in ((1.0, ""), (-1.0, "-")):
            if np.allclose(v, sign * _AXES[i], atol=1e-9):
                return prefix + name
    return None


def view_basis(up: ArrayLike = (0.0, 0.0, 1.0)) -> tuple[NDArray[np.float64], list[str]]:
    """Rows (h1, h2, up) of a right-handed orthonormal world basis whose third axis is
    ``up``, and their axis labels. h1 is the world's x axis made horizontal (y when up
    is close to x): with up = z the plot axes are the world's x, y, z."""
    u = np.asarray(up, dtype=float).reshape(3)
    if not np.all(np.isfinite(u)) or np.linalg.norm(u) < 1e-12:
        raise ValueError(f"up must be a non-zero 3-vector, got {u}")
    u = u / np.linalg.norm(u)
    seed = _AXES[0] if abs(u[0]) < 0.9 else _AXES[1]
    h1 = seed - (seed @ u) * u
    h1 /= np.linalg.norm(h1)
    basis = np.vstack([h1, np.cross(u, h1), u])
    labels = [
        _axis_name(b) or f"{name} (m, world {np.round(b, 2).tolist()})"
        for b, name in zip(basis, ("h1", "h2", "up"))
    ]
    return basis, [label if " " in label else f"{label} (m)" for label in labels]


def plot_map(
    path: str | Path,
    points: NDArray,
    colors: NDArray | None,
    camera_path: NDArray | Sequence[NDArray],
    cubes: Cubes | None = None,
    title: str = "mavcore map",
    up: ArrayLike = (0.0, 0.0, 1.0),
) -> Path:
    """Write a PNG: left the top view of the dense map (looking down ``up``, the world's
    vertical: z for ground-truth worlds, -y of the first camera for a SLAM world whose
    origin is that camera) with the camera path and the obstacle cubes, right a 3D view
    of the same with ``up`` upward. ``camera_path`` is one (N, 3) path, or a list of
    them (one per vehicle)."""
    from mavcore.report import pyplot

    plt = pyplot()

    rng = np.random.default_rng(0)
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    keep = (
        rng.choice(len(pts), _MAX_PLOTTED, replace=False)
        if len(pts) > _MAX_PLOTTED
        else slice(None)
    )
    basis, labels = view_basis(up)
    pts = pts[keep] @ basis.T  # plot coordinates (h1, h2, up)
    col = None if colors is None else np.asarray(colors)[keep] / 255.0
    given = [camera_path] if isinstance(camera_path, np.ndarray) else list(camera_path)
    tracks = [np.asarray(g, dtype=float).reshape(-1, 3) @ basis.T for g in given]
    track = np.vstack(tracks) if tracks else np.zeros((0, 3))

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
        obstacle = cubes.centres[cubes.states == CubeState.OBSTACLE] @ basis.T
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
    for v, vehicle_track in enumerate(tracks):
        colour = f"C{v}" if len(tracks) > 1 else "b"
        name = f"vehicle {v + 1} " if len(tracks) > 1 else ""
        xy = vehicle_track[:, :2]
        top.plot(xy[:, 0], xy[:, 1], "-", color=colour, lw=1.5, label=f"{name}camera path")
        if len(xy):
            top.plot(xy[:1, 0], xy[:1, 1], "o", color=colour, ms=5, label=f"{name}first camera")
    top.set_xlabel(labels[0])
    top.set_ylabel(labels[1])
    top.set_aspect("equal", adjustable="datalim")
    vertical = _axis_name(basis[2]) or str(np.round(basis[2], 2).tolist())
    top.set_title(f"top view ({vertical} up)")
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
    for v, vehicle_track in enumerate(tracks):
        colour = f"C{v}" if len(tracks) > 1 else "b"
        xyz = vehicle_track.T
        view.plot(xyz[0], xyz[1], xyz[2], "-", color=colour, lw=1.5)
    view.set_xlabel(labels[0])
    view.set_ylabel(labels[1])
    view.set_zlabel(labels[2])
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
