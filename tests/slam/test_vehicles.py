"""Several vehicles in one map (thesis 3.1.3): a vehicle joins by relocalization
without a pose, with another camera, after a save/load; the interleaved multi-vehicle
run and its CLI outputs."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from mavcore.camera import PinholeCamera
from mavcore.geometry import invert_pose
from mavcore.io.sequence import RgbdSequence, open_sequence
from mavcore.slam import Slam, SlamConfig
from mavcore.slam.report import shared_frame_ate
from mavcore.slam.run import run_slam_vehicles


def _config() -> SlamConfig:
    config = SlamConfig()
    config.mapper.synchronous = True  # deterministic keyframe insertion
    return config


def _later_vehicle(seq: RgbdSequence, first: int, scale: float = 1.0) -> RgbdSequence:
    """A second vehicle flying ``seq``'s path from frame ``first`` on, 5 ms behind it
    (so its frames interleave with the first vehicle's); with ``scale`` != 1 its camera
    has that many times the pixels per side (same field of view)."""
    camera = seq.camera
    if scale != 1.0:
        camera = dataclasses.replace(
            camera,
            fx=camera.fx * scale,
            fy=camera.fy * scale,
            cx=(camera.cx + 0.5) * scale - 0.5,
            cy=(camera.cy + 0.5) * scale - 0.5,
            width=round(camera.width * scale),
            height=round(camera.height * scale),
            name="scaled",
        )

    def load(i: int):
        t, image, depth = seq.load(first + i)
        if scale != 1.0:
            size = (camera.width, camera.height)
            image = cv2.resize(image, size, interpolation=cv2.INTER_AREA)
            depth = cv2.resize(depth, size, interpolation=cv2.INTER_NEAREST)
        return t + 0.005, image, depth

    gt = seq.groundtruth
    assert gt is not None
    return dataclasses.replace(
        seq,
        name=f"{seq.name}-from-{first}",
        camera=camera,
        timestamps=seq.timestamps[first:] + 0.005,
        depth_timestamps=seq.depth_timestamps[first:] + 0.005,
        load_frame=load,
        groundtruth=dataclasses.replace(gt, timestamps=gt.timestamps + 0.005),
    )


@pytest.mark.parametrize("scale", [1.0, 0.75])
def test_a_vehicle_joins_by_relocalization_and_tracks_in_the_shared_map(
    xyz_clean: Path, scale: float
) -> None:
    """Vehicle 2 (same camera, or a 480x360 one) starts 20 frames after vehicle 1 at
    the place vehicle 1 then is; it is given no pose: its first frame relocalizes."""
    seq = open_sequence(xyz_clean)
    joiner = _later_vehicle(seq, 20, scale)
    run = run_slam_vehicles([seq, joiner], _config(), progress=False)
    first, second = run.runs
    assert first.count("ok") == len(seq)
    assert second.count("ok") == len(joiner)
    assert second.estimates[0].recovered_by != "none"
    shared = shared_frame_ate(
        [seq.groundtruth, joiner.groundtruth], [r.trajectory for r in run.runs]
    )
    assert all(e is not None and e < 0.005 for e in shared.rmse_m), shared.rmse_m
    # Both see the same views: the same poses in the one map (measured <= 2 mm).
    for a, b in zip(first.estimates[20:], second.estimates):
        assert np.linalg.norm(a.T_world_cam[:3, 3] - b.T_world_cam[:3, 3]) < 0.004
    # The joined vehicle's keyframes extend the shared map.
    assert run.slam.cameras[1].width == joiner.camera.width
    assert {k.tracker for k in run.slam.keyframes()} <= {0, 1}


def test_a_vehicle_joins_a_loaded_map(xyz_clean: Path, tmp_path: Path) -> None:
    """Vehicle 1 maps the first 40 frames and saves; a new vehicle, started from the
    loaded map without a pose, flies frames 20-59 and is tracked from its first."""
    seq = open_sequence(xyz_clean)
    built = run_slam_vehicles([seq.head(40)], _config(), progress=False)
    path = built.slam.save(tmp_path / "vehicle1.mavmap")
    loaded = Slam.load(path)
    assert len(loaded.cameras) == 1
    joiner = _later_vehicle(seq, 20)
    run = run_slam_vehicles([joiner], slam=loaded, progress=False)
    (est,) = run.runs
    assert est.estimates[0].ok and est.count("ok") == len(joiner)
    # The loaded map's frame is vehicle 1's: poses within 5 mm of vehicle 1's frame.
    T_w_gt0 = invert_pose(seq.groundtruth.interpolate(seq.timestamps[:1])[0])
    for e in est.estimates:
        truth = T_w_gt0 @ seq.groundtruth.interpolate(np.array([e.timestamp - 0.005]))[0]
        assert np.linalg.norm(e.T_world_cam[:3, 3] - truth[:3, 3]) < 0.005
    # The extra trackers' cameras are saved with the map.
    again = Slam.load(run.slam.save(tmp_path / "both.mavmap"))
    assert [c.width for c in again.cameras] == [seq.camera.width, seq.camera.width]


def test_tracker_inputs_are_checked(xyz_clean: Path) -> None:
    seq = open_sequence(xyz_clean)
    slam = Slam(seq.camera, _config())
    small = PinholeCamera(262.5, 262.5, 159.5, 119.5, 320, 240)
    other = slam.add_tracker(small)
    _, rgb, depth = seq.load(0)
    with pytest.raises(ValueError, match="tracker 1's camera is 320x240"):
        slam.track(rgb, depth, 0.0, tracker=other)
    with pytest.raises(ValueError, match="no tracker 2"):
        slam.track(rgb, depth, 0.0, tracker=2)
    with pytest.raises(ValueError, match="no sequences"):
        run_slam_vehicles([], progress=False)


def test_cli_tracks_two_vehicles_in_one_map(xyz_clean: Path, tmp_path: Path) -> None:
    """Two vehicles flying the same path side by side (the same folder twice)."""
    out = tmp_path / "out"
    args = ["slam", str(xyz_clean), str(xyz_clean), "--out", str(out), "-n", "30"]
    res = subprocess.run(
        [sys.executable, "-m", "mavcore", *args, "--no-progress"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    metrics = yaml.safe_load((out / "metrics.yaml").read_text())
    assert set(metrics["vehicles"]) == {"vehicle1", "vehicle2"}
    for name in ("vehicle1", "vehicle2"):
        v = metrics["vehicles"][name]
        assert v["tracked"] == 30 and v["first_pose_frame"] == 0
        assert v["ate_shared_frame_m"] < 0.005
        # In the finished map every frame keeps its keyframe (none culled in 30 frames).
        assert v["unrefined_frames"] == 0 and v["ate_refined_rmse_m"] < 0.005
        for f in ("trajectory.txt", "trajectory_refined.txt", "timings.csv", "metrics.yaml"):
            assert (out / name / f).is_file()
    assert (out / "vehicles.md").is_file() and (out / "trajectories.png").is_file()
    assert len(Slam.load(out / "map.mavmap").cameras) == 2
