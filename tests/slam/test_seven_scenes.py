"""The SLAM on a real hand-held Kinect: 500 frames of 7-Scenes redkitchen (moving,
JPEG colour, depth registered to colour), in the deterministic mode (the tracker waits
for the mapper at each keyframe), so the bounds are those measured on this build:
every frame tracked, ATE 0.0407 m, worst frame 0.0985 m (peers on the same frames:
ORB-SLAM2 0.035-0.050 m, Open3D RGB-D odometry 0.035-0.041 m)."""

from __future__ import annotations

from pathlib import Path

import pytest
from mavcore.io.sequence import open_sequence
from mavcore.slam import SlamConfig
from mavcore.slam.report import slam_metrics, tracking_summary
from mavcore.slam.run import run_slam


@pytest.mark.realdata
def test_redkitchen_is_tracked_on_every_frame_within_the_measured_error(
    seven_scenes_redkitchen: Path,
) -> None:
    from mavcore.eval import evaluate

    seq = open_sequence(seven_scenes_redkitchen)
    assert len(seq) == 500
    config = SlamConfig(mode="rgbd")
    config.mapper.synchronous = True
    run = run_slam(seq, config, progress=False)
    summary = tracking_summary(run.estimates)
    assert run.count("ok") == 500, summary
    assert summary["lost_episodes"] == 0
    metrics = slam_metrics(run, seq)
    assert metrics["keyframes"] >= 20  # the mapper and BA are exercised
    assert seq.groundtruth is not None
    ev = evaluate(seq.groundtruth, run.trajectory, align="se3")
    assert ev.ate.rmse < 0.045
    assert ev.ate.max < 0.11
