"""Real data: vehicle 1 maps 7-Scenes redkitchen frames 0-499 and saves the map; a
vehicle 2 flying frames 250-499 starts from the loaded map without a pose."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from mavcore.io.sequence import open_sequence
from mavcore.slam import Slam, SlamConfig
from mavcore.slam.run import run_slam_vehicles


def test_a_vehicle_joins_the_saved_redkitchen_map_within_one_frame(
    seven_scenes_redkitchen: Path, tmp_path: Path
) -> None:
    seq = open_sequence(seven_scenes_redkitchen)
    config = SlamConfig(mode="rgbd")
    config.mapper.synchronous = True
    built = run_slam_vehicles([seq], config, progress=False)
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
