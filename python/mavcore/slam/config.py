"""Configuration of the RGB-D keyframe SLAM (``mavcore slam --config FILE``).

Every field mirrors a member of the C++ options (``_core.TrackerOptions``,
``_core.MapperOptions``, ``_core.SlamOptions``): default and description are read from
the bound structs (see :mod:`mavcore.config`), so the YAML, the Python API and the C++
options can never disagree; here only the validation bounds are added."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from mavcore import _core
from mavcore.config import CoreConfig, core_field, enum_names

Mode = Literal["mono", "depth-first-frame", "depth-every-frame", "rgbd"]
MODES: tuple[str, ...] = enum_names(_core.DepthMode)
_SLAM_DEFAULTS = _core.SlamOptions()


class TrackerConfig(CoreConfig):
    """Tracking (thesis 3.1.1): corners, patch search, robust pose, LOST test."""

    __core__ = _core.TrackerOptions
    __core_default__ = _SLAM_DEFAULTS.tracker  # the defaults SlamOptions gives it
    # The corner detector's options as fields of this section, under their YAML names.
    __core_flatten__ = {
        "corners": {
            "detector": "detector",
            "threshold": "corner_threshold",
            "cell_size": "corner_cell_size",
            "max_per_cell": "corners_per_cell",
            "num_levels": "pyramid_levels",
        }
    }

    detector: Literal["agast", "fast"] = core_field()
    corner_threshold: int = core_field(ge=1, le=255)
    corner_cell_size: int = core_field(ge=4)
    corners_per_cell: int = core_field(ge=0)
    pyramid_levels: int = core_field(ge=1, le=6)
    corner_border: int = core_field(ge=0)
    detect_min_level: int = core_field(ge=0)
    coarse_points: int = core_field(ge=0)
    coarse_min_level: int = core_field(ge=0)
    fine_points: int = core_field(ge=10)
    coarse_radius: float = core_field(gt=0)
    fine_radius: float = core_field(gt=0)
    max_zmssd_per_pixel: float = core_field(gt=0)
    pose_iterations: int = core_field(ge=1)
    pixel_sigma: float = core_field(gt=0)
    min_inliers: int = core_field(ge=6)
    min_inlier_ratio: float = core_field(ge=0, le=1)
    max_scale_deviation: float = core_field(gt=0)
    max_metric_scale_deviation: float = core_field(gt=0)
    max_acceleration: float = core_field(gt=0)
    max_angular_acceleration: float = core_field(gt=0)
    max_speed: float = core_field(gt=0)
    max_angular_speed: float = core_field(gt=0)
    motion_noise_sigmas: float = core_field(ge=0)
    depth_sigma_a: float = core_field(gt=0)
    depth_sigma_b: float = core_field(ge=0)


class MapperConfig(CoreConfig):
    """Mapping (thesis 3.1.1-3.1.2): keyframes, new points, bundle adjustment, culling."""

    __core__ = _core.MapperOptions
    __core_default__ = _SLAM_DEFAULTS.mapper

    keyframe_distance_ratio: float = core_field(gt=0)
    keyframe_angle_deg: float = core_field(gt=0)
    keyframe_min_match_ratio: float = core_field(ge=0, le=1)
    keyframe_min_frames: int = core_field(ge=1)
    map_min_level: int = core_field(ge=0)
    max_new_points: int = core_field(ge=1)
    min_point_separation: float = core_field(gt=0)
    min_depth: float = core_field(gt=0)
    max_depth: float = core_field(gt=0)
    local_ba_keyframes: int = core_field(ge=2)
    local_ba_iterations: int = core_field(ge=1)
    global_ba_interval: int = core_field(ge=0)
    global_ba_iterations: int = core_field(ge=1)
    huber_pixels: float = core_field(gt=0)
    redundant_keyframe_ratio: float = core_field(gt=0, le=1)
    debug_ba_iteration_delay_ms: float = core_field(ge=0)
    synchronous: bool = core_field()


class RelocalizerConfig(CoreConfig):
    """Relocalization (thesis 3.1.3): small blurry images + ESM rotation, then ORB
    descriptors + PnP; a LOST tracker (or a new camera) tries it every frame."""

    __core__ = _core.RelocalizerOptions
    __core_default__ = _SLAM_DEFAULTS.relocalizer
    __core_flatten__ = {
        "small_image": {
            "width": "small_image_width",
            "blur_sigma": "small_image_blur_sigma",
            "esm_iterations": "esm_iterations",
        }
    }

    small_image_width: int = core_field(ge=8)
    small_image_blur_sigma: float = core_field(ge=0)
    esm_iterations: int = core_field(ge=1)
    small_image_candidates: int = core_field(ge=0)
    small_image_shortlist: int = core_field(ge=1)
    descriptor_keyframes: int = core_field(ge=1)
    max_query_features: int = core_field(ge=10)
    max_descriptor_distance: int = core_field(ge=1, le=256)
    descriptor_ratio: float = core_field(gt=0, le=1)
    pnp_reprojection_px: float = core_field(gt=0)
    pnp_min_inliers: int = core_field(ge=4)
    pnp_iterations: int = core_field(ge=1)


class SlamConfig(CoreConfig):
    """All SLAM parameters; ``mode`` selects how depth is used (thesis 3.2):

    - ``mono``: no depth; two-view start with an arbitrary scale (Table 3.1 "RGB").
    - ``depth-first-frame``: the map starts from the first frame's depth, then grows as
      a monocular map (triangulated points, reprojection-only BA): Table 3.2 "1 fr.".
    - ``depth-every-frame``: Algorithm 1 every frame (an impossible scale means LOST)
      and every keyframe (the local map is rescaled to metric); each keyframe's depth
      seeds its new points and enters BA; tracking uses reprojection only.
    - ``rgbd`` (default, beyond the thesis): depth also a measurement in tracking.
    """

    __core__ = _core.SlamOptions
    env_area = "SLAM"

    mode: Mode = core_field()
    tracker: TrackerConfig = Field(default_factory=TrackerConfig)
    mapper: MapperConfig = Field(default_factory=MapperConfig)
    relocalizer: RelocalizerConfig = Field(default_factory=RelocalizerConfig)

    def to_core(self) -> _core.SlamOptions:
        """The C++ options struct."""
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
        return super().to_core()
