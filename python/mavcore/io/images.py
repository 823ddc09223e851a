"""Image file loading with checks that name the file."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from mavcore.errors import DataFormatError


def read_image(path: Path, flags: int) -> np.ndarray:
    if not path.is_file():
        raise DataFormatError(path, "image file not found")
    image = cv2.imread(str(path), flags)
    if image is None:
        raise DataFormatError(path, "not a readable image")
    return image


def read_rgb(path: Path) -> np.ndarray:
    """(H, W, 3) uint8 RGB (channel order converted from OpenCV's BGR)."""
    image = read_image(path, cv2.IMREAD_COLOR)
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def read_gray(path: Path) -> np.ndarray:
    """(H, W) uint8 grey; colour files are converted with OpenCV's weights."""
    image = read_image(path, cv2.IMREAD_UNCHANGED)
    if image.ndim == 3:
        image = cv2.cvtColor(
            image, cv2.COLOR_BGR2GRAY if image.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
        )
    if image.dtype != np.uint8:
        raise DataFormatError(path, f"expected an 8-bit image, got {image.dtype}")
    return image


def read_depth_png(path: Path, depth_factor: float) -> np.ndarray:
    """(H, W) float32 metres from a 16-bit depth PNG (0 stays 0 = no reading)."""
    image = read_image(path, cv2.IMREAD_UNCHANGED)
    if image.dtype != np.uint16 or image.ndim != 2:
        raise DataFormatError(
            path,
            f"depth PNG must be 16-bit single-channel, got {image.dtype} with shape {image.shape}",
        )
    return image.astype(np.float32) / np.float32(depth_factor)


def write_depth_png(path: Path, depth_m: np.ndarray, depth_factor: float) -> None:
    """Write metres as a 16-bit PNG (rounded; values beyond 65535 units are an error)."""
    units = np.round(np.asarray(depth_m, dtype=np.float64) * depth_factor)
    if np.any(units > 65535) or np.any(units < 0):
        raise ValueError(
            f"depth outside [0, {65535 / depth_factor:.3f}] m cannot be stored in 16 bits"
        )
    if not cv2.imwrite(str(path), units.astype(np.uint16)):
        raise DataFormatError(path, "could not write depth PNG")
