"""One source of truth for options: the bound C++ structs give every CoreConfig its
fields, defaults and descriptions; to_core fills them back; YAML dump, environment."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from mavcore import _core
from mavcore.config import CoreConfig, core_members
from mavcore.errors import DataFormatError
from mavcore.features import CornerOptions
from mavcore.mapping.config import CubeConfig, MappingConfig, OccupancyConfig, SubsamplingConfig
from mavcore.servo.tracker import TrackerOptions
from mavcore.slam.config import MapperConfig, SlamConfig, TrackerConfig
from typer.testing import CliRunner

SECTIONS = [
    (CornerOptions, _core.CornerOptions),
    (TrackerOptions, _core.CylinderTrackerOptions),
    (SubsamplingConfig, _core.SubsamplingOptions),
    (OccupancyConfig, _core.OccupancyOptions),
    (CubeConfig, _core.CubeMapOptions),
    (MapperConfig, _core.MapperOptions),
]


@pytest.mark.parametrize(("section", "core"), SECTIONS, ids=lambda c: c.__name__)
def test_every_bound_member_is_a_documented_field_with_the_cpp_default(section, core) -> None:
    members = core_members(core)
    fields = section.model_fields
    assert set(members) <= set(fields)
    config = section()
    for name, (default, doc) in members.items():
        assert doc and fields[name].description, name
        value = getattr(config, name)
        assert value == (default if not hasattr(default, "name") else default.name.lower()), name


def _members(o) -> dict:
    out = {}
    for name, attr in vars(type(o)).items():
        if isinstance(attr, property):
            value = getattr(o, name)
            nested = any(isinstance(a, property) for a in vars(type(value)).values())
            out[name] = _members(value) if nested else repr(value)
    return out


def test_default_configs_give_exactly_the_cpp_defaults() -> None:
    """Nested structs included: TrackerOptions gives its corner options its own defaults
    (cell 16, 3 a cell, border 6), not those of a bare CornerOptions."""
    assert _members(SlamConfig().to_core()) == _members(_core.SlamOptions())
    mapping = MappingConfig()
    assert _members(mapping.subsampling.to_core()) == _members(_core.SubsamplingOptions())
    assert _members(mapping.occupancy.to_core()) == _members(_core.OccupancyOptions())
    assert _members(mapping.cubes.to_core()) == _members(_core.CubeMapOptions())
    assert _members(CornerOptions().to_core()) == _members(_core.CornerOptions())
    assert TrackerConfig().corner_cell_size == _core.TrackerOptions().corners.cell_size


def test_slam_tracker_flattens_the_corner_options() -> None:
    corner_members = core_members(_core.CornerOptions)
    tracker_members = set(core_members(_core.TrackerOptions)) - {"corners"}
    fields = TrackerConfig.model_fields
    assert tracker_members <= set(fields)
    # every corner option is a tracker field (legacy YAML names kept)
    assert {"detector", "corner_threshold", "pyramid_levels", "corners_per_cell"} <= set(fields)
    assert len(fields) == len(tracker_members) + len(corner_members)


def test_to_core_sets_every_member() -> None:
    config = SlamConfig(mode="depth-first-frame")
    config.tracker.detector = "fast"
    config.tracker.corner_threshold = 31
    config.tracker.corner_border = 7
    config.tracker.min_inliers = 40
    config.mapper.synchronous = True
    config.mapper.max_depth = 5.5
    o = config.to_core()
    assert o.mode == _core.DepthMode.DEPTH_FIRST_FRAME
    assert o.tracker.corners.detector == _core.CornerDetector.FAST
    assert (o.tracker.corners.threshold, o.tracker.corners.border) == (31, 7)
    assert o.tracker.min_inliers == 40 and o.mapper.synchronous and o.mapper.max_depth == 5.5
    # untouched members keep the C++ defaults
    assert o.mapper.local_ba_keyframes == _core.MapperOptions().local_ba_keyframes
    off = SubsamplingConfig(enabled=False).to_core()
    assert (off.step_rows_near, off.step_cols_far, off.cell_rows) == (1, 1, 40)
    occupancy = OccupancyConfig(clamp_max=0.9).to_core()
    assert occupancy.clamp_max == 0.9 and occupancy.prob_hit == 0.7


def test_bounds_are_checked() -> None:
    with pytest.raises(ValueError, match="min_inliers"):
        TrackerConfig(min_inliers=2)
    with pytest.raises(ValueError, match="map_min_level"):
        SlamConfig(
            tracker=TrackerConfig(pyramid_levels=2), mapper=MapperConfig(map_min_level=2)
        ).to_core()
    with pytest.raises(ValueError):
        CornerOptions(detector="orb")


def test_config_dump_slam_documents_every_field_and_reads_back(tmp_path: Path) -> None:
    from mavcore.cli.main import app

    result = CliRunner().invoke(app, ["config", "dump", "slam"])
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    keys = [
        (i, line)
        for i, line in enumerate(lines)
        if line.strip() and not line.lstrip().startswith("#")
    ]
    for i, line in keys:
        assert lines[i - 1].lstrip().startswith("# "), f"no description above {line!r}"
    dumped = {line.split(":")[0].strip() for _, line in keys}
    assert dumped == _all_fields(SlamConfig)
    path = tmp_path / "slam.yaml"
    path.write_text(result.output)
    assert SlamConfig.from_yaml(path) == SlamConfig()
    assert yaml.safe_load(result.output)["tracker"]["min_inliers"] == 25
    bad = CliRunner().invoke(app, ["config", "dump", "nothing"])
    assert bad.exit_code == 2


def test_environment_overrides_defaults_and_the_file_overrides_both(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv("MAVCORE_SLAM__TRACKER__MIN_INLIERS", "31")
    monkeypatch.setenv("mavcore_slam__mode", "mono")
    monkeypatch.setenv("MAVCORE_MAP__OCCUPANCY__RESOLUTION", "0.05")
    config = SlamConfig.load()
    assert config.mode == "mono" and config.tracker.min_inliers == 31
    assert SlamConfig() == SlamConfig.from_yaml(_write(tmp_path / "empty.yaml", ""))
    path = _write(tmp_path / "slam.yaml", "tracker:\n  min_inliers: 40\n")
    config = SlamConfig.load(path)
    assert config.tracker.min_inliers == 40 and config.mode == "mono"
    assert MappingConfig.load().occupancy.resolution == 0.05
    monkeypatch.setenv("MAVCORE_SLAM__TRACKER__MIN_INLIERS", "2")
    with pytest.raises(DataFormatError, match="min_inliers"):
        SlamConfig.load()


def _all_fields(model: type) -> set[str]:
    names = set()
    for name, info in model.model_fields.items():
        names.add(name)
        if isinstance(info.annotation, type) and issubclass(info.annotation, CoreConfig):
            names |= _all_fields(info.annotation)
    return names


def test_an_undeclared_nested_struct_becomes_its_own_section() -> None:
    """What a new nested options struct in the bindings gets with no Python edit."""

    class Everything(CoreConfig):
        __core__ = _core.SlamOptions
        __core_exclude__ = ("mode",)

    config = Everything()
    assert isinstance(config.tracker, CoreConfig) and isinstance(config.tracker.corners, CoreConfig)
    assert config.tracker.corners.threshold == _core.CornerOptions().threshold
    config.tracker.corners.threshold = 33
    config.mapper.max_depth = 5.0
    o = config.to_core()
    assert o.tracker.corners.threshold == 33 and o.mapper.max_depth == 5.0
    assert type(config).model_fields["mapper"].description == "mapper options"


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path
