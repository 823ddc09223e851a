"""Sampled RGB-D clouds (3.12) and the accumulated dense coloured map (thesis 3.3.1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore import _core
from mavcore.camera import PinholeCamera
from mavcore.mapping.config import SubsamplingConfig


@dataclass
class PointCloud:
    """World points (N, 3) float32, colours (N, 3) uint8 RGB or None, sensor origin (3,)."""

    points: NDArray[np.float32]
    colors: NDArray[np.uint8] | None
    origin: NDArray[np.float64]

    def __len__(self) -> int:
        return len(self.points)


def sampling_steps(z_c: float, config: SubsamplingConfig | None = None) -> tuple[int, int]:
    """(3.12): (row step, column step) for a cell whose mean depth is ``z_c`` metres."""
    rows, cols = _core.subsampling_steps((config or SubsamplingConfig()).to_core(), float(z_c))
    return int(rows), int(cols)


def depth_to_cloud(
    depth: ArrayLike,
    camera: PinholeCamera,
    T_world_cam: ArrayLike,
    rgb: ArrayLike | None = None,
    config: SubsamplingConfig | None = None,
) -> PointCloud:
    """World cloud of a metric depth image (float32 (H, W), 0 = no reading), sampled
    cell by cell with the (3.12) steps (``config.enabled=False``: every valid pixel) and
    coloured from the registered RGB image. Distortion is not applied (depth images are
    taken as undistorted and registered to the RGB camera)."""
    d = np.asarray(depth)
    if d.ndim != 2:
        raise ValueError(f"depth must be a 2-D image, got shape {d.shape}")
    if not np.issubdtype(d.dtype, np.floating):
        # A raw sensor image (uint16 millimetres, TUM's 5000 per metre) would otherwise
        # become points kilometres away without a word.
        raise ValueError(
            f"depth must be float metres (0 = no reading), got {d.dtype}; divide a raw "
            "sensor image by its depth factor first (TumSequence.load_depth does)"
        )
    if d.shape != (camera.height, camera.width):
        raise ValueError(
            f"depth is {d.shape[1]}x{d.shape[0]} but the camera is {camera.width}x{camera.height}"
        )
    T = np.asarray(T_world_cam, dtype=float)
    if T.shape != (4, 4):
        raise ValueError(f"T_world_cam must be 4x4, got {T.shape}")
    R = T[:3, :3]
    rigid = (  # max-abs tests: a quarter of np.allclose's cost, this runs every frame
        np.isfinite(T).all()
        and np.abs(T[3] - (0.0, 0.0, 0.0, 1.0)).max() < 1e-9
        and np.abs(R.T @ R - np.eye(3)).max() < 1e-4
        and np.linalg.det(R) > 0
    )
    if not rigid:  # a NaN, scaled or mirrored pose would bend the map silently
        raise ValueError(f"T_world_cam must be a finite rigid transform, got\n{T}")
    image = None
    if rgb is not None:
        image = np.asarray(rgb)
        if image.dtype != np.uint8 or image.shape != d.shape + (3,):
            raise ValueError(f"rgb must be uint8 {d.shape + (3,)}, got {image.dtype} {image.shape}")
        image = np.ascontiguousarray(image)
    xyz, colors = _core.subsample_depth(
        np.ascontiguousarray(d, dtype=np.float32),
        image,
        camera.fx,
        camera.fy,
        camera.cx,
        camera.cy,
        T,
        (config or SubsamplingConfig()).to_core(),
    )
    return PointCloud(xyz, colors, T[:3, 3].copy())


class DenseMap:
    """Accumulated coloured world points of the frames taken into the map."""

    def __init__(self) -> None:
        self._points: list[NDArray[np.float32]] = []
        self._colors: list[NDArray[np.uint8]] = []
        self.frames = 0

    def add(self, cloud: PointCloud) -> None:
        """Append a cloud; all clouds of a map are coloured, or none is."""
        if self.frames and (cloud.colors is not None) != bool(self._colors):
            # Mixing would leave fewer colours than points (a PLY that cannot be written).
            raise ValueError(
                "a cloud without colours added to a coloured map"
                if self._colors
                else "a coloured cloud added to a map without colours"
            )
        self._points.append(cloud.points)
        if cloud.colors is not None:
            self._colors.append(cloud.colors)
        self.frames += 1
        self._compact()

    def _compact(self) -> None:
        # Keep few chunks so that reading the map back is one concatenation.
        if len(self._points) > 64:
            self._points = [np.concatenate(self._points)]
            if self._colors:
                self._colors = [np.concatenate(self._colors)]

    @property
    def points(self) -> NDArray[np.float32]:
        if not self._points:
            return np.zeros((0, 3), np.float32)
        self._points = [np.concatenate(self._points)]
        return self._points[0]

    @property
    def colors(self) -> NDArray[np.uint8] | None:
        if not self._colors:
            return None
        self._colors = [np.concatenate(self._colors)]
        return self._colors[0]

    def __len__(self) -> int:
        return int(sum(len(p) for p in self._points))

    @property
    def nbytes(self) -> int:
        """Memory of the stored points and colours (bytes)."""
        return int(sum(p.nbytes for p in self._points) + sum(c.nbytes for c in self._colors))
