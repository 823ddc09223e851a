"""The options and the report of map merging (cpp/slam/merge.h), apart from
:mod:`mavcore.slam.merge` so that :class:`~mavcore.slam.system.Slam` can use them
without importing the merge workflows built on it."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from mavcore import _core
from mavcore.config import CoreConfig, core_field

# Modes whose maps have no metric scale: a merge with them estimates Sim(3).
NON_METRIC_MODES = ("mono", "depth-first-frame")


class MergeConfig(CoreConfig):
    """Map merging: overlap search, alignment, duplicate fusion and the seam BA."""

    __core__ = _core.MergeOptions
    env_area = "MERGE"

    max_query_keyframes: int = core_field(ge=1)
    enough_keyframes: int = core_field(ge=1)
    min_keyframes: int = core_field(ge=1)
    min_correspondences: int = core_field(ge=3)
    inlier_distance: float = core_field(gt=0)
    min_reprojected_fraction: float = core_field(gt=0, le=1)
    estimate_scale: bool = core_field()
    fuse_radius: float = core_field(gt=0)
    max_patch_zmssd_per_pixel: float = core_field(gt=0)
    max_seam_keyframes: int = core_field(ge=1)
    seam_ba_iterations: int = core_field(ge=0)
    max_seam_fixed_keyframes: int = core_field(ge=0)


class NoOverlapError(RuntimeError):
    """The maps share no verified view: they are not merged (never on a guess)."""


@dataclass
class MergeReport:
    """What a merge did. ``T_a_b`` maps points of map B into map A's frame
    (x_a = T_a_b x_b; with Sim(3) its rotation block carries ``scale``). Times in ms."""

    keyframes_tried: int
    keyframes_verified: int
    keyframes_rejected: int
    keyframes_matched: int
    T_a_b: NDArray[np.float64]
    scale: float
    correspondences: int
    inliers: int
    inlier_rms_m: float
    keyframes_added: int
    points_added: int
    points_fused: int
    overlap_ms: float
    fuse_ms: float
    seam_ba_ms: float
    total_ms: float
    seam_keyframes: list[int] = field(default_factory=list)
    fused_distances: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))

    @classmethod
    def from_core(cls, d: dict) -> MergeReport:
        values = dict(d)
        values["T_a_b"] = np.array(values["T_a_b"], dtype=float)
        values["fused_distances"] = np.asarray(values["fused_distances"], dtype=float)
        values["seam_keyframes"] = list(values["seam_keyframes"])
        return cls(**values)
