"""RGB-D keyframe SLAM (thesis 3.1-3.2): PTAM-style tracking and mapping in the C++
core, Ceres bundle adjustment, metric scale from depth (Algorithm 1).

>>> from mavcore.slam import Slam, SlamConfig
>>> slam = Slam(camera, SlamConfig(mode="rgbd"))      # doctest: +SKIP
>>> est = slam.track(rgb, depth, t)                   # doctest: +SKIP
"""

from mavcore.slam.config import (
    MODES,
    MapperConfig,
    Mode,
    RelocalizerConfig,
    SlamConfig,
    TrackerConfig,
)
from mavcore.slam.depth_check import ImplausibleDepthError, SlamWarning
from mavcore.slam.scale import disparity_to_depth, estimate_scale
from mavcore.slam.system import Keyframe, MapperError, Slam, SlamEstimate

__all__ = [
    "MODES",
    "ImplausibleDepthError",
    "Keyframe",
    "MapperError",
    "MapperConfig",
    "Mode",
    "RelocalizerConfig",
    "Slam",
    "SlamConfig",
    "SlamEstimate",
    "SlamWarning",
    "TrackerConfig",
    "disparity_to_depth",
    "estimate_scale",
]
