"""Generated sequences: exact geometry, exact IMU, TUM layout, determinism."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from mavcore.camera import PinholeCamera
from mavcore.errors import DataFormatError
from mavcore.geometry import invert_pose
from mavcore.io.tum import TumSequence
from mavcore.synth import (
    PRESETS,
    default_sequence,
    generate_sequence,
    load_scene,
    load_trajectory,
    read_recipe,
)
from scipy.spatial.transform import Rotation

from .conftest import SMALL_CAMERA


def _world_points(seq: TumSequence, i: int, T_world_cam: np.ndarray) -> np.ndarray:
    depth = seq.load_depth(i)
    pts = seq.camera.depth_to_points(depth)[depth > 0]
    return pts @ T_world_cam[:3, :3].T + T_world_cam[:3, 3]


def test_every_depth_pixel_lies_on_a_scene_surface(exact_mav: Path, exact_two: Path) -> None:
    for folder in (exact_mav, exact_two / "vehicle1", exact_two / "vehicle2"):
        seq = TumSequence(folder)
        scene = load_scene(folder)
        config, _ = read_recipe(folder)
        for i in (0, len(seq) // 2, len(seq) - 1):
            frame = seq.frames[i]
            # Pose from the ground-truth file, interpolated at the depth stamp.
            T = seq.groundtruth.interpolate(frame.t_depth)[0]
            depth = seq.load_depth(i)
            assert np.all(depth > 0), "noise off: the closed room gives a reading at every pixel"
            dist = scene.distance_to_surface(_world_points(seq, i, T))
            assert dist.max() < 1e-3, f"{folder.name} frame {i}: {dist.max() * 1000:.3f} mm"


def test_ground_truth_file_matches_the_analytic_trajectory(exact_mav: Path) -> None:
    seq = TumSequence(exact_mav)
    traj = load_trajectory(exact_mav)
    config, _ = read_recipe(exact_mav)
    gt = seq.groundtruth
    assert np.all(np.diff(gt.timestamps) < 1.0 / 100 + 1e-6)  # >= 100 Hz
    assert gt.timestamps[0] <= seq.frames[0].t_rgb and gt.timestamps[-1] >= seq.frames[-1].t_depth
    exact = traj.camera_poses(gt.timestamps - config.start_time)
    np.testing.assert_allclose(gt.poses[:, :3, 3], exact[:, :3, 3], atol=2e-6)
    np.testing.assert_allclose(gt.poses[:, :3, :3], exact[:, :3, :3], atol=2e-6)


def test_depth_is_associated_a_few_ms_after_rgb(exact_mav: Path) -> None:
    seq = TumSequence(exact_mav)
    dt = np.array([f.t_depth - f.t_rgb for f in seq.frames])
    assert len(seq) == 150 and seq.unpaired_rgb == 0
    assert np.all((dt > 0.004) & (dt < 0.012))
    assert seq.camera.width == SMALL_CAMERA.width and seq.camera.fx == SMALL_CAMERA.fx


def test_depth_png_is_16_bit_with_factor_5000(exact_mav: Path) -> None:
    seq = TumSequence(exact_mav)
    raw = cv2.imread(str(seq.frames[0].depth_path), cv2.IMREAD_UNCHANGED)
    assert raw.dtype == np.uint16 and raw.ndim == 2
    # The first frame looks straight down from the resting altitude: floor rugs 2 mm thick.
    traj = load_trajectory(exact_mav)
    config, _ = read_recipe(exact_mav)
    T = traj.camera_poses([seq.frames[0].t_depth - config.start_time])[0]
    height = T[2, 3] - 0.002
    centre = raw[SMALL_CAMERA.height // 2, SMALL_CAMERA.width // 2] / 5000.0
    assert abs(centre - height / abs(T[2, 2])) < 2e-3


def _integrate(t: np.ndarray, gyro: np.ndarray, acc: np.ndarray, R0, p0, v0, g: float):
    """RK4 on (R, p, v) with inputs linearly interpolated between the 200 Hz samples."""

    def deriv(R, v, w, f):
        return w, v, R @ f + np.array([0.0, 0.0, -g])

    R, p, v = R0.copy(), p0.copy(), v0.copy()
    positions, rotations = [p.copy()], [R.copy()]
    for k in range(len(t) - 1):
        h = t[k + 1] - t[k]
        wm, fm = 0.5 * (gyro[k] + gyro[k + 1]), 0.5 * (acc[k] + acc[k + 1])
        Rk, vk, pk = R, v, p
        k1 = deriv(Rk, vk, gyro[k], acc[k])
        R2 = Rk @ Rotation.from_rotvec(0.5 * h * k1[0]).as_matrix()
        k2 = deriv(R2, vk + 0.5 * h * k1[2], wm, fm)
        R3 = Rk @ Rotation.from_rotvec(0.5 * h * k2[0]).as_matrix()
        k3 = deriv(R3, vk + 0.5 * h * k2[2], wm, fm)
        R4 = Rk @ Rotation.from_rotvec(h * k3[0]).as_matrix()
        k4 = deriv(R4, vk + h * k3[2], gyro[k + 1], acc[k + 1])
        w_avg = (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]) / 6.0
        p = pk + h * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]) / 6.0
        v = vk + h * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2]) / 6.0
        R = Rk @ Rotation.from_rotvec(h * w_avg).as_matrix()
        positions.append(p.copy())
        rotations.append(R.copy())
    return np.array(positions), np.array(rotations)


def test_imu_integrates_back_to_the_ground_truth(exact_mav: Path) -> None:
    """Dead-reckoning the noise-free imu.txt over 4 s of flight from the true initial
    state reproduces the ground truth (the readings are the trajectory's derivatives)."""
    seq = TumSequence(exact_mav)
    traj = load_trajectory(exact_mav)
    config, _ = read_recipe(exact_mav)
    imu_yaml = yaml.safe_load((exact_mav / "imu.yaml").read_text())
    T_imu_cam = np.array(imu_yaml["T_imu_cam"])
    stamps = seq.imu[:, 0]
    # 1 s to 5 s: take-off with loops starting, altitude rising.
    sel = (stamps - config.start_time >= 1.0) & (stamps - config.start_time <= 5.0)
    t = stamps[sel] - config.start_time
    gyro, acc = seq.imu[sel, 1:4], seq.imu[sel, 4:7]
    body = seq.groundtruth.poses[sel] @ invert_pose(T_imu_cam)  # T_world_imu from GT file
    v0 = traj.positions([t[0]], 1)[0]
    positions, rotations = _integrate(
        t, gyro, acc, body[0, :3, :3], body[0, :3, 3], v0, imu_yaml["gravity"]
    )
    moved = np.linalg.norm(body[-1, :3, 3] - body[0, :3, 3])
    assert moved > 0.4  # a real motion, not a hover
    pos_err = np.linalg.norm(positions - body[:, :3, 3], axis=1).max()
    rel = np.einsum("nji,njk->nik", rotations, body[:, :3, :3])
    rot_err = np.rad2deg(Rotation.from_matrix(rel).magnitude().max())
    assert pos_err < 1e-4, f"position drift {pos_err * 1000:.3f} mm"
    assert rot_err < 1e-3, f"attitude drift {rot_err:.5f} deg"


def test_imu_noise_matches_its_densities(tmp_path: Path) -> None:
    out = generate_sequence(
        "xyz",
        tmp_path / "noisy",
        seed=5,
        n_frames=1,
        camera=SMALL_CAMERA,
        tail_s=20.0,
        kinect_noise=False,
    )
    exact = generate_sequence(
        "xyz", tmp_path / "exact", seed=5, n_frames=1, camera=SMALL_CAMERA, tail_s=20.0, noise=False
    )
    noisy = np.loadtxt(out / "imu.txt")
    clean = np.loadtxt(exact / "imu.txt")
    bias = np.loadtxt(out / "imu_bias.txt")
    imu = yaml.safe_load((out / "imu.yaml").read_text())
    white = noisy[:, 1:] - clean[:, 1:] - bias[:, 1:]
    rate = imu["rate_hz"]
    sigma_g = imu["gyroscope_noise_density"] * np.sqrt(rate)
    sigma_a = imu["accelerometer_noise_density"] * np.sqrt(rate)
    np.testing.assert_allclose(white[:, :3].std(axis=0), sigma_g, rtol=0.05)
    np.testing.assert_allclose(white[:, 3:].std(axis=0), sigma_a, rtol=0.05)
    # Random walk: increments of the bias over 1 s have std walk * sqrt(1 s).
    per_second = bias[:: int(rate), 4:]
    steps = np.diff(per_second, axis=0)
    assert steps.size >= 50
    assert 0.6 < steps.std() / imu["accelerometer_random_walk"] < 1.4


def test_same_seed_same_bytes_other_seed_other_noise(tmp_path: Path) -> None:
    kwargs = dict(n_frames=2, camera=SMALL_CAMERA)
    a = generate_sequence("floor", tmp_path / "a", seed=7, **kwargs)
    b = generate_sequence("floor", tmp_path / "b", seed=7, **kwargs)
    c = generate_sequence("floor", tmp_path / "c", seed=8, **kwargs)
    for name in ("rgb.txt", "depth.txt", "imu.txt", "groundtruth.txt"):
        assert (a / name).read_bytes() == (b / name).read_bytes()
    for sub in ("rgb", "depth"):
        files_a = sorted((a / sub).iterdir())
        files_b = sorted((b / sub).iterdir())
        assert [f.name for f in files_a] == [f.name for f in files_b]
        assert all(x.read_bytes() == y.read_bytes() for x, y in zip(files_a, files_b))
    assert (a / "imu.txt").read_bytes() != (c / "imu.txt").read_bytes()
    depth_a = cv2.imread(str(sorted((a / "depth").iterdir())[0]), cv2.IMREAD_UNCHANGED)
    depth_c = cv2.imread(str(sorted((c / "depth").iterdir())[0]), cv2.IMREAD_UNCHANGED)
    assert np.any(depth_a != depth_c)


def test_two_vehicles_share_one_scene(exact_two: Path) -> None:
    assert (exact_two / "synth.yaml").is_file()
    with pytest.raises(DataFormatError, match="multi-vehicle"):
        load_trajectory(exact_two)
    one, two = load_trajectory(exact_two / "vehicle1"), load_trajectory(exact_two / "vehicle2")
    t = np.linspace(0.0, 40.0, 4001)
    gap = np.linalg.norm(one.positions(t) - two.positions(t), axis=1)
    assert gap.min() > 0.5, "the two vehicles keep apart"
    assert load_scene(exact_two).name == load_scene(exact_two / "vehicle1").name


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_presets_stay_in_the_room_clear_of_obstacles(name: str) -> None:
    preset = PRESETS[name]
    scene = preset.make_scene()
    (lo, hi) = scene.bounds
    seeds = range(5) if name == "kidnap" else [0]  # kidnap: every seed another target
    for traj in [traj for seed in seeds for traj in preset.make_trajectories(seed)]:
        t = np.linspace(0.0, preset.default_frames / 30.0 + 0.5, 2000)
        cams = traj.camera_poses(t)[:, :3, 3]
        assert np.all((cams > lo + 0.3) & (cams < hi - 0.3))
        assert scene.distance_to_surface(cams).min() > 0.35
        # Quadrotors keep thesis 3.4's flight limits (0.6 m/s, 0.8 m/s^2), hand-held
        # presets a hand's (1 m/s, 3 m/s^2; kidnap's carry under cover more).
        assert np.linalg.norm(traj.positions(t, 1), axis=1).max() <= preset.max_speed_m_s
        assert np.linalg.norm(traj.positions(t, 2), axis=1).max() <= preset.max_acceleration_m_s2


def test_bad_folders_are_reported(tmp_path: Path) -> None:
    with pytest.raises(DataFormatError, match="synth.yaml"):
        load_scene(tmp_path)
    (tmp_path / "synth.yaml").write_text("recipe: {preset: xyz, seed: -1}\n")
    with pytest.raises(DataFormatError, match="invalid recipe"):
        load_scene(tmp_path)


def test_default_sequence_renders_once_into_the_cache(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("MAVCORE_CACHE", str(tmp_path / "cache"))
    recipe = tmp_path / "recipe.yaml"
    recipe.write_text(
        "preset: mav\nseed: 4\nn_frames: 2\ncamera: {fx: 131.25, fy: 131.25, cx: 79.5, "
        "cy: 59.5, width: 160, height: 120}\n"
    )
    first = default_sequence(progress=False, recipe=recipe)
    assert first.parent == tmp_path / "cache" / "synth"
    stamp = (first / "rgb.txt").stat().st_mtime_ns
    assert default_sequence(progress=False, recipe=recipe) == first
    assert (first / "rgb.txt").stat().st_mtime_ns == stamp  # reused, not re-rendered
    assert len(TumSequence(first)) == 2
    recipe.write_text(recipe.read_text().replace("seed: 4", "seed: 5"))
    assert default_sequence(progress=False, recipe=recipe) != first


def test_the_shipped_default_recipe_is_valid() -> None:
    from mavcore.synth.sequence import SynthConfig, default_recipe_path

    config = SynthConfig.from_yaml(default_recipe_path())
    assert config.frame_count() == 300 and config.kinect_noise


def test_distorted_camera_renders_exact_rays(tmp_path: Path) -> None:
    """freiburg1's radial-tangential lens: undistorting each valid depth pixel with OpenCV
    and back-projecting lands on a surface; reprojecting lands on the pixel."""
    camera = PinholeCamera.preset("freiburg1").scaled(0.25)
    out = generate_sequence("xyz", tmp_path / "fr1", n_frames=1, noise=False, camera=camera)
    seq = TumSequence(out)
    assert seq.camera.distortion == camera.distortion
    depth = seq.load_depth(0)
    v, u = np.nonzero(depth > 0)
    assert len(u) == depth.size
    pixels = np.stack([u, v], axis=1).astype(np.float64).reshape(-1, 1, 2)
    dist = np.asarray(camera.distortion)
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    if hasattr(cv2, "undistortPointsIter"):
        xy = cv2.undistortPointsIter(pixels, camera.K, dist, None, None, criteria)
    else:
        xy = cv2.undistortPoints(pixels, camera.K, dist, criteria=criteria)
    xy = xy.reshape(-1, 2)
    z = depth[v, u].astype(np.float64)
    pts_cam = np.column_stack([xy * z[:, None], z])
    T = seq.groundtruth.interpolate(seq.frames[0].t_depth)[0]
    world = pts_cam @ T[:3, :3].T + T[:3, 3]
    assert load_scene(out).distance_to_surface(world).max() < 1e-3
    reproj, _ = cv2.projectPoints(pts_cam, np.zeros(3), np.zeros(3), camera.K, dist)
    assert np.abs(reproj.reshape(-1, 2) - pixels.reshape(-1, 2)).max() < 0.01
    # The lens bends straight edges: the image differs from a pinhole rendering.
    pinhole = PinholeCamera(camera.fx, camera.fy, camera.cx, camera.cy, camera.width, camera.height)
    flat = generate_sequence("xyz", tmp_path / "pin", n_frames=1, noise=False, camera=pinhole)
    assert np.abs(TumSequence(flat).load_depth(0) - depth).max() > 0.05


def test_recipes_that_would_break_the_timestamps_are_refused() -> None:
    from mavcore.synth import SynthConfig
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="quarter of the frame period"):
        SynthConfig(fps=500.0, timestamp_jitter_s=0.001)
    with pytest.raises(ValidationError, match="precede"):
        SynthConfig(first_frame_s=0.0, depth_offset_s=-0.01)
    with pytest.raises(ValidationError, match="extra"):
        SynthConfig(presett="xyz")
