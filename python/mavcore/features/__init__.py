"""FAST / AGAST corners over an image pyramid with grid bucketing (C++ core)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from mavcore import _core


@dataclass
class CornerOptions:
    """Options of :func:`detect_corners` (thesis 3.1.2: AGAST by default, FAST optional)."""

    detector: Literal["agast", "fast"] = "agast"
    num_levels: int = 4
    threshold: int = 20
    nonmax_suppression: bool = True
    cell_size: int = 32
    max_per_cell: int = 4
    border: int = 4

    def to_core(self) -> _core.CornerOptions:
        if self.detector not in ("agast", "fast"):
            raise ValueError(f"detector must be 'agast' or 'fast', got {self.detector!r}")
        o = _core.CornerOptions()
        o.detector = (
            _core.CornerDetector.AGAST if self.detector == "agast" else _core.CornerDetector.FAST
        )
        o.num_levels = self.num_levels
        o.threshold = self.threshold
        o.nonmax_suppression = self.nonmax_suppression
        o.cell_size = self.cell_size
        o.max_per_cell = self.max_per_cell
        o.border = self.border
        return o


def detect_corners(
    image: NDArray[np.uint8], options: CornerOptions | None = None
) -> NDArray[np.float32]:
    """Corners of a grey uint8 (H, W) image: float32 (N, 4) array of x, y (level-0 pixels),
    pyramid level and detector score. Colour images are rejected, not converted."""
    image = np.asarray(image)
    if image.dtype != np.uint8 or image.ndim != 2:
        raise ValueError(
            f"image must be a 2-D uint8 array, got {image.dtype} with shape {image.shape}"
        )
    return _core.detect_corners(np.ascontiguousarray(image), (options or CornerOptions()).to_core())


__all__ = ["CornerOptions", "detect_corners"]
