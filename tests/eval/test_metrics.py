"""Evaluation on known perturbations."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.eval import ate, evaluate, rpe
from mavcore.geometry import euler_zyx_to_rotation, make_pose
from mavcore.io.trajectory import Trajectory


def _ground_truth() -> Trajectory:
    t = np.arange(0.0, 20.0, 0.02)
    poses = np.stack(
        [
            make_pose(
                euler_zyx_to_rotation(0.1 * np.sin(x), 0.2 * np.cos(x), 0.3 * x),
                [np.sin(0.5 * x), np.cos(0.3 * x), 0.05 * x],
            )
            for x in t
        ]
    )
    return Trajectory(t, poses)


def test_rigid_offset_gives_zero_ate_after_alignment() -> None:
    gt = _ground_truth()
    moved = gt.transformed(make_pose(euler_zyx_to_rotation(0.4, -0.3, 2.0), [3.0, -1.0, 0.5]))
    assert ate(gt, moved).rmse < 1e-9
    assert ate(gt, moved, align="none").rmse > 1.0


def test_gaussian_noise_gives_sigma_sqrt3() -> None:
    gt = _ground_truth()
    rng = np.random.default_rng(0)
    sigma = 0.01
    noisy = gt.poses.copy()
    noisy[:, :3, 3] += rng.normal(0.0, sigma, (len(gt), 3))
    result = ate(gt, Trajectory(gt.timestamps, noisy))
    assert result.rmse == pytest.approx(sigma * np.sqrt(3), rel=0.05)


def test_sim3_recovers_monocular_scale() -> None:
    gt = _ground_truth()
    scaled = gt.poses.copy()
    scaled[:, :3, 3] *= 0.37
    result = ate(gt, Trajectory(gt.timestamps, scaled), align="sim3")
    assert result.rmse < 1e-9 and result.scale == pytest.approx(1 / 0.37)
    assert ate(gt, Trajectory(gt.timestamps, scaled)).rmse > 0.1


def test_rpe_of_a_scale_drift() -> None:
    t = np.arange(0.0, 10.0, 0.05)
    gt_poses = np.tile(np.eye(4), (len(t), 1, 1))
    gt_poses[:, 0, 3] = t
    gt_poses[:, 1, 3] = np.sin(t)
    est = gt_poses.copy()
    est[:, 0, 3] *= 1.1  # 10% too fast along x
    gt, e = Trajectory(t, gt_poses), Trajectory(t, est)
    assert rpe(gt, e, 1, "frames").rmse == pytest.approx(0.1 * 0.05, rel=1e-6)
    assert rpe(gt, e, 1.0, "seconds").rmse == pytest.approx(0.1, rel=1e-6)
    assert len(evaluate(gt, e).rows()) == 3


def test_rpe_per_second_pairs_by_time_across_dropped_frames() -> None:
    # A tracker that loses 3 s of a 30 Hz run: pairs one frame count apart would span
    # 4 s across the gap; (3.10) over 1 s must still see the 10 % drift of 1 s of motion.
    t = np.arange(0.0, 20.0, 1.0 / 30.0)
    gt_poses = np.tile(np.eye(4), (len(t), 1, 1))
    gt_poses[:, 0, 3] = t
    gt_poses[:, 1, 3] = np.sin(t)
    est = gt_poses.copy()
    est[:, 0, 3] *= 1.1
    keep = (t < 5.0) | (t > 8.0)
    gt, e = Trajectory(t, gt_poses), Trajectory(t[keep], est[keep])
    result = rpe(gt, e, 1.0, "seconds")
    assert result.rmse == pytest.approx(0.1, rel=2e-3)
    assert result.max < 0.1 + 1e-9  # no pair longer than 1 s
    with pytest.raises(ValueError, match="no pair"):
        rpe(gt, e, 30.0, "seconds")


def test_bad_inputs() -> None:
    gt = _ground_truth()
    with pytest.raises(ValueError, match="align"):
        ate(gt, gt, align="affine")  # type: ignore[arg-type]
    shifted = Trajectory(gt.timestamps + 100.0, gt.poses)
    with pytest.raises(ValueError, match="timestamps"):
        ate(gt, shifted)
    with pytest.raises(ValueError, match="max_dt must be positive"):
        ate(gt, gt, max_dt=-1.0)
