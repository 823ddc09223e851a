"""Map merging (issue 12 part 4) on a generated sequence: two maps of overlapping parts
of one flight, each in its own frame (its first camera), merged into one; the API, the
``mavcore map merge`` command and its errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mavcore.cli.main import app
from mavcore.errors import DataFormatError
from mavcore.geometry import invert_pose, rotation_angle
from mavcore.io.sequence import open_sequence
from mavcore.slam import Slam, SlamConfig
from mavcore.slam.merge import MergeConfig, NoOverlapError, SubMapVehicle, merge_maps
from typer.testing import CliRunner

# Map A: frames 0-39, map B: frames 20-59 of the 60-frame xyz flight.
_A, _B = range(0, 40), range(20, 60)


def _track(seq_dir: Path, frames: range) -> Slam:
    seq = open_sequence(seq_dir)
    config = SlamConfig(mode="rgbd")
    config.mapper.synchronous = True
    slam = Slam(seq.camera, config)
    for i in frames:
        t, rgb, depth = seq.load(i)
        assert slam.track(rgb, depth, t).ok, f"frame {i}"
    return slam


def _gt(seq_dir: Path, i: int) -> np.ndarray:
    seq = open_sequence(seq_dir)
    t = seq.load(i)[0]
    gt = seq.groundtruth
    assert gt is not None
    return gt.poses[int(np.argmin(np.abs(gt.timestamps - t)))]


@pytest.fixture(scope="module")
def maps(xyz_clean: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    from mavcore.synth import generate_sequence

    root = tmp_path_factory.mktemp("merge")
    # Another generated scene (the floor preset): nothing of the xyz room in it.
    floor = generate_sequence("floor", root / "floor", seed=2, n_frames=8, noise=False, fps=15.0)
    return {
        "a": _track(xyz_clean, _A).save(root / "a.mavmap"),
        "b": _track(xyz_clean, _B).save(root / "b.mavmap"),
        "elsewhere": _track(floor, range(8)).save(root / "elsewhere.mavmap"),
        "floor_sequence": floor,
    }


def test_two_overlapping_maps_merge_into_one_frame(
    maps: dict[str, Path], xyz_clean: Path, tmp_path: Path
) -> None:
    a, b = Slam.load(maps["a"]), Slam.load(maps["b"])
    a_points, b_points = len(a.points()), len(b.points())
    a_keyframes, b_keyframes = len(a.keyframes()), len(b.keyframes())
    report = merge_maps(maps["a"], maps["b"], tmp_path / "merged.mavmap")
    # The truth: both maps start at their first camera.
    T_true = invert_pose(_gt(xyz_clean, _A[0])) @ _gt(xyz_clean, _B[0])
    t_err = np.linalg.norm(report.T_a_b[:3, 3] - T_true[:3, 3])
    r_err = np.degrees(rotation_angle(report.T_a_b[:3, :3].T @ T_true[:3, :3]))
    assert report.keyframes_matched >= 2 and report.keyframes_rejected == 0
    assert report.scale == pytest.approx(1.0, abs=1e-12)  # SE(3) between metric maps
    assert t_err < 0.004, f"alignment error {t_err * 1e3:.2f} mm"  # measured 2.2 mm
    assert r_err < 0.08, f"alignment error {r_err:.3f} deg"  # measured 0.026 deg
    assert report.points_fused > 0.5 * b_points  # B mostly re-observes A's surfaces
    assert report.points_fused + report.points_added == b_points
    assert report.keyframes_added == b_keyframes
    # The merged file: ids unique, every B keyframe and unfused point in it (the seam
    # BA may cull a few points it finds outliers).
    merged = Slam.load(tmp_path / "merged.mavmap")
    _, ids, observations = merged._system.points()
    assert len(set(ids.tolist())) == len(ids)
    assert a_points + report.points_added - 20 <= len(ids) <= a_points + report.points_added
    assert len({k.id for k in merged.keyframes()}) == a_keyframes + b_keyframes
    assert np.all(observations >= 1)
    # Fused pairs lie within the fuse radius (2 cm); measured median 3.8 mm, p95 14.5 mm
    # (the same corner found on different pyramid levels lies that far apart).
    assert report.fused_distances.max() <= 0.02
    assert np.median(report.fused_distances) < 0.006


def test_a_new_tracker_relocalizes_in_the_merged_map(
    maps: dict[str, Path], xyz_clean: Path, tmp_path: Path
) -> None:
    merge_maps(maps["a"], maps["b"], tmp_path / "merged.mavmap")
    merged = Slam.load(tmp_path / "merged.mavmap")
    tracker = merged.add_tracker()
    seq = open_sequence(xyz_clean)
    # The last frame, seen by B only: tracked in A's frame from its first view.
    t, rgb, depth = seq.load(_B[-1])
    est = merged.track(rgb, depth, 100.0 + t, tracker)
    assert est.ok, est.reason
    expected = invert_pose(_gt(xyz_clean, _A[0])) @ _gt(xyz_clean, _B[-1])
    assert np.linalg.norm(est.T_world_cam[:3, 3] - expected[:3, 3]) < 0.01


def test_slam_merge_keeps_its_frame_and_reports(maps: dict[str, Path]) -> None:
    a, b = Slam.load(maps["a"]), Slam.load(maps["b"])
    first = a.keyframes()[0].T_world_cam
    report = a.merge(b, MergeConfig(seam_ba_iterations=0))
    assert report.seam_ba_ms == 0.0
    np.testing.assert_array_equal(a.keyframes()[0].T_world_cam, first)


def test_maps_without_overlap_are_not_merged(maps: dict[str, Path], tmp_path: Path) -> None:
    with pytest.raises(NoOverlapError, match="no verified overlap") as info:
        merge_maps(maps["a"], maps["elsewhere"], tmp_path / "out.mavmap")
    assert str(maps["a"]) in str(info.value) and str(maps["elsewhere"]) in str(info.value)
    assert not (tmp_path / "out.mavmap").exists()


def test_cli_merges_and_prints_the_report(maps: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "c.mavmap"
    result = CliRunner().invoke(
        app, ["map", "merge", str(maps["a"]), str(maps["b"]), "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    assert "fused" in result.output and "matched" in result.output
    assert out.is_file()


def test_cli_names_the_bad_file(maps: dict[str, Path], tmp_path: Path) -> None:
    corrupt = tmp_path / "corrupt.mavmap"
    data = bytearray(maps["b"].read_bytes())
    data[len(data) // 2] ^= 0xFF
    corrupt.write_bytes(bytes(data))
    missing = tmp_path / "missing.mavmap"
    for bad in (missing, corrupt):
        with pytest.raises(DataFormatError, match=str(bad)):
            merge_maps(maps["a"], bad, tmp_path / "out.mavmap")
        result = CliRunner().invoke(
            app, ["map", "merge", str(maps["a"]), str(bad), "--out", str(tmp_path / "o.mavmap")]
        )
        assert result.exit_code != 0
    # No overlap: a clear error naming both files, exit 1.
    elsewhere = str(maps["elsewhere"])
    args = ["map", "merge", str(maps["a"]), elsewhere, "--out", str(tmp_path / "o.mavmap")]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 1
    assert "no verified overlap" in result.output


def test_a_vehicle_that_cannot_register_maps_alone_and_is_never_merged_on_a_guess(
    maps: dict[str, Path], xyz_clean: Path
) -> None:
    main = Slam.load(maps["a"])
    keyframes = len(main.keyframes())
    vehicle = SubMapVehicle(
        main, main.add_tracker(), main.camera, start_after=2, max_merge_attempts=1
    )
    # Frames of another scene: no relocalization in the xyz map; a sub-map from frame 1.
    floor = open_sequence(maps["floor_sequence"])
    for i in range(len(floor)):
        t, rgb, depth = floor.load(i)
        assert not vehicle.track(rgb, depth, t).ok
    assert [(e.frame, e.kind) for e in vehicle.events] == [(1, "started")]
    assert vehicle.submap is not None and len(vehicle.submap.keyframes()) >= 1
    assert len(main.keyframes()) == keyframes  # the sub-map is not in the shared map
    # A view of the xyz room relocalizes: the sub-map shares nothing verified with the
    # shared map, so it is dropped, not merged.
    t, rgb, depth = open_sequence(xyz_clean).load(_B[-1])
    assert vehicle.track(rgb, depth, 100.0 + t).ok
    assert [e.kind for e in vehicle.events] == ["started", "dropped"]
    assert "no verified overlap" in vehicle.events[-1].detail
    assert vehicle.submap is None
    assert len(main.keyframes()) <= keyframes + 1  # at most the tracker's own new keyframe


@pytest.fixture(scope="module")
def apart(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Thesis Fig 3.10a, short and noise-free: vehicle 2 takes off 3 s after vehicle 1
    from its own pad, outside vehicle 1's map, and reaches its loop after ~3 s (7.5 Hz,
    320x240)."""
    from mavcore.camera import PinholeCamera
    from mavcore.synth import generate_sequence

    camera = PinholeCamera.preset("ros_default").scaled(0.5)
    root = tmp_path_factory.mktemp("apart")
    return generate_sequence(
        "coop_a", root, seed=0, n_frames=40, fps=7.5, noise=False, camera=camera
    )


def test_two_trackers_that_started_apart_are_merged_when_one_relocalizes(apart: Path) -> None:
    from mavcore.slam.run import run_slam_vehicles

    seqs = [open_sequence(apart / "vehicle1"), open_sequence(apart / "vehicle2")]
    config = SlamConfig(mode="rgbd")
    config.mapper.synchronous = True
    run = run_slam_vehicles(seqs, config, progress=False, submaps=True)
    events = run.submap_events[1]
    # Vehicle 2 does not relocalize on its pad: after 5 frames it maps on its own; on
    # vehicle 1's loop it relocalizes and its sub-map is merged into the shared map
    # (measured: started at frame 4, merged at frame 31, 2 keyframes, 665 points fused).
    assert [e.kind for e in events] == ["started", "merged"], [(e.kind, e.detail) for e in events]
    started, merged = events
    report = merged.report
    assert report is not None
    assert report.keyframes_matched >= 2 and report.keyframes_rejected == 0
    assert report.points_fused > 100
    # The sub-map's frame is vehicle 2's camera when it started, the shared map's
    # vehicle 1's first camera: the true transform between them.
    gt1, gt2 = seqs[0].groundtruth, seqs[1].groundtruth
    assert gt1 is not None and gt2 is not None
    T_gt_a = gt1.interpolate(seqs[0].timestamps[:1])[0]
    T_gt_b = gt2.interpolate(seqs[1].timestamps[started.frame : started.frame + 1])[0]
    T_true = invert_pose(T_gt_a) @ T_gt_b
    t_err = np.linalg.norm(report.T_a_b[:3, 3] - T_true[:3, 3])
    r_err = np.degrees(rotation_angle(report.T_a_b[:3, :3].T @ T_true[:3, :3]))
    assert t_err < 0.01, f"alignment error {t_err * 1e3:.2f} mm"  # measured 1.9 mm
    assert r_err < 0.5, f"alignment error {r_err:.3f} deg"  # measured 0.22 deg
    # Every frame of vehicle 2 from the sub-map's start on has a pose in the shared
    # frame (the sub-map's poses moved by the merge), close to the truth.
    estimates = run.runs[1].estimates
    assert all(e.ok for e in estimates[started.frame :])
    worst = 0.0
    for e in estimates[started.frame :]:
        truth = invert_pose(T_gt_a) @ gt2.interpolate(np.array([e.timestamp]))[0]
        worst = max(worst, float(np.linalg.norm(e.T_world_cam[:3, 3] - truth[:3, 3])))
    assert worst < 0.02, f"vehicle 2 position error {worst * 1e3:.1f} mm"  # measured 4.4 mm
