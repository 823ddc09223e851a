"""Corridor scenario (thesis 2.3) with simulated feature points."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.flow.corridor import CORRIDORS, Corridor, CorridorConfig, run_corridor


@pytest.mark.parametrize("corridor", ["thesis", "narrow"])
@pytest.mark.parametrize("direction_correction", [True, False])
def test_corridor_run_completes_without_collision(corridor, direction_correction):
    cfg = CorridorConfig(corridor=corridor, seed=0)
    cfg.navigation.direction_correction = direction_correction
    run = run_corridor(cfg)
    m = run.metrics
    assert m["completed"] and m["collisions"] == 0
    assert m["min_clearance_m"] > cfg.vehicle_radius
    # Slower in the narrow parts than the cruise speed, never stuck.
    assert 0.6 < m["mean_speed_narrow_mps"] < cfg.navigation.v_cruise
    assert m["completion_time_s"] < 40


def test_noise_free_run_estimates_velocity_exactly_enough():
    cfg = CorridorConfig(bearing_noise_rad=0, acc_noise=0, gyro_noise=0)
    run = run_corridor(cfg)
    # Only the IMU sample model (mean acceleration over T) differs from the truth.
    assert run.metrics["velocity_rmse_mps"] < 0.02
    assert run.metrics["collisions"] == 0
    # Thesis Fig 2.9: about 1 m/s in the 1 m wide parts.
    assert run.metrics["mean_speed_narrow_mps"] == pytest.approx(1.0, abs=0.15)


def test_corridor_geometry():
    c = CORRIDORS["thesis"]
    assert c.length == 25
    assert c.width_at(0.0) == 2 and c.width_at(7.0) == 1
    assert c.clearance(np.array([[2.0, 0.0]]))[0] == pytest.approx(1.0)
    assert c.clearance(np.array([[2.0, 1.5]]))[0] < 0  # outside the corridor
    # A wall corner hides what is behind it.
    # From the left side of the wide part, the left wall of the narrow part is hidden
    # behind the ramp between them; the wall beside the vehicle is not.
    pts = np.array([[7.0, c.centre_at(7.0) - 0.5, 0.0], [2.0, -1.0, 0.0]])
    vis = c.visible(np.array([3.9, -0.95, 0.0]), pts, 10.0)
    assert vis.tolist() == [False, True]
    with pytest.raises(ValueError, match="increasing"):
        Corridor(x=(0, 2, 1), width=(1, 1, 1), centre=(0, 0, 0))
