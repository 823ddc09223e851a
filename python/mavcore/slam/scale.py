"""Metric scale from depth (thesis 3.2): (3.3) and Algorithm 1, from the C++ core."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore import _core


def disparity_to_depth(
    disparity: float, reference_depth: float, focal: float, baseline: float
) -> float:
    """(3.3): depth (m) of a disparity against the reference plane at ``reference_depth``."""
    return _core.disparity_to_depth(disparity, reference_depth, focal, baseline)


def estimate_scale(
    visual_distances: ArrayLike, depth_distances: ArrayLike
) -> tuple[float, float, NDArray[np.bool_]]:
    """Algorithm 1: mean of the ratios (3.9) after iterative 2-sigma rejection.
    Returns (scale, sigma, kept mask); depth distances <= 0 count as missing."""
    v = np.asarray(visual_distances, dtype=float).ravel()
    d = np.asarray(depth_distances, dtype=float).ravel()
    if v.shape != d.shape:
        raise ValueError(f"{v.size} visual distances for {d.size} depth distances")
    scale, sigma, kept = _core.estimate_scale(v.tolist(), d.tolist())
    return scale, sigma, np.array(kept, dtype=bool)
