"""RGB-D keyframe SLAM on generated sequences: accuracy per mode, LOST, persistence,
configuration and input errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mavcore.errors import DataFormatError
from mavcore.eval import ate
from mavcore.io.sequence import open_sequence
from mavcore.slam import Slam, SlamConfig, estimate_scale
from mavcore.slam.run import run_slam


def _run(seq_dir: Path, mode: str, synchronous: bool = False):
    seq = open_sequence(seq_dir)
    config = SlamConfig(mode=mode)
    config.mapper.synchronous = synchronous
    return seq, run_slam(seq, config, progress=False)


@pytest.mark.parametrize("mode", ["rgbd", "depth-every-frame"])
def test_noise_free_sequence_is_tracked_within_5_mm(xyz_clean: Path, mode: str) -> None:
    seq, run = _run(xyz_clean, mode)
    assert run.count("ok") == len(seq)
    result = ate(seq.groundtruth, run.trajectory, align="se3")
    assert result.rmse < 0.005, f"{mode}: ATE {result.rmse:.4f} m"
    # Every published pose carries a symmetric positive-definite covariance.
    cov = run.estimates[-1].covariance
    assert cov.shape == (6, 6)
    np.testing.assert_allclose(cov, cov.T, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(cov) > 0)


def test_depth_first_frame_is_metric_but_drifts_more(xyz_clean: Path) -> None:
    seq, run = _run(xyz_clean, "depth-first-frame")
    assert run.count("ok") == len(seq)
    result = ate(seq.groundtruth, run.trajectory, align="se3")
    assert result.rmse < 0.015


def test_mono_matches_after_sim3_alignment(xyz_clean: Path) -> None:
    seq, run = _run(xyz_clean, "mono")
    assert run.count("ok") > len(seq) // 2  # the first frames build the two-view start
    result = ate(seq.groundtruth, run.trajectory, align="sim3")
    assert result.rmse < 0.01
    assert result.scale != pytest.approx(1.0, abs=1e-3)  # arbitrary monocular scale


def test_noisy_sequence_stays_within_a_centimetre(xyz_noisy: Path) -> None:
    seq, run = _run(xyz_noisy, "rgbd")
    assert run.count("lost") == 0
    assert ate(seq.groundtruth, run.trajectory, align="se3").rmse < 0.01
    # Algorithm 1 on a metric map: visual and depth distances agree.
    scales = np.array([e.scale for e in run.estimates[1:] if e.scale > 0])
    assert len(scales) > len(seq) // 2
    assert np.median(scales) == pytest.approx(1.0, abs=0.01)


def test_revisiting_the_same_views_adds_no_keyframes(xyz_noisy: Path) -> None:
    # The soak's case in small: the sequence played back and forth. A keyframe comes
    # only for a view no keyframe has (or when the coverage falls), so the map stops
    # growing after the first pass (measured 6, 6, 6 keyframes); the absolute
    # weak-tracking rule (inliers < 0.5 x searched) gave 23, then 68 after 3 passes.
    seq = open_sequence(xyz_noisy)
    config = SlamConfig(mode="rgbd")
    config.mapper.synchronous = True
    slam = Slam(seq.camera, config)
    frames = [seq.load(i) for i in range(len(seq))]
    one_pass = frames + frames[-2:0:-1]  # forward and back
    period = frames[1][0] - frames[0][0]
    counts = []
    for p in range(3):
        for k, (_, rgb, depth) in enumerate(one_pass):
            assert slam.track(rgb, depth, (p * len(one_pass) + k) * period).ok
        counts.append(len(slam.keyframes()))
    assert counts[0] >= 2
    assert counts[2] == counts[0], counts


def test_black_frames_are_lost_not_guessed(xyz_clean: Path) -> None:
    seq = open_sequence(xyz_clean)
    slam = Slam(seq.camera, SlamConfig())
    for i in range(5):
        t, rgb, depth = seq.load(i)
        assert slam.track(rgb, depth, t).ok
    black = np.zeros_like(rgb)
    for k in range(3):
        est = slam.track(black, np.zeros_like(depth), t + 1.0 + k)
        assert est.state == "lost"
        assert est.inliers == 0
        assert est.covariance[0, 0] > 1.0


def test_each_pose_is_given_relative_to_the_keyframe_it_was_tracked_against(
    xyz_noisy: Path,
) -> None:
    # Synchronous mapper: the map changes only inside a keyframe frame's track(), so a
    # frame that adds none returns a pose equal to its reference keyframe's current pose
    # composed with T_keyframe_cam, exactly.
    seq = open_sequence(xyz_noisy)
    config = SlamConfig()
    config.mapper.synchronous = True
    config.mapper.keyframe_distance_ratio = 0.02  # several keyframes, local BAs moving them
    run = run_slam(seq, config, progress=False)
    slam = Slam(seq.camera, config)
    checked = 0
    for i in range(len(seq)):
        t, rgb, depth = seq.load(i)
        est = slam.track(rgb, depth, t)
        assert est.ok == (est.reference_keyframe >= 0 and est.T_keyframe_cam is not None)
        if est.ok and not est.keyframe_added:
            kf = {k.id: k.T_world_cam for k in slam.keyframes()}[est.reference_keyframe]
            np.testing.assert_allclose(kf @ est.T_keyframe_cam, est.T_world_cam, atol=1e-9)
            checked += 1
    assert checked > len(seq) // 2
    # The refined trajectory composes the same relative poses with the final keyframes.
    refined = run.refined_trajectory()
    final = {k.id: k.T_world_cam for k in run.slam.keyframes()}
    ok = [e for e in run.estimates if e.ok]
    assert run.unrefined_frames() == 0 and len(refined) == len(ok)
    for e, T in zip(ok, refined.poses):
        assert e.T_keyframe_cam is not None
        np.testing.assert_allclose(T, final[e.reference_keyframe] @ e.T_keyframe_cam, atol=1e-12)


def test_save_load_continue_gives_the_same_poses(xyz_clean: Path, tmp_path: Path) -> None:
    seq = open_sequence(xyz_clean)
    config = SlamConfig()
    config.mapper.synchronous = True  # deterministic mapping for an exact comparison
    config.mapper.keyframe_distance_ratio = 0.02  # several keyframes in the saved map
    slam = Slam(seq.camera, config)
    frames = [seq.load(i) for i in range(40)]
    for t, rgb, depth in frames[:25]:
        slam.track(rgb, depth, t)
    path = slam.save(tmp_path / "map.mavmap")
    assert not (tmp_path / "map.mavmap.tmp").exists()
    continued = [slam.track(rgb, depth, t) for t, rgb, depth in frames[25:]]
    loaded = Slam.load(path)
    assert loaded.config == config
    assert len(loaded.keyframes()) >= 2 and len(loaded.points()) > 100
    replayed = [loaded.track(rgb, depth, t) for t, rgb, depth in frames[25:]]
    for a, b in zip(continued, replayed):
        assert b.ok
        np.testing.assert_allclose(a.T_world_cam, b.T_world_cam, atol=1e-9)


def test_broken_map_files_raise_data_format_errors(xyz_clean: Path, tmp_path: Path) -> None:
    seq = open_sequence(xyz_clean)
    slam = Slam(seq.camera, SlamConfig())
    t, rgb, depth = seq.load(0)
    slam.track(rgb, depth, t)
    good = slam.save(tmp_path / "good.mavmap").read_bytes()
    cases = {
        "truncated": good[: len(good) // 2],
        "checksum": good[:100] + bytes([good[100] ^ 0xFF]) + good[101:],
        "version 7": good[:8] + bytes([7]) + good[9:],
        "not a mavcore map": b"PNG and such",
    }
    for needle, data in cases.items():
        bad = tmp_path / f"{needle.replace(' ', '_')}.mavmap"
        bad.write_bytes(data)
        with pytest.raises(DataFormatError, match=needle) as info:
            Slam.load(bad)
        assert str(bad) in str(info.value)
    with pytest.raises(DataFormatError, match="cannot open"):
        Slam.load(tmp_path / "missing.mavmap")


def test_config_yaml_round_trip_and_errors(tmp_path: Path) -> None:
    config = SlamConfig(mode="depth-first-frame")
    config.tracker.detector = "fast"
    config.mapper.map_min_level = 1
    path = tmp_path / "slam.yaml"
    config.to_yaml(path)
    assert SlamConfig.from_yaml(path) == config
    core = config.to_core()
    assert core.mapper.map_min_level == 1
    assert str(core.tracker.corners.detector).endswith("FAST")
    path.write_text("mode: stereo\n")
    with pytest.raises(DataFormatError, match="mode"):
        SlamConfig.from_yaml(path)
    path.write_text("tracker:\n  radius: 3\n")
    with pytest.raises(DataFormatError, match="radius"):
        SlamConfig.from_yaml(path)
    bad = SlamConfig()
    bad.mapper.map_min_level = 4
    with pytest.raises(ValueError, match="map_min_level"):
        bad.to_core()


def test_bad_inputs_are_clear_errors(xyz_clean: Path) -> None:
    seq = open_sequence(xyz_clean)
    slam = Slam(seq.camera, SlamConfig())
    t, rgb, depth = seq.load(0)
    with pytest.raises(ValueError, match="uint8"):
        slam.track(rgb.astype(np.float32), depth, t)
    with pytest.raises(ValueError, match="camera is"):
        slam.track(rgb[:100], depth[:100], t)
    with pytest.raises(ValueError, match="float32"):
        slam.track(rgb, depth.astype(np.float64), t)
    with pytest.raises(ValueError, match="depth image"):
        slam.track(rgb, None, t)  # rgbd needs depth on the first frame
    slam.track(rgb, depth, t)
    with pytest.raises(ValueError, match="timestamps must increase"):
        slam.track(rgb, depth, t - 1.0)
    with pytest.raises(DataFormatError, match="neither a TUM"):
        open_sequence(xyz_clean / "rgb")


def test_estimate_scale_rejects_outliers() -> None:
    rng = np.random.default_rng(0)
    depth = rng.uniform(0.5, 4.0, 300)
    visual = 2.5 * depth * (1 + rng.normal(0, 0.01, 300))
    visual[:20] *= 3.0
    scale, sigma, kept = estimate_scale(visual, depth)
    assert scale == pytest.approx(2.5, rel=0.005)
    assert not kept[:20].any()
    assert sigma < 0.05
    with pytest.raises(ValueError):
        estimate_scale([1.0, 2.0], [1.0])


def test_coarse_level_map_with_fast_corners(xyz_clean: Path) -> None:
    """Thesis 3.1.2 options: map points only on the 3 coarsest levels, FAST corners."""
    seq = open_sequence(xyz_clean)
    config = SlamConfig(mode="rgbd")
    config.mapper.map_min_level = 1
    config.tracker.detector = "fast"
    run = run_slam(seq, config, progress=False)
    assert run.count("ok") == len(seq)
    assert ate(seq.groundtruth, run.trajectory, align="se3").rmse < 0.005


def test_second_tracker_registered_into_the_map(xyz_clean: Path) -> None:
    """A second camera joins the first one's map (by relocalization, or at a known
    pose) and tracks in it."""
    seq = open_sequence(xyz_clean)
    slam = Slam(seq.camera, SlamConfig())
    frames = [seq.load(i) for i in range(30)]
    t0, rgb0, depth0 = frames[0]
    assert slam.track(rgb0, depth0, t0).ok
    other = slam.add_tracker()
    assert other == 1
    with pytest.raises(ValueError):
        slam.set_tracker_pose(other, np.zeros((4, 4)))
    # Unregistered, the new tracker places itself by relocalization: the same view
    # as keyframe 0, found from its small image.
    joined = slam.track(rgb0, depth0, t0, tracker=other)
    assert joined.ok and joined.recovered_by == "small_image" and joined.recovered_keyframe == 0
    np.testing.assert_allclose(joined.T_world_cam, np.eye(4), atol=2e-3)
    slam.set_tracker_pose(other, np.eye(4))
    for t, rgb, depth in frames[1:]:
        a = slam.track(rgb, depth, t)
        b = slam.track(rgb, depth, t, tracker=other)
        assert a.ok and b.ok
        np.testing.assert_allclose(a.T_world_cam[:3, 3], b.T_world_cam[:3, 3], atol=0.003)
