"""Scenario bookkeeping: the stability report sees the real initial conditions, the noise
option reaches every measurement, metrics honour their time window."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.servo import CylinderGeometry, PlanarQuadrotor, ServoGains, SimulationConfig, simulate
from mavcore.servo.minsnap import min_snap
from mavcore.servo.scenarios import ServoScenarioConfig, run_scenario
from mavcore.servo.simulation import geometric_measure

GEOM = CylinderGeometry()
VEH = PlanarQuadrotor()


@pytest.fixture(scope="module")
def hover():
    return run_scenario("hover", ServoScenarioConfig(hover_time=2.0))


def test_stability_report_uses_the_initial_attitude_error(hover):
    # The vehicle starts level while the first command asks for θ_c(0) ≠ 0 (0.1 image error):
    # α of (A.7) is |e_R(0)| = |sin(θ(0) - θ_c(0))|, not 0.
    res = hover.result
    alpha = abs(np.sin(res.theta[0] - res.theta_c[0]))
    assert alpha > 0.05
    assert hover.stability.bounds["alpha"] == pytest.approx(alpha, rel=1e-9)
    a13 = {c.name: c for c in hover.stability.conditions}["(A.13)"]
    assert a13.lhs == pytest.approx(alpha, rel=1e-9)
    assert a13.holds == (alpha < a13.rhs)


def test_vision_position_rmse_uses_the_same_window_as_the_other_metrics(hover):
    res = hover.result
    keep = res.t >= res.t[0] + 1.0
    want = np.sqrt(np.mean(np.sum((res.r_vision[keep] - res.r[keep]) ** 2, axis=1)))
    assert res.metrics(skip=1.0)["vision_position_rmse"] == pytest.approx(want, rel=1e-12)
    assert res.metrics(skip=1.0)["vision_position_rmse"] != pytest.approx(
        res.metrics()["vision_position_rmse"], rel=1e-3
    )


def test_configured_noise_is_added_to_a_custom_measurement():
    # A caller-supplied measurement (e.g. the tracker) gets the configured noise too: the run
    # equals the default noisy geometric measurement with the same seed.
    v = GEOM.gamma([0.0, 1.0])
    traj = min_snap(np.array([v, v]), [0.0, 1.0])
    cfg = SimulationConfig(noise=1e-3, seed=4)
    exact = geometric_measure(GEOM, 0.0)
    custom = simulate(GEOM, VEH, ServoGains(), traj, cfg, 0.1, measure=exact)
    default = simulate(GEOM, VEH, ServoGains(), traj, cfg, 0.1)
    clean = simulate(GEOM, VEH, ServoGains(), traj, cfg.model_copy(update={"noise": 0.0}), 0.1)
    np.testing.assert_allclose(custom.v_est, default.v_est, rtol=0, atol=1e-15)
    assert np.abs(custom.v_est - clean.v_est).max() > 1e-4
