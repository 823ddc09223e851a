"""(3.12) sampling steps and the clouds they give, on depth images built here."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.camera import PinholeCamera
from mavcore.mapping import DenseMap, SubsamplingConfig, depth_to_cloud, sampling_steps

CAMERA = PinholeCamera(525.0, 525.0, 319.5, 239.5, 640, 480)


def test_steps_at_z_min_z_max_and_between():
    c = SubsamplingConfig()  # Fig 3.6: Delta_R 5..10, Delta_C 10..20 over Z 0.5..4 m
    assert sampling_steps(0.5, c) == (5, 10)
    assert sampling_steps(4.0, c) == (10, 20)
    # Linear in between: at 3/7 of the range the steps are 5 + 5 * 3/7 and 10 + 10 * 3/7.
    z = 0.5 + 1.5
    assert sampling_steps(z, c) == (round(5 + 5 * 1.5 / 3.5), round(10 + 10 * 1.5 / 3.5))
    # Saturated outside the range.
    assert sampling_steps(0.2, c) == (5, 10)
    assert sampling_steps(7.0, c) == (10, 20)


def test_as_printed_law_is_near_sparse():
    printed = SubsamplingConfig(
        step_rows_near=10, step_rows_far=5, step_cols_near=20, step_cols_far=10
    )
    for z in np.linspace(0.5, 4.0, 8):
        # (3.12) as printed: Delta_min + (Delta_max - Delta_min) (Z_max - Z_C) / (Z_max - Z_min)
        expected_cols = 10 + 10 * (4.0 - z) / 3.5
        assert sampling_steps(z, printed)[1] == round(expected_cols + 1e-9)


def test_plane_cloud_is_exact_and_count_follows_steps():
    depth = np.full((480, 640), 2.0, np.float32)
    T = np.eye(4)
    T[:3, 3] = [1.0, 2.0, 3.0]
    cloud = depth_to_cloud(depth, CAMERA, T)
    dr, dc = sampling_steps(2.0)
    per_cell = len(range(dr // 2, 40, dr)) * len(range(dc // 2, 40, dc))
    assert len(cloud) == 12 * 16 * per_cell
    np.testing.assert_allclose(cloud.points[:, 2], 5.0, atol=1e-6)  # z_world = 3 + 2
    np.testing.assert_allclose(cloud.origin, [1.0, 2.0, 3.0])
    # Every sample back-projects to an integer pixel of the plane.
    u = (cloud.points[:, 0] - 1.0) / 2.0 * CAMERA.fx + CAMERA.cx
    np.testing.assert_allclose(u, np.round(u), atol=1e-3)


def test_full_density_keeps_every_valid_pixel():
    rng = np.random.default_rng(1)
    depth = rng.uniform(0.6, 3.5, (480, 640)).astype(np.float32)
    depth[rng.random(depth.shape) < 0.2] = 0.0
    depth[5, 5] = np.nan
    rgb = rng.integers(0, 255, (480, 640, 3), dtype=np.uint8)
    full = depth_to_cloud(depth, CAMERA, np.eye(4), rgb, SubsamplingConfig(enabled=False))
    valid = np.isfinite(depth) & (depth > 0)
    assert len(full) == int(valid.sum())  # the thesis' ~300k points of a 640x480 frame
    np.testing.assert_allclose(np.sort(full.points[:, 2]), np.sort(depth[valid]), rtol=1e-6)
    sub = depth_to_cloud(depth, CAMERA, np.eye(4), rgb)
    assert 20 * len(sub) < len(full)
    assert (
        sub.colors is not None
        and sub.colors.dtype == np.uint8
        and sub.colors.shape == (len(sub), 3)
    )


def test_near_cells_are_denser_than_far_cells():
    depth = np.full((480, 640), 3.8, np.float32)
    depth[:, :320] = 0.6
    cloud = depth_to_cloud(depth, CAMERA, np.eye(4))
    near = np.sum(cloud.points[:, 2] < 1.0)
    far = np.sum(cloud.points[:, 2] > 3.0)
    assert near > 3 * far


def test_colours_come_from_the_pixels():
    depth = np.full((480, 640), 1.0, np.float32)
    rgb = np.zeros((480, 640, 3), np.uint8)
    rgb[..., 0] = np.arange(640) % 256  # red encodes the column
    cloud = depth_to_cloud(depth, CAMERA, np.eye(4), rgb)
    u = np.rint(cloud.points[:, 0] / 1.0 * CAMERA.fx + CAMERA.cx).astype(int)
    np.testing.assert_array_equal(cloud.colors[:, 0], u % 256)


def test_dense_map_accumulates_and_reports_memory():
    dense = DenseMap()
    depth = np.full((480, 640), 2.0, np.float32)
    rgb = np.zeros((480, 640, 3), np.uint8)
    clouds = [depth_to_cloud(depth, CAMERA, np.eye(4), rgb) for _ in range(3)]
    for c in clouds:
        dense.add(c)
    assert len(dense) == 3 * len(clouds[0]) == len(dense.points) == len(dense.colors)
    assert dense.nbytes == len(dense) * 15  # 3 float32 + 3 uint8 a point


@pytest.mark.parametrize(
    "depth, rgb, message",
    [
        (np.zeros((10, 10), np.float32), None, "camera is 640x480"),
        (np.zeros((480, 640, 2), np.float32), None, "2-D"),
        (np.zeros((480, 640), np.float32), np.zeros((480, 640), np.uint8), "rgb must be uint8"),
    ],
)
def test_bad_images_are_rejected(depth, rgb, message):
    with pytest.raises(ValueError, match=message):
        depth_to_cloud(depth, CAMERA, np.eye(4), rgb)


def test_raw_sensor_depth_and_bad_poses_are_rejected():
    # uint16 millimetres would otherwise become points 2 km away.
    raw = np.full((480, 640), 2000, np.uint16)
    with pytest.raises(ValueError, match="float metres"):
        depth_to_cloud(raw, CAMERA, np.eye(4))
    depth = np.full((480, 640), 2.0, np.float32)
    scaled = np.diag([2.0, 1.0, 1.0, 1.0])
    mirrored = np.diag([1.0, 1.0, -1.0, 1.0])
    broken = np.full((4, 4), np.nan)
    for T in (scaled, mirrored, broken):
        with pytest.raises(ValueError, match="rigid"):
            depth_to_cloud(depth, CAMERA, T)
    assert len(depth_to_cloud(depth.astype(np.float64), CAMERA, np.eye(4))) > 0
    with pytest.raises(ValueError, match="finite"):
        sampling_steps(float("nan"))


def test_dense_map_refuses_mixed_colours():
    depth = np.full((480, 640), 2.0, np.float32)
    rgb = np.zeros((480, 640, 3), np.uint8)
    plain, coloured = (depth_to_cloud(depth, CAMERA, np.eye(4), c) for c in (None, rgb))
    dense = DenseMap()
    dense.add(plain)
    with pytest.raises(ValueError, match="coloured cloud added to a map without colours"):
        dense.add(coloured)
    dense = DenseMap()
    dense.add(coloured)
    with pytest.raises(ValueError, match="without colours added to a coloured map"):
        dense.add(plain)
    assert len(dense) == len(dense.colors)


def test_bad_config_is_rejected():
    with pytest.raises(ValueError):
        SubsamplingConfig(z_min=3.0, z_max=2.0)
    with pytest.raises(ValueError):
        SubsamplingConfig(step_cols_far=0)
