"""Pieces of the case studies: wall fitting from the cube map (3.6.3), the wide-area
world (3.6.4), the body collision test, the thesis' orientation reading."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.mapping import CubeConfig, CubeMap, PointCloud
from mavcore.supervisor.scenarios import (
    WIDE_START,
    WIDE_TARGET,
    body_collisions,
    box_distance,
    box_surface_cubes,
    estimate_wall,
    thesis_yaw,
    wide_area_obstacles,
)


class _Ctx:
    def __init__(self, cubes):
        self.notes = {"cube_map": cubes}


def test_wall_plane_extent_and_the_obstacle_on_it_from_the_cube_map():
    cubes = CubeMap(CubeConfig(cube_size=0.1, obstacle_threshold=3, mark_free=False))
    ys, zs = np.meshgrid(0.85 + 0.1 * np.arange(24), 0.55 + 0.1 * np.arange(15))
    wall = np.column_stack([np.full(ys.size, 3.55), ys.ravel(), zs.ravel()])
    bump = np.array([[3.25, 2.35, 1.05], [3.15, 2.35, 1.05], [3.25, 2.25, 1.15]])
    pts = np.repeat(np.vstack([wall, bump]), 5, axis=0).astype(np.float32)
    cubes.insert(PointCloud(pts, None, np.array([1.0, 2.0, 1.0])), 0.0)
    ctx = _Ctx(cubes)
    surface = estimate_wall(ctx)
    assert np.allclose(surface.normal, (-1, 0, 0), atol=1e-6)  # facing the vehicle
    assert surface.centre[0] == pytest.approx(3.55, abs=1e-5)
    assert surface.size == pytest.approx((2.3, 1.4), abs=1e-5)  # cube centres' extent
    assert ctx.notes["wall_estimate"]["obstacle_cubes"] == 3


def test_wide_area_world_respects_its_constraints():
    for n in (4, 9):
        boxes = wide_area_obstacles(n, seed=3)
        assert boxes.shape == (n, 6)
        half = (boxes[:, 3:5] - boxes[:, :2]) / 2
        assert np.all((half >= 4) & (half <= 8)) and np.all(boxes[:, 2] == 0)
        d = box_distance(boxes)(np.array([WIDE_START, WIDE_TARGET]))
        assert np.all(d >= 10 - 1e-9)
    shell = box_surface_cubes(np.array([[0, 0, 0, 3, 3, 3.0]]))
    assert len(shell) == 27 - 1  # a 3x3x3 block without its centre


def test_body_collisions_use_the_vehicle_box():
    wall = np.array([[1.0, -5, -5, 2.0, 5, 5]])
    dist = box_distance(wall)
    track = np.zeros((3, 8))
    track[:, 1] = [0.5, 0.78, 0.8]  # centre 0.5, 0.22, 0.2 m in front of the wall
    track[2, 7] = np.pi / 4  # turned: the footprint's corner reaches 0.354 m
    hit = body_collisions(dist, track, stride=1)
    assert hit.tolist() == [False, True, True]


def test_thesis_orientations_are_compass_headings():
    assert thesis_yaw(0.0) == pytest.approx(np.pi / 2)  # along +y
    assert thesis_yaw(90.0) == pytest.approx(0.0)  # along +x
