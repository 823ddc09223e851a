"""The cooperative-mapping scenario (thesis Fig 3.10 / Table 3.3) on a short render of
experiment (b): vehicle 2 takes off from vehicle 1's pad and joins its map."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mavcore.eval import ate
from mavcore.io.sequence import RgbdSequence, open_sequence
from mavcore.io.trajectory import Trajectory
from mavcore.slam.config import SlamConfig
from mavcore.slam.cooperative import (
    THESIS_TABLE_3_3,
    CooperativeSetup,
    generate_experiment,
    join_finished_map,
    run_cooperative,
    run_experiment,
    table_3_3,
)
from mavcore.slam.run import run_slam_vehicles


def test_vehicle_2_joins_on_its_first_view_of_the_map(tmp_path: Path) -> None:
    folder = generate_experiment("coop_b", 0, tmp_path / "data", CooperativeSetup(frames=20))
    # Rendered once: the same recipe is not rendered again.
    assert (
        generate_experiment("coop_b", 0, tmp_path / "data", CooperativeSetup(frames=20)) == folder
    )
    rows = run_experiment("coop_b", folder, tmp_path / "runs", seed=0, alone=False)
    v1, v2 = rows
    # On the pad vehicle 1 left 2 s earlier: an overlapping view from its first frame.
    assert v2["first_overlap_frame"] == 0 and v2["join_frames"] == 0
    assert v2["recovered_by"] in ("small_image", "descriptors")
    # The join is right (measured 1 mm / 0.3 deg at 60 frames) and both are tracked.
    assert v2["join_error_m"] < 0.01 and v2["join_error_deg"] < 1.0
    for row in rows:
        assert row["tracked_continuous"] == 1.0 and row["tracked_first_frame"] == 1.0
        assert row["ate_continuous_m"] < 0.01 and row["ate_shared_continuous_m"] < 0.01
    table = table_3_3(rows)
    assert [r[:2] for r in table.rows] == [["2", "1"], ["2", "2"]]
    assert float(table.rows[1][4]) == pytest.approx(THESIS_TABLE_3_3[(2, 2)][1], abs=1e-4)
    assert (tmp_path / "runs" / "coop_b-continuous" / "trajectories.png").is_file()


def test_worker_processes_give_the_same_rows(tmp_path: Path) -> None:
    setup = CooperativeSetup(frames=20)
    serial = run_cooperative(tmp_path, [0], setup, False, ("coop_b",), alone=False)
    parallel = run_cooperative(tmp_path, [0], setup, False, ("coop_b",), alone=False, jobs=2)
    # Synchronous mapper: the runs are deterministic, whichever process does them.
    assert parallel == serial
    row = dict(zip(table_3_3(serial).header, table_3_3(serial).rows[1]))
    assert row["joined within 1 frame"] == "1/1" and row["wrong joins"] == "0"
    with pytest.raises(ValueError, match="jobs"):
        run_cooperative(tmp_path, [0], setup, False, ("coop_b",), jobs=0)


@pytest.fixture(scope="module")
def experiment_a_seed_11(tmp_path_factory: pytest.TempPathFactory) -> list[RgbdSequence]:
    """Experiment (a), seed 11, at full length (rendered once for the module)."""
    folder = generate_experiment(
        "coop_a", 11, tmp_path_factory.mktemp("coop_a") / "data", CooperativeSetup()
    )
    return [open_sequence(folder / "vehicle1"), open_sequence(folder / "vehicle2")]


def test_a_vehicle_joining_a_finished_map_rejects_a_floor_grid_alias(
    experiment_a_seed_11: list[RgbdSequence],
) -> None:
    # Experiment (a), seed 11: vehicle 2 climbing over its pad sees the edge of the map
    # vehicle 1 finished alone. Descriptors + PnP found a pose 0.49 m off there (a
    # floor-grid period, the right scale from depth, 84 inliers of 181 matches), which
    # the recovery accepted; a recovered pose must now explain a clear majority of its
    # matches (the true join, 15 frames later: 6.4 mm / 0.59 deg).
    seqs = experiment_a_seed_11
    config = SlamConfig(mode="rgbd")
    config.mapper.synchronous = True
    joined = join_finished_map(seqs, run_slam_vehicles(seqs[:1], config, progress=False))
    error_m, error_deg = joined["finished_join_error_m"], joined["finished_join_error_deg"]
    assert error_m is not None and error_deg is not None
    assert error_m < 0.01 and error_deg < 1.0


def test_refined_trajectories_of_a_joining_vehicle_match_its_trajectory_alone(
    experiment_a_seed_11: list[RgbdSequence],
) -> None:
    """Vehicle 2 of (a) flies behind vehicle 1 and tracks keyframes the mapper has not
    refined yet, so its online poses are worse together than alone. Moved with their
    keyframes into the finished map (:meth:`SlamRun.refined_trajectory`) they are not."""
    seqs = experiment_a_seed_11
    config = SlamConfig(mode="rgbd")
    config.mapper.synchronous = True
    together = run_slam_vehicles(seqs, config, progress=False).runs[1]
    alone = run_slam_vehicles(seqs[1:], config, progress=False).runs[0]
    gt = seqs[1].groundtruth
    assert gt is not None
    frames = together.trajectory.timestamps

    def over_joined_frames(traj):  # vehicle 2 has no pose together before it joins
        keep = np.isin(traj.timestamps, frames)
        return ate(gt, Trajectory(traj.timestamps[keep], traj.poses[keep])).rmse

    online = over_joined_frames(together.trajectory) / over_joined_frames(alone.trajectory)
    refined = over_joined_frames(together.refined_trajectory()) / over_joined_frames(
        alone.refined_trajectory()
    )
    assert together.unrefined_frames() == 0 and alone.unrefined_frames() == 0
    # Measured: online 1.55, refined 0.93 (the target: within 10 % of alone).
    assert refined < min(online, 1.0)
