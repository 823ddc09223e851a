"""Why a first RGB-D frame does not start the map: the depth image's likely fault.

The C++ tracker starts the map from the first frame whose corners have enough depth
readings in ``[mapper.min_depth, mapper.max_depth]``; otherwise it answers
``not_initialized`` and waits for the next frame. Depth in the wrong unit (raw
millimetres instead of metres, a wrong ``depth_factor``) or depth full of holes
then looks like a sequence that never starts. :class:`~mavcore.slam.Slam` calls
:func:`diagnose_depth` on such a frame: a unit error raises
:class:`ImplausibleDepthError` at once, anything else is a :class:`SlamWarning`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

# Median depth outside this range (metres) is no RGB-D camera indoors or outdoors:
# a unit error (millimetres are 1000x, a TUM PNG read raw 5000x).
MEDIAN_DEPTH_RANGE_M = (0.1, 20.0)
# Fewer pixels than this with a usable depth is worth a reason.
MIN_USABLE_FRACTION = 0.2


class ImplausibleDepthError(ValueError):
    """The depth image cannot be metres (e.g. millimetres): the likely cause is named."""


class SlamWarning(UserWarning):
    """The SLAM cannot start (or go on) and says why; the run continues."""


@dataclass(frozen=True)
class DepthDiagnosis:
    message: str
    fatal: bool  # a unit error: raise rather than warn


def diagnose_depth(
    depth: NDArray[np.float32], min_depth: float, max_depth: float
) -> DepthDiagnosis:
    """The likely reason why ``depth`` (metres, 0 or NaN = no reading) cannot start the
    map with usable depth in ``[min_depth, max_depth]``."""
    reading = np.isfinite(depth) & (depth > 0)
    n = int(reading.sum())
    holes = 1.0 - n / depth.size
    if n == 0:
        return DepthDiagnosis(
            "the depth image has no reading at all (every pixel 0 or NaN): is the depth "
            "stream connected, or the depth files the right ones?",
            fatal=False,
        )
    median = float(np.median(depth[reading]))
    lo, hi = MEDIAN_DEPTH_RANGE_M
    if median > hi and median > max_depth:
        return DepthDiagnosis(
            f"median depth {median:.4g} m is no RGB-D scene: depth in millimetres or raw "
            f"sensor units? Divide raw values by the camera's depth_factor (TUM PNGs: 5000 "
            f"per metre, most other sensors 1000); mavcore expects float32 metres",
            fatal=True,
        )
    if median < lo and median < min_depth:
        return DepthDiagnosis(
            f"median depth {median:.4g} m is no RGB-D scene: depth divided by the depth "
            f"factor twice, or in kilometres? mavcore expects float32 metres",
            fatal=True,
        )
    usable = float(((depth >= min_depth) & (depth <= max_depth)).mean())
    where = (
        f"{100 * usable:.0f}% of the pixels have depth in [{min_depth:g}, {max_depth:g}] m "
        f"(median {median:.3g} m, {100 * holes:.0f}% without a reading)"
    )
    if usable < MIN_USABLE_FRACTION and median > max_depth:
        cause = (
            "the scene is mostly beyond mapper.max_depth: a depth factor 1000 instead of "
            "5000 makes depth 5x too far; otherwise raise mapper.max_depth"
        )
    elif usable < MIN_USABLE_FRACTION and median < min_depth:
        cause = "the scene is mostly nearer than mapper.min_depth"
    elif usable < MIN_USABLE_FRACTION:
        cause = (
            "the depth image is mostly holes, so the corners find no depth: check the "
            "sensor's range and the registration of depth to the colour image"
        )
    else:
        cause = (
            "too few corners have a depth reading (holes at the corners, or too little "
            "texture): the SLAM retries on each frame"
        )
    return DepthDiagnosis(f"the first frame did not start the map: {where}; {cause}", False)
