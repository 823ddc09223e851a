"""OctoMap occupancy on a rendered box scene, queries and .bt/.ot files."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.errors import DataFormatError
from mavcore.mapping import (
    Occupancy,
    OccupancyConfig,
    OccupancyMap,
    PointCloud,
    SubsamplingConfig,
    depth_to_cloud,
)

from .conftest import BOX_CENTRE, SMALL_CAMERA, cell_keys, shell_cells
from .conftest import HALF_SUBSAMPLING as HALF


def build(views, config: SubsamplingConfig) -> tuple[OccupancyMap, set]:
    occ = OccupancyMap(OccupancyConfig(resolution=0.1))
    hit = set()
    for depth, T in views:
        cloud = depth_to_cloud(depth, SMALL_CAMERA, T, config=config)
        occ.insert(cloud)
        hit |= cell_keys(cloud.points)
    return occ, hit


def test_box_occupancy_matches_the_true_cubes(box_views):
    _, views = box_views
    truth = shell_cells()
    full_map, seen = build(views, SubsamplingConfig(enabled=False))
    assert seen <= truth  # noise-free points lie on the surface
    for occ in (full_map, build(views, HALF)[0]):
        occupied = cell_keys(occ.cells(Occupancy.OCCUPIED))
        assert occupied <= truth, f"{len(occupied - truth)} occupied cells off the box surface"
        # Seen surface cells are occupied; a few may be cleared by rays grazing them.
        assert len(occupied & seen) >= 0.95 * len(seen)


def test_free_in_front_unknown_inside(box_views):
    _, views = box_views
    occ, _ = build(views, HALF)
    eye = views[0][1][:3, 3]
    codes = occ.state_at([BOX_CENTRE, (eye + BOX_CENTRE) / 2, [5.0, 5.0, 5.0]])
    assert list(codes) == [Occupancy.UNKNOWN, Occupancy.FREE, Occupancy.UNKNOWN]
    codes, centres = occ.along(eye, BOX_CENTRE)
    assert codes[0] == Occupancy.FREE and codes[-1] == Occupancy.UNKNOWN
    first_hit = np.flatnonzero(codes == Occupancy.OCCUPIED)[0]
    assert np.all(codes[:first_hit] == Occupancy.FREE)
    assert np.max(np.abs(centres[first_hit] - BOX_CENTRE)) == pytest.approx(0.3, abs=1e-6)


@pytest.mark.parametrize("suffix", [".bt", ".ot"])
def test_files_read_back_equal(box_views, tmp_path, suffix):
    _, views = box_views
    occ, _ = build(views, HALF)
    back = OccupancyMap.load(occ.save(tmp_path / f"map{suffix}"))
    assert back.resolution == pytest.approx(0.1)
    for state in (Occupancy.OCCUPIED, Occupancy.FREE):
        assert cell_keys(back.cells(state)) == cell_keys(occ.cells(state))


def test_non_finite_points_are_refused():
    occ = OccupancyMap()
    points = np.array([[0.0, 0.0, 1.0], [np.nan, 0.0, 1.0]], np.float32)
    with pytest.raises(ValueError, match="point 1 .* not finite"):
        occ.insert(PointCloud(points, None, np.zeros(3)))
    with pytest.raises(ValueError, match="origin .* not finite"):
        occ.insert(PointCloud(points[:1], None, np.array([np.inf, 0.0, 0.0])))
    assert occ.num_leaves == 0


def test_bad_files(tmp_path):
    with pytest.raises(DataFormatError, match="not found"):
        OccupancyMap.load(tmp_path / "none.bt")
    junk = tmp_path / "junk.bt"
    junk.write_text("not an octree\n")
    with pytest.raises(DataFormatError, match="junk.bt"):
        OccupancyMap.load(junk)
    with pytest.raises(ValueError, match=".bt or .ot"):
        OccupancyMap().save(tmp_path / "map.txt")
