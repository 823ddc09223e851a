"""The estimators on the real EuRoC V1_01_easy IMU (skipped without the shared data)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mavcore.errors import DataFormatError
from mavcore.fusion.realimu import (
    RealImuConfig,
    RealImuData,
    load_real_imu,
    real_imu_measurements,
    run_real_imu,
)
from mavcore.fusion.runner import error_norms, run_pareto

pytestmark = pytest.mark.realdata


@pytest.fixture(scope="module")
def real_imu(euroc_v101: Path) -> RealImuData:
    return load_real_imu(euroc_v101)  # read once: about a second per load


def test_load_real_imu_estimates_bias_noise_and_orientation_offset(real_imu: RealImuData) -> None:
    d = real_imu
    assert len(d.t) % 10 == 0 and len(d.t) > 28_000  # 145 s at 200 Hz
    assert 3.0 < d.rest_seconds < 5.0  # at rest until about 5 s after the first image
    assert np.all(np.abs(d.acc_bias) < 0.3)
    assert np.all((d.sigma_acc > 0.05) & (d.sigma_acc < 3.0))
    assert 3.0 < d.orientation_offset_deg < 8.0
    # at rest the corrected accelerometer reads gravity in the body frame
    assert np.linalg.norm(d.acc_body[100:700].mean(axis=0)) == pytest.approx(9.81, abs=0.05)


def test_pareto_reduces_to_exact_vision_on_real_imu(real_imu: RealImuData) -> None:
    # exact, unbiased vision: the knee is beta = 0 and the estimate is the ground truth
    cfg = RealImuConfig(runs=1, sigma_v_min=0.0, sigma_v_max=0.0, vision_bias=0.0)
    meas, frames = real_imu_measurements(real_imu, cfg)
    est = run_pareto(meas, initial_position=frames[0])
    assert np.max(error_norms(est, frames)) < 1e-9


def test_run_real_imu_reports_every_method(euroc_v101: Path) -> None:
    res = run_real_imu(euroc_v101, RealImuConfig(runs=2, dropout=0.1))
    assert set(res.error_norm) == {"vision", "pareto", "sckf", "sckf_known"}
    for e in res.error_norm.values():
        assert e.shape == (2, len(res.t_frames)) and np.all(np.isfinite(e))
    assert res.t_frames[-1] > 140


def test_missing_ground_truth_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(DataFormatError, match="official ground truth"):
        load_real_imu(tmp_path)
