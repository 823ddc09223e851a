"""Maps from posed RGB-D frames (thesis 3.3 and 3.5.3).

- dense coloured map with the multi-resolution subsampling (3.12) and the time
  sampling (3.13)-(3.14): :func:`depth_to_cloud`, :class:`DenseMap`, :func:`select_frames`;
- sparse map of SLAM points: :func:`write_ply` takes any (N, 3) / (N, 6) array;
- OctoMap occupancy with ray casting: :class:`OccupancyMap` (``.bt`` / ``.ot``);
- the thesis' cube map with states and vanishing: :class:`CubeMap`;
- everything at once from a sequence: :func:`build_from_sequence`, :class:`MapBuilder`;
  from several vehicles in one world: :func:`build_from_sequences`.
"""

from __future__ import annotations

from mavcore.mapping.builder import (
    MapBuilder,
    MapStats,
    build_from_sequence,
    build_from_sequences,
    frame_poses,
)
from mavcore.mapping.cloud import DenseMap, PointCloud, depth_to_cloud, sampling_steps
from mavcore.mapping.config import (
    CubeConfig,
    MappingConfig,
    OccupancyConfig,
    RateConfig,
    SubsamplingConfig,
)
from mavcore.mapping.cubes import CubeMap, Cubes, CubeState
from mavcore.mapping.occupancy import Occupancy, OccupancyMap
from mavcore.mapping.ply import read_ply, write_ply
from mavcore.mapping.rate import mean_speeds, select_frames, update_rate

__all__ = [
    "CubeConfig",
    "CubeMap",
    "CubeState",
    "Cubes",
    "DenseMap",
    "MapBuilder",
    "MapStats",
    "MappingConfig",
    "Occupancy",
    "OccupancyConfig",
    "OccupancyMap",
    "PointCloud",
    "RateConfig",
    "SubsamplingConfig",
    "build_from_sequence",
    "build_from_sequences",
    "depth_to_cloud",
    "frame_poses",
    "mean_speeds",
    "read_ply",
    "sampling_steps",
    "select_frames",
    "update_rate",
    "write_ply",
]
