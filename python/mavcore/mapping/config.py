"""Configuration of the mapping capability (one YAML file, sections per stage)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from mavcore import _core
from mavcore.config import ConfigModel


class SubsamplingConfig(ConfigModel):
    """Multi-resolution disparity/depth subsampling (3.12).

    The step at a cell of mean depth Z_C is interpolated linearly between the ``*_near``
    step (at Z_min) and the ``*_far`` step (at Z_max). The defaults make near cells dense
    and far ones sparse, as the Fig 3.5 caption and issue 4 describe; swapping near and
    far gives (3.12) exactly as printed (Delta_max at Z_min).
    """

    enabled: bool = True
    cell_rows: int = Field(default=40, gt=0, description="D_R: cell height (px)")
    cell_cols: int = Field(default=40, gt=0, description="D_C: cell width (px)")
    step_rows_near: int = Field(default=5, ge=1, description="Delta_R at Z_min (Fig 3.6: 5)")
    step_rows_far: int = Field(default=10, ge=1, description="Delta_R at Z_max (Fig 3.6: 10)")
    step_cols_near: int = Field(default=10, ge=1, description="Delta_C at Z_min (Fig 3.6: 10)")
    step_cols_far: int = Field(default=20, ge=1, description="Delta_C at Z_max (Fig 3.6: 20)")
    z_min: float = Field(default=0.5, gt=0, description="nearest depth of the law (m)")
    z_max: float = Field(default=4.0, gt=0, description="farthest depth of the law (m)")

    @model_validator(mode="after")
    def _check_range(self) -> SubsamplingConfig:
        if self.z_max <= self.z_min:
            raise ValueError(f"z_max ({self.z_max}) must exceed z_min ({self.z_min})")
        return self

    def to_core(self) -> _core.SubsamplingOptions:
        o = _core.SubsamplingOptions()
        o.cell_rows, o.cell_cols = self.cell_rows, self.cell_cols
        o.z_min, o.z_max = self.z_min, self.z_max
        if self.enabled:
            o.step_rows_near, o.step_rows_far = self.step_rows_near, self.step_rows_far
            o.step_cols_near, o.step_cols_far = self.step_cols_near, self.step_cols_far
        else:  # every valid pixel
            o.step_rows_near = o.step_rows_far = o.step_cols_near = o.step_cols_far = 1
        return o


class RateConfig(ConfigModel):
    """Time sampling of the frames taken into the map, (3.13)-(3.14).

    ``law="motion"`` (default) takes frames at F_min at rest and F_max at v_max or
    omega_max, which is what the text asks for (no useless points while the platform is
    almost still). ``law="as_printed"`` is (3.13) as printed, F = F_max - (F_max - F_min)
    max(v/v_max, w/w_max), which does the opposite (F_max at rest).
    """

    enabled: bool = True
    f_min: float = Field(default=10.0, gt=0, description="F_min (Hz), Fig 3.6")
    f_max: float = Field(default=20.0, gt=0, description="F_max (Hz), Fig 3.6")
    v_max: float = Field(
        default=0.6, gt=0, description="linear speed of F_max (m/s); thesis 3.4.2 flies at 0.6"
    )
    w_max: float = Field(default=1.0, gt=0, description="angular speed of F_max (rad/s)")
    k: int = Field(default=5, ge=1, description="poses averaged in (3.14)")
    law: Literal["motion", "as_printed"] = "motion"

    @model_validator(mode="after")
    def _check_rates(self) -> RateConfig:
        if self.f_max < self.f_min:
            raise ValueError(f"f_max ({self.f_max}) must be >= f_min ({self.f_min})")
        return self


class OccupancyConfig(ConfigModel):
    """OctoMap occupancy (ray casting from the sensor origin)."""

    resolution: float = Field(default=0.1, gt=0, description="leaf size (m); thesis: 10 cm")
    max_range: float = Field(default=-1.0, description="rays cut at this range (m); <= 0: none")
    prob_hit: float = Field(default=0.7, gt=0.5, lt=1)
    prob_miss: float = Field(default=0.4, gt=0, lt=0.5)
    discretize: bool = Field(default=False, description="one ray per end cell (faster, coarser)")
    source: Literal["subsampled", "full"] = Field(
        default="subsampled",
        description="cloud inserted: the (3.12) subsampled one, or every valid pixel (best "
        "with discretize: true; benchmarks/mapping_bench.py compares them)",
    )

    def to_core(self) -> _core.OccupancyOptions:
        o = _core.OccupancyOptions()
        o.resolution, o.max_range = self.resolution, self.max_range
        o.prob_hit, o.prob_miss, o.discretize = self.prob_hit, self.prob_miss, self.discretize
        return o


class CubeConfig(ConfigModel):
    """The thesis' cube map (3.5.3)."""

    cube_size: float = Field(default=0.1, gt=0, description="cube side (m); thesis: 10 cm")
    obstacle_threshold: int = Field(
        default=10, ge=1, description="inliers that make a cube an obstacle"
    )
    mark_free: bool = Field(default=True, description="cubes crossed by rays are free")
    free_weight: float = Field(
        default=0.1,
        ge=0,
        description="inliers a cube loses per ray that crosses it (see cube_map.h); "
        "0: the thesis' pure counting",
    )
    max_range: float = Field(
        default=-1.0, description="points beyond this range are ignored (m); <= 0: none"
    )
    vanish_distance: float = Field(
        default=0.0, ge=0, description="D: drop after this travel unrefreshed (m); 0: off"
    )
    vanish_time: float = Field(
        default=0.0, ge=0, description="tau: drop after this time unrefreshed (s); 0: off"
    )

    def to_core(self) -> _core.CubeMapOptions:
        o = _core.CubeMapOptions()
        for name in CubeConfig.model_fields:  # the fields mirror CubeMapOptions one to one
            setattr(o, name, getattr(self, name))
        return o


class MappingConfig(ConfigModel):
    """All mapping settings; ``MappingConfig.from_yaml(path)`` / ``.to_yaml(path)``."""

    subsampling: SubsamplingConfig = Field(default_factory=SubsamplingConfig)
    rate: RateConfig = Field(default_factory=RateConfig)
    occupancy: OccupancyConfig = Field(default_factory=OccupancyConfig)
    cubes: CubeConfig = Field(default_factory=CubeConfig)
