"""Cylinder boundary tracker (C++ core, ViSP moving edges) and its use as the measurement
of the closed loop."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mavcore import _core
from mavcore.camera import PinholeCamera
from mavcore.config import CoreConfig


class TrackerOptions(CoreConfig):
    """Options of :class:`CylinderTracker`: the bound ``_core.CylinderTrackerOptions``
    (see cpp/servo/cylinder_tracker.h), defaults and descriptions read from it."""

    __core__ = _core.CylinderTrackerOptions

    def to_core(self) -> _core.CylinderTrackerOptions:
        return super().to_core()


@dataclass
class EdgeMeasurement:
    """The two cylinder boundaries at the principal row: pixels and calibrated x = (u - c_x)/f_x."""

    ok: bool
    u: NDArray[np.float64]  # (left, right) [px]
    x: NDArray[np.float64]  # (left, right) calibrated
    redetected: bool
    sites: tuple[int, int]


class CylinderTracker:
    """Tracks the band of a horizontal cylinder (axis along the image columns) in grey
    images of an undistorted pinhole camera. Detection on the first frame and after a loss,
    ViSP vpMeLine moving edges with sub-pixel refinement afterwards; the GIL is released."""

    def __init__(self, camera: PinholeCamera, options: TrackerOptions | None = None):
        if camera.distortion and any(abs(k) > 0 for k in camera.distortion):
            raise ValueError(
                "CylinderTracker needs undistorted images: undistort first (camera has distortion)"
            )
        self.camera = camera
        self.options = options or TrackerOptions()
        self._core = _core.CylinderEdgeTracker(
            camera.fx, camera.fy, camera.cx, camera.cy, self.options.to_core()
        )

    def track(self, image: NDArray[np.uint8]) -> EdgeMeasurement:
        """Edges in a grey (H, W) or RGB (H, W, 3) uint8 image."""
        gray = _to_gray(image)
        if gray.shape != (self.camera.height, self.camera.width):
            raise ValueError(
                f"image is {gray.shape[1]}x{gray.shape[0]} px but the camera is "
                f"{self.camera.width}x{self.camera.height}"
            )
        e = self._core.track(gray)
        return EdgeMeasurement(
            ok=e.ok,
            u=np.array([e.u_left, e.u_right]),
            x=np.array([e.x_left, e.x_right]),
            redetected=e.redetected,
            sites=(e.sites_left, e.sites_right),
        )

    def reset(self) -> None:
        self._core.reset()

    @property
    def tracking(self) -> bool:
        return bool(self._core.tracking)


def _to_gray(image: NDArray[np.uint8]) -> NDArray[np.uint8]:
    img = np.asarray(image)
    if img.dtype != np.uint8:
        raise ValueError(f"image must be uint8, got {img.dtype}")
    if img.ndim == 3 and img.shape[2] == 3:
        import cv2

        return np.asarray(cv2.cvtColor(np.ascontiguousarray(img), cv2.COLOR_RGB2GRAY), np.uint8)
    if img.ndim != 2:
        raise ValueError(f"image must be (H, W) or (H, W, 3), got shape {img.shape}")
    return np.ascontiguousarray(img)


__all__ = ["CylinderTracker", "TrackerOptions", "EdgeMeasurement"]
