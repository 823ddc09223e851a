"""Configuration of the RGB-D keyframe SLAM (``mavcore slam --config FILE``).

Defaults are read from the C++ core itself, so the YAML, the Python API and the
C++ options can never disagree."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from mavcore import _core
from mavcore.config import ConfigModel
from mavcore.features import CornerOptions

Mode = Literal["mono", "depth-first-frame", "depth-every-frame", "rgbd"]
MODES: tuple[str, ...] = ("mono", "depth-first-frame", "depth-every-frame", "rgbd")

_DEFAULT = _core.SlamOptions()
_T = _DEFAULT.tracker
_M = _DEFAULT.mapper
_C = _T.corners


# TrackerConfig fields that go into the corner detector options instead.
_CORNER_FIELDS = {
    "detector",
    "corner_threshold",
    "corner_cell_size",
    "corners_per_cell",
    "pyramid_levels",
}


class TrackerConfig(ConfigModel):
    """Tracking (thesis 3.1.1): corners, patch search, robust pose, LOST test."""

    detector: Literal["agast", "fast"] = "agast"
    corner_threshold: int = Field(_C.threshold, ge=1, le=255)
    corner_cell_size: int = Field(_C.cell_size, ge=4)
    corners_per_cell: int = Field(_C.max_per_cell, ge=0)
    pyramid_levels: int = Field(_C.num_levels, ge=1, le=6)
    detect_min_level: int = Field(
        _T.detect_min_level,
        ge=0,
        description="corners detected per frame only on levels >= this; finer levels are "
        "searched pixel by pixel (keyframes get all levels)",
    )
    coarse_points: int = Field(_T.coarse_points, ge=0)
    coarse_min_level: int = Field(_T.coarse_min_level, ge=0)
    fine_points: int = Field(_T.fine_points, ge=10)
    coarse_radius: float = Field(_T.coarse_radius, gt=0)
    fine_radius: float = Field(_T.fine_radius, gt=0)
    max_zmssd_per_pixel: float = Field(_T.max_zmssd_per_pixel, gt=0)
    pose_iterations: int = Field(_T.pose_iterations, ge=1)
    pixel_sigma: float = Field(_T.pixel_sigma, gt=0)
    min_inliers: int = Field(_T.min_inliers, ge=6)
    min_inlier_ratio: float = Field(_T.min_inlier_ratio, ge=0, le=1)
    max_scale_deviation: float = Field(_T.max_scale_deviation, gt=0)
    max_metric_scale_deviation: float = Field(_T.max_metric_scale_deviation, gt=0)
    max_acceleration: float = Field(_T.max_acceleration, gt=0)
    max_angular_acceleration: float = Field(_T.max_angular_acceleration, gt=0)
    max_speed: float = Field(_T.max_speed, gt=0)
    max_angular_speed: float = Field(_T.max_angular_speed, gt=0)
    depth_sigma_a: float = Field(_T.depth_sigma_a, gt=0)
    depth_sigma_b: float = Field(_T.depth_sigma_b, ge=0)


class MapperConfig(ConfigModel):
    """Mapping (thesis 3.1.1-3.1.2): keyframes, new points, bundle adjustment, culling."""

    keyframe_distance_ratio: float = Field(_M.keyframe_distance_ratio, gt=0)
    keyframe_angle_deg: float = Field(_M.keyframe_angle_deg, gt=0)
    keyframe_min_match_ratio: float = Field(_M.keyframe_min_match_ratio, ge=0, le=1)
    keyframe_min_frames: int = Field(_M.keyframe_min_frames, ge=1)
    map_min_level: int = Field(
        _M.map_min_level, ge=0, description="1 = map only the 3 coarsest of 4 levels (thesis 3.1.2)"
    )
    max_new_points: int = Field(_M.max_new_points, ge=1)
    min_point_separation: float = Field(_M.min_point_separation, gt=0)
    min_depth: float = Field(_M.min_depth, gt=0)
    max_depth: float = Field(_M.max_depth, gt=0)
    local_ba_keyframes: int = Field(_M.local_ba_keyframes, ge=2)
    local_ba_iterations: int = Field(_M.local_ba_iterations, ge=1)
    global_ba_interval: int = Field(_M.global_ba_interval, ge=0)
    global_ba_iterations: int = Field(_M.global_ba_iterations, ge=1)
    huber_pixels: float = Field(_M.huber_pixels, gt=0)
    redundant_keyframe_ratio: float = Field(_M.redundant_keyframe_ratio, gt=0, le=1)
    synchronous: bool = Field(
        _M.synchronous, description="map in the tracking thread: deterministic, slower"
    )
    debug_ba_iteration_delay_ms: float = Field(
        _M.debug_ba_iteration_delay_ms,
        ge=0,
        description="test hook: extra time per bundle-adjustment iteration (ms), emulating "
        "a loaded machine",
    )
    debug_fail_at_keyframe: int = Field(
        _M.debug_fail_at_keyframe,
        ge=-1,
        description="test hook: the mapper fails on its n-th queued keyframe (-1 = never); "
        "the next track / wait_for_mapper / save raises MapperError",
    )


class SlamConfig(ConfigModel):
    """All SLAM parameters; ``mode`` selects how depth is used (thesis 3.2):

    - ``mono``: no depth; two-view start with an arbitrary scale (Table 3.1 "RGB").
    - ``depth-first-frame``: the map starts from the first frame's depth, then grows as
      a monocular map (triangulated points, reprojection-only BA): Table 3.2 "1 fr.".
    - ``depth-every-frame``: Algorithm 1 every frame (an impossible scale means LOST)
      and every keyframe (the local map is rescaled to metric); each keyframe's depth
      seeds its new points and enters BA; tracking uses reprojection only.
    - ``rgbd`` (default, beyond the thesis): depth also a measurement in tracking.
    """

    mode: Mode = "rgbd"
    tracker: TrackerConfig = Field(default_factory=TrackerConfig)
    mapper: MapperConfig = Field(default_factory=MapperConfig)

    def to_core(self) -> _core.SlamOptions:
        """The C++ options struct."""
        o = _core.SlamOptions()
        o.mode = _core.parse_depth_mode(self.mode)
        t, m = self.tracker, self.mapper
        if m.map_min_level >= t.pyramid_levels:
            raise ValueError(
                f"mapper.map_min_level {m.map_min_level} must be below tracker.pyramid_levels "
                f"{t.pyramid_levels}"
            )
        if m.min_depth >= m.max_depth:
            raise ValueError(
                f"mapper.min_depth {m.min_depth} must be below max_depth {m.max_depth}"
            )
        corners = CornerOptions(
            detector=t.detector,
            threshold=t.corner_threshold,
            cell_size=t.corner_cell_size,
            max_per_cell=t.corners_per_cell,
            num_levels=t.pyramid_levels,
            border=_C.border,
        ).to_core()
        tracker = o.tracker
        tracker.corners = corners
        for name in TrackerConfig.model_fields:
            if name not in _CORNER_FIELDS:
                setattr(tracker, name, getattr(t, name))
        o.tracker = tracker
        mapper = o.mapper
        for name in MapperConfig.model_fields:
            setattr(mapper, name, getattr(m, name))
        o.mapper = mapper
        return o
