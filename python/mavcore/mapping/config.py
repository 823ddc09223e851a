"""Configuration of the mapping capability (one YAML file, sections per stage). The
sections of the C++ stages mirror their bound options (``_core.SubsamplingOptions``,
``_core.OccupancyOptions``, ``_core.CubeMapOptions``): defaults and descriptions are
read from the bindings (see :mod:`mavcore.config`)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from mavcore import _core
from mavcore.config import ConfigModel, CoreConfig, core_field


class SubsamplingConfig(CoreConfig):
    """Multi-resolution disparity/depth subsampling (3.12).

    The step at a cell of mean depth Z_C is interpolated linearly between the ``*_near``
    step (at Z_min) and the ``*_far`` step (at Z_max). The defaults make near cells dense
    and far ones sparse, as the Fig 3.5 caption and issue 4 describe; swapping near and
    far gives (3.12) exactly as printed (Delta_max at Z_min).
    """

    __core__ = _core.SubsamplingOptions

    enabled: bool = Field(True, description="false: every valid pixel (no subsampling)")
    cell_rows: int = core_field(gt=0)
    cell_cols: int = core_field(gt=0)
    step_rows_near: int = core_field(ge=1)
    step_rows_far: int = core_field(ge=1)
    step_cols_near: int = core_field(ge=1)
    step_cols_far: int = core_field(ge=1)
    z_min: float = core_field(gt=0)
    z_max: float = core_field(gt=0)

    @model_validator(mode="after")
    def _check_range(self) -> SubsamplingConfig:
        if self.z_max <= self.z_min:
            raise ValueError(f"z_max ({self.z_max}) must exceed z_min ({self.z_min})")
        return self

    def to_core(self) -> _core.SubsamplingOptions:
        o = super().to_core()
        if not self.enabled:  # every valid pixel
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


class OccupancyConfig(CoreConfig):
    """OctoMap occupancy (ray casting from the sensor origin)."""

    __core__ = _core.OccupancyOptions

    resolution: float = core_field(gt=0)
    prob_hit: float = core_field(gt=0.5, lt=1)
    prob_miss: float = core_field(gt=0, lt=0.5)
    clamp_min: float = core_field(gt=0, lt=1)
    clamp_max: float = core_field(gt=0, lt=1)
    occupied_threshold: float = core_field(gt=0, lt=1)
    source: Literal["subsampled", "full"] = Field(
        default="subsampled",
        description="cloud inserted: the (3.12) subsampled one, or every valid pixel (best "
        "with discretize: true; benchmarks/mapping_bench.py compares them)",
    )

    def to_core(self) -> _core.OccupancyOptions:
        return super().to_core()


class CubeConfig(CoreConfig):
    """The thesis' cube map (3.5.3)."""

    __core__ = _core.CubeMapOptions

    cube_size: float = core_field(gt=0)
    obstacle_threshold: int = core_field(ge=1)
    mark_free: bool = core_field()
    free_weight: float = core_field(ge=0)
    max_range: float = core_field()
    vanish_distance: float = core_field(ge=0)
    vanish_time: float = core_field(ge=0)

    def to_core(self) -> _core.CubeMapOptions:
        return super().to_core()


class MappingConfig(ConfigModel):
    """All mapping settings; ``MappingConfig.from_yaml(path)`` / ``.to_yaml(path)``."""

    env_area = "MAP"

    subsampling: SubsamplingConfig = Field(default_factory=SubsamplingConfig)
    rate: RateConfig = Field(default_factory=RateConfig)
    occupancy: OccupancyConfig = Field(default_factory=OccupancyConfig)
    cubes: CubeConfig = Field(default_factory=CubeConfig)
