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
_R = _DEFAULT.relocalizer
_S = _R.small_image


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
    motion_noise_sigmas: float = Field(_T.motion_noise_sigmas, ge=0)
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


class RelocalizerConfig(ConfigModel):
    """Relocalization (thesis 3.1.3): small blurry images + ESM rotation, then ORB
    descriptors + PnP; a LOST tracker (or a new camera) tries it every frame."""

    enabled: bool = Field(
        _R.enabled, description="relocalize when LOST (false: search around the last pose)"
    )
    small_image_width: int = Field(
        _S.width, ge=8, description="small image width (px; the thesis' 80x60)"
    )
    small_image_blur_sigma: float = Field(
        _S.blur_sigma, ge=0, description="Gaussian blur of the small image (its pixels)"
    )
    esm_iterations: int = Field(_S.esm_iterations, ge=1, description="ESM steps at most")
    small_image_candidates: int = Field(
        _R.small_image_candidates, ge=0, description="closest keyframes tried by the tracker"
    )
    use_descriptors: bool = Field(
        _R.use_descriptors, description="second stage: ORB descriptors + PnP RANSAC"
    )
    descriptor_keyframes: int = Field(_R.descriptor_keyframes, ge=1)
    max_query_features: int = Field(_R.max_query_features, ge=10)
    max_descriptor_distance: int = Field(_R.max_descriptor_distance, ge=1, le=256)
    descriptor_ratio: float = Field(_R.descriptor_ratio, gt=0, le=1)
    pnp_reprojection_px: float = Field(_R.pnp_reprojection_px, gt=0)
    pnp_min_inliers: int = Field(_R.pnp_min_inliers, ge=4)
    pnp_iterations: int = Field(_R.pnp_iterations, ge=1)


_SMALL_IMAGE_FIELDS = {
    "small_image_width": "width",
    "small_image_blur_sigma": "blur_sigma",
    "esm_iterations": "esm_iterations",
}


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
    relocalizer: RelocalizerConfig = Field(default_factory=RelocalizerConfig)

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
        relocalizer, small = o.relocalizer, o.relocalizer.small_image
        for name in RelocalizerConfig.model_fields:
            value = getattr(self.relocalizer, name)
            if name in _SMALL_IMAGE_FIELDS:
                setattr(small, _SMALL_IMAGE_FIELDS[name], value)
            else:
                setattr(relocalizer, name, value)
        relocalizer.small_image = small
        o.relocalizer = relocalizer
        return o
