"""Scenario bookkeeping: the stability report sees the real initial conditions, the noise
option reaches every measurement, metrics honour their time window."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.servo.scenarios import ServoScenarioConfig, run_scenario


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
