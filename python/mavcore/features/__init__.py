"""FAST / AGAST corners over an image pyramid with grid bucketing (C++ core)."""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray

from mavcore import _core
from mavcore.config import CoreConfig, core_field


class CornerOptions(CoreConfig):
    """Options of :func:`detect_corners` (thesis 3.1.2: AGAST by default, FAST optional);
    fields, defaults and descriptions are those of the bound ``_core.CornerOptions``."""

    __core__ = _core.CornerOptions

    detector: Literal["agast", "fast"] = core_field()

    def to_core(self) -> _core.CornerOptions:
        return super().to_core()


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
