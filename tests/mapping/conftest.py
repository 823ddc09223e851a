"""Scenes and sequences for the mapping tests, rendered by mavcore.synth (noise-free)."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.camera import PinholeCamera
from mavcore.mapping import SubsamplingConfig
from mavcore.synth import Box, Scene, render_depth

# Half resolution keeps the ray casting quick; the maps do not care.
SMALL_CAMERA = PinholeCamera(262.5, 262.5, 159.5, 119.5, 320, 240)
# The thesis' cells and steps are for 640x480; halve them with the image.
HALF_SUBSAMPLING = SubsamplingConfig(
    cell_rows=20,
    cell_cols=20,
    step_rows_near=3,
    step_rows_far=5,
    step_cols_near=5,
    step_cols_far=10,
)

# A floating box whose faces lie on mid-planes of the 10 cm cells (x, y in -0.25..0.35,
# z in 0.25..0.85), so every surface point falls unambiguously in one cell.
BOX_CENTRE = np.array([0.05, 0.05, 0.55])
BOX_HALF = 0.3


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """T_world_cam of a camera at ``eye`` whose optical axis (z) points at ``target``."""
    eye, target, up = (np.asarray(v, float) for v in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)  # image rows run downward
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, y, z])
    T[:3, 3] = eye
    return T


@pytest.fixture(scope="session")
def box_views():
    """(scene, [(depth, T_world_cam)]) of 8 views around the box from 1.6 m, above it."""
    scene = Scene([Box(tuple(BOX_CENTRE), (2 * BOX_HALF,) * 3)], name="box")
    views = []
    for a in np.linspace(0, 2 * np.pi, 8, endpoint=False):
        eye = BOX_CENTRE + [1.6 * np.cos(a), 1.6 * np.sin(a), 0.8]
        T = look_at(eye, BOX_CENTRE)
        depth, _ = render_depth(scene, SMALL_CAMERA, T)
        views.append((depth, T))
    return scene, views


def shell_cells(res: float = 0.1) -> set[tuple[int, int, int]]:
    """Integer cells (floor(p / res)) crossed by the box surface."""
    k = np.arange(-10, 12)
    g = np.stack(np.meshgrid(k, k, k, indexing="ij"), -1).reshape(-1, 3)
    centres = (g + 0.5) * res
    cheb = np.max(np.abs(centres - BOX_CENTRE), axis=1)
    return {tuple(c) for c in g[np.abs(cheb - BOX_HALF) < 1e-6]}


def cell_keys(centres: np.ndarray, res: float = 0.1) -> set[tuple[int, int, int]]:
    return {tuple(k) for k in np.floor(np.asarray(centres) / res).astype(int)}
