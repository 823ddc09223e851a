"""The velocity estimator and its IMU terms on real EuRoC V1_01_easy data."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.flow.euroc_check import (
    imu_integration_error,
    rest_velocity,
    static_accelerometer_noise,
    track_frames,
)
from mavcore.io.euroc import EurocSequence

pytestmark = pytest.mark.realdata


@pytest.fixture(scope="module")
def seq(euroc_v101):
    return EurocSequence(euroc_v101)


def test_imu_integration_terms_match_ground_truth_displacement(seq):
    """(2.11)-(2.12) over n_s N = 20 samples (0.1 s) of real flight: the predicted
    displacement is within a millimetre, a fraction of the acceleration term itself."""
    r = imu_integration_error(seq, 20, t_start=5.0, t_end=35.0)
    assert r["windows"] > 500
    assert r["rmse_mm"] < 1.0
    assert r["rmse_mm"] < 0.35 * r["mean_acc_term_mm"]
    assert r["gyro_rotation_error_deg"] < 0.1
    # Without the bias compensation the same check is clearly worse.
    assert imu_integration_error(seq, 20, 5.0, 35.0, use_biases=False)["rmse_mm"] > r["rmse_mm"]


def test_vehicle_at_rest_is_reported_unobservable_not_fast(seq):
    """The 95 real frames show the MAV standing still (ground truth < 2 cm/s): with the
    accelerometer noise calibrated while static, the estimator declares (almost) every
    window unobservable and any velocity it does give is within 2 cm/s of the truth."""
    tracks = track_frames(seq)
    sigma = static_accelerometer_noise(seq)
    assert sigma > 0.1  # rotor vibration, far above the datasheet density
    gt = seq.groundtruth
    results = rest_velocity(seq, n_s=2, n_f=None, tracks=tracks, sigma_acc=sigma)
    statuses = [r.status for r in results]
    assert statuses.count("unobservable") >= 0.9 * len(results)
    # Each verdict is the measured excitation against its threshold, not a default.
    for r in results:
        if r.status == "unobservable":
            assert np.isfinite(r.excitation) and r.excitation <= r.excitation_threshold
    # Positive control on the same windows: with the datasheet noise (20x lower, no
    # rotor vibration) the vibration passes as excitation and the solver answers
    # (measured: 11 of 93 ok). A solver that always says "unobservable" fails here.
    from mavcore.flow.euroc_check import datasheet_accelerometer_noise

    loose = rest_velocity(
        seq, n_s=2, n_f=None, tracks=tracks, sigma_acc=datasheet_accelerometer_noise(seq)
    )
    assert sum(r.ok for r in loose) >= 8
    assert all(r.excitation > r.excitation_threshold for r in loose if r.ok)
    for k, r in enumerate(results, start=2):
        if r.ok:
            i = int(np.argmin(np.abs(gt.timestamps - seq.cam0.timestamps[k])))
            v_gt = gt.poses[i, :3, :3].T @ seq.groundtruth_velocity[i]
            assert np.linalg.norm(r.velocity - v_gt) < 0.02


def test_rest_velocity_defaults_to_the_static_noise_calibration(seq):
    """Without an explicit noise level, the rest check uses the static calibration (the
    datasheet density, 20x smaller, lets rotor vibration pass as acceleration)."""
    from mavcore.flow.euroc_check import datasheet_accelerometer_noise

    assert static_accelerometer_noise(seq) > 10 * datasheet_accelerometer_noise(seq)
    tracks = track_frames(seq)
    default = rest_velocity(seq, n_s=2, n_f=None, tracks=tracks)
    explicit = rest_velocity(
        seq, n_s=2, n_f=None, tracks=tracks, sigma_acc=static_accelerometer_noise(seq)
    )
    assert [r.status for r in default] == [r.status for r in explicit]
