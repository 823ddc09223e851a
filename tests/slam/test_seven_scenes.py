"""The SLAM on a real hand-held Kinect: 500 frames of 7-Scenes redkitchen (moving,
JPEG colour, depth registered to colour), in the deterministic mode (the tracker waits
for the mapper at each keyframe), so the bounds are those measured on this build:
every frame tracked, 27 keyframes, ATE 0.0406 m, worst frame 0.0831 m (peers on the same frames:
ORB-SLAM2 0.035-0.050 m, Open3D RGB-D odometry 0.035-0.041 m).

The 500-frame run is made once (a module fixture; the tests share one xdist group so
they run in the same worker) and serves the tracking test and the join tests, where a
vehicle 2 flying frames 250-499, or seeing any of 20 places first, starts from the saved
map without a pose."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mavcore.io.sequence import RgbdSequence, open_sequence
from mavcore.slam import Slam, SlamConfig
from mavcore.slam.report import slam_metrics, tracking_summary
from mavcore.slam.run import VehiclesRun, run_slam_vehicles

pytestmark = [pytest.mark.realdata, pytest.mark.xdist_group("redkitchen")]


@pytest.fixture(scope="module")
def redkitchen(seven_scenes_redkitchen: Path) -> tuple[RgbdSequence, VehiclesRun]:
    seq = open_sequence(seven_scenes_redkitchen)
    config = SlamConfig(mode="rgbd")
    config.mapper.synchronous = True
    return seq, run_slam_vehicles([seq], config, progress=False)


def test_redkitchen_is_tracked_on_every_frame_within_the_measured_error(
    redkitchen: tuple[RgbdSequence, VehiclesRun],
) -> None:
    from mavcore.eval import evaluate

    seq, built = redkitchen
    run = built.runs[0]
    assert len(seq) == 500
    summary = tracking_summary(run.estimates)
    assert run.count("ok") == 500, summary
    assert summary["lost_episodes"] == 0
    metrics = slam_metrics(run, seq)
    assert metrics["keyframes"] >= 20  # the mapper and BA are exercised
    assert seq.groundtruth is not None
    ev = evaluate(seq.groundtruth, run.trajectory, align="se3")
    assert ev.ate.rmse < 0.045
    assert ev.ate.max < 0.1  # 0.0985 with the keyframe rule before keyframes-for-new-views


def test_a_vehicle_joins_the_saved_redkitchen_map_within_one_frame(
    redkitchen: tuple[RgbdSequence, VehiclesRun], seven_scenes_redkitchen: Path, tmp_path: Path
) -> None:
    seq, built = redkitchen
    mapped = built.runs[0]
    path = built.slam.save(tmp_path / "redkitchen.mavmap")
    loaded = Slam.load(path)
    # Frames 250-499 as another vehicle (same camera, stamps as recorded).
    joiner = open_sequence(seven_scenes_redkitchen)
    later = np.arange(250, len(seq))
    joiner.timestamps, joiner.depth_timestamps = (
        seq.timestamps[later],
        seq.depth_timestamps[later],
    )
    load = seq.load_frame
    joiner.load_frame = lambda i: load(int(later[i]))
    run = run_slam_vehicles([joiner], slam=loaded, progress=False)
    est = run.runs[0].estimates
    first = next(i for i, e in enumerate(est) if e.ok)
    assert first <= 1, [e.reason for e in est[:3]]  # the target: within 1 frame
    # Where vehicle 1 was at the same frames, in the map's frame.
    by_time = {e.timestamp: e for e in mapped.estimates if e.ok}
    gaps = [
        np.linalg.norm(e.T_world_cam[:3, 3] - by_time[e.timestamp].T_world_cam[:3, 3])
        for e in est[first : first + 10]
        if e.ok and e.timestamp in by_time
    ]
    # Measured: joined on frame 0 (small image), 8.6 mm from vehicle 1, 250/250 tracked.
    assert gaps and max(gaps) < 0.015, gaps
    assert sum(e.ok for e in est) == len(est)


def test_a_vehicle_joins_the_saved_redkitchen_map_from_anywhere_along_the_flight(
    redkitchen: tuple[RgbdSequence, VehiclesRun], tmp_path: Path
) -> None:
    """The join test above, from 20 places: a new tracker on the saved map sees frame k
    first (k = 0, 25, ..., 475) and must be tracked on that frame or the next, where
    vehicle 1 was. Each start is a view the map has, from another position along the
    flight (measured: 14 found by the small images, 6 by descriptors + PnP)."""
    seq, built = redkitchen
    loaded = Slam.load(built.slam.save(tmp_path / "redkitchen.mavmap"))
    by_time = {e.timestamp: e.T_world_cam for e in built.runs[0].estimates if e.ok}
    delays, gaps = [], []
    for start in range(0, len(seq), 25):
        tracker = loaded.add_tracker(seq.camera)
        for i in range(start, start + 2):
            t, image, depth = seq.load(i)
            est = loaded.track(image, depth, t, tracker)
            if est.ok:
                delays.append(i - start)
                gaps.append(float(np.linalg.norm(est.T_world_cam[:3, 3] - by_time[t][:3, 3])))
                break
        else:
            delays.append(None)
    assert delays == [0] * 20, delays  # measured: every start joins on its first frame
    # Measured: 0.5-14.5 mm from vehicle 1 (median 4.8 mm), the same on the live map.
    assert max(gaps) < 0.02, np.round(gaps, 4)
