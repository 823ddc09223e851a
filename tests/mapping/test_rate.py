"""(3.13)-(3.14) time sampling on exact synthetic trajectories."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.mapping import RateConfig, mean_speeds, select_frames, update_rate
from scipy.spatial.transform import Rotation


def straight_line(speed: float, n: int, rate: float = 30.0, yaw_rate: float = 0.0):
    t = np.arange(n) / rate
    poses = np.tile(np.eye(4), (n, 1, 1))
    poses[:, 0, 3] = speed * t
    poses[:, :3, :3] = Rotation.from_euler("z", (yaw_rate * t)[:, None]).as_matrix()
    return t, poses


def test_mean_speeds_are_exact():
    t, poses = straight_line(0.4, 20, yaw_rate=0.3)
    v, w = mean_speeds(t, poses, k=5)
    assert v == pytest.approx(0.4, rel=1e-9)
    assert w == pytest.approx(0.3, rel=1e-9)
    assert mean_speeds(t[:1], poses[:1], 5) == (0.0, 0.0)


def test_rates_at_rest_and_at_full_speed():
    c = RateConfig()  # F 10..20 Hz, v_max 0.6 m/s, w_max 1 rad/s
    assert update_rate(0.0, 0.0, c) == pytest.approx(10.0)
    assert update_rate(0.6, 0.0, c) == pytest.approx(20.0)
    assert update_rate(0.0, 1.0, c) == pytest.approx(20.0)
    assert update_rate(0.3, 0.2, c) == pytest.approx(15.0)  # max(0.5, 0.2)
    assert update_rate(5.0, 0.0, c) == pytest.approx(20.0)  # saturated


def test_as_printed_law_runs_the_other_way():
    c = RateConfig(law="as_printed")
    assert update_rate(0.0, 0.0, c) == pytest.approx(20.0)
    assert update_rate(0.6, 0.0, c) == pytest.approx(10.0)
    assert update_rate(0.0, 0.5, c) == pytest.approx(15.0)


@pytest.mark.parametrize("speed, expected_hz", [(0.0, 10.0), (0.6, 20.0), (0.3, 15.0)])
def test_frames_taken_at_the_rate(speed, expected_hz):
    t, poses = straight_line(speed, 301)  # 10 s at 30 Hz
    taken = select_frames(t, poses, RateConfig())
    assert abs(len(taken) - expected_hz * 10.0) <= 2
    assert taken[0] == 0
    assert np.all(np.diff(taken) >= 1)


def test_disabled_takes_every_frame_and_bad_input_raises():
    t, poses = straight_line(0.1, 10)
    np.testing.assert_array_equal(select_frames(t, poses, RateConfig(enabled=False)), np.arange(10))
    with pytest.raises(ValueError):
        select_frames(t[:5], poses)
    with pytest.raises(ValueError):
        RateConfig(f_min=30.0, f_max=20.0)
    with pytest.raises(ValueError):
        update_rate(-1.0, 0.0)
