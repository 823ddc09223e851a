"""Attitude and IBVS controllers in closed loop, and the stability-condition check."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.servo.control import (
    ServoGains,
    attitude_errors,
    attitude_moment,
    configuration_error,
    ibvs_command,
    stability_conditions,
)
from mavcore.servo.dynamics import PlanarQuadrotor
from mavcore.servo.geometry import CylinderGeometry
from mavcore.servo.minsnap import min_snap
from mavcore.servo.planning import plan_image_trajectory
from mavcore.servo.simulation import SimulationConfig, filter_for_noise, simulate

GEOM = CylinderGeometry()
VEH = PlanarQuadrotor()
GAINS = ServoGains()
SWOOP = [[-0.25, 1.6], [0.0, 0.6], [0.25, 1.6]]


def test_attitude_errors_and_moment():
    assert attitude_errors(0.3, 0.5, 0.1, 0.2) == pytest.approx((np.sin(0.2), 0.3))
    assert configuration_error(0.4, 0.4) == 0.0
    assert configuration_error(np.pi, 0.0) == pytest.approx(2.0)
    M = attitude_moment(GAINS, VEH.inertia, 0.1, 0.0, 0.0, 0.0, 2.0)
    assert M == pytest.approx(-GAINS.k_r * np.sin(0.1) + VEH.inertia * 2.0)


def test_attitude_loop_converges_exponentially():
    theta, rate, dt = 0.5, 0.0, 1e-3
    errs = []
    for _ in range(1000):
        M = attitude_moment(GAINS, VEH.inertia, theta, rate, 0.0)
        rate += dt * M / VEH.inertia
        theta += dt * rate
        errs.append(abs(theta))
    assert errs[-1] < 1e-6 * errs[0]


def test_ibvs_command_holds_hover_on_the_desired_features():
    v_d = GEOM.gamma([0.1, 1.0])
    cmd = ibvs_command(GEOM, VEH, GAINS, v_d, np.zeros(2), v_d, np.zeros(2), np.zeros(2), 0.0)
    np.testing.assert_allclose(cmd.A, VEH.gravity_force, atol=1e-12)
    assert cmd.theta_c == pytest.approx(0.0, abs=1e-12)
    assert cmd.thrust == pytest.approx(VEH.mass * VEH.gravity)


def test_ibvs_error_dynamics_are_the_designed_linear_ones():
    # With θ = θ_c (X = 0 in A.17), (2.33) under the law gives m ë = -K_p e - K_d ė (A.25).
    rng = np.random.default_rng(1)
    for _ in range(20):
        r = rng.uniform([-0.4, 0.8], [0.4, 1.8])
        rdot = rng.normal(0, 0.3, 2)
        v, vdot = GEOM.image_state(r, rdot)
        v_d, vdot_d = GEOM.image_state(r + rng.normal(0, 0.02, 2), rdot + rng.normal(0, 0.05, 2))
        vddot_d = rng.normal(0, 0.01, 2)
        cmd = ibvs_command(GEOM, VEH, GAINS, v, vdot, v_d, vdot_d, vddot_d, 0.0)
        acc = VEH.image_acceleration(GEOM, v, vdot, cmd.theta_c, cmd.thrust_at(cmd.theta_c))
        e, edot = v - v_d, vdot - vdot_d
        np.testing.assert_allclose(
            VEH.mass * (acc - vddot_d), -GAINS.k_p * e - GAINS.k_d * edot, atol=1e-9
        )


def test_closed_loop_converges_from_initial_error_of_0_1():
    # Fig 2.16: hover target with 0.1 error in each image coordinate, vision at 65 Hz.
    v_goal = GEOM.gamma([0.0, 1.0])
    traj = min_snap(np.array([v_goal, v_goal]), [0.0, 4.0])
    res = simulate(GEOM, VEH, GAINS, traj, SimulationConfig(), initial_image_error=0.1)
    assert res.converged, res.failed
    err = np.linalg.norm(res.v - res.v_d, axis=1)
    assert err[0] == pytest.approx(np.sqrt(2) * 0.1, rel=1e-6)
    assert err[-1] < 1e-3 * err[0]
    half = len(err) // 2
    assert err[half:].max() < 0.05 * err[0]


def test_swoop_tracking_with_noise_stays_bounded():
    traj = plan_image_trajectory(GEOM, VEH, SWOOP, [0.0, 2.0, 4.0])
    cfg = filter_for_noise(SimulationConfig(noise=3e-4, seed=3))  # ≈ 0.1 px at f = 320 px
    res = simulate(GEOM, VEH, GAINS, traj, cfg, initial_image_error=0.1, duration=5.0)
    assert res.converged, res.failed
    m = res.metrics(skip=1.5)
    assert m["image_rmse"] < 5e-3
    assert m["z_rmse"] < 0.02 and m["x_rmse"] < 0.02
    assert m["peak_pitch_deg"] < 30


def test_delay_margin_small_delay_converges_large_delay_does_not():
    v_goal = GEOM.gamma([0.0, 1.0])
    traj = min_snap(np.array([v_goal, v_goal]), [0.0, 3.0])
    errors = {}
    for delay in (0.02, 0.15):
        res = simulate(
            GEOM, VEH, GAINS, traj, SimulationConfig(delay=delay), initial_image_error=0.1
        )
        errors[delay] = np.linalg.norm(res.v[-1] - res.v_d[-1]) if res.converged else np.inf
    assert errors[0.02] < 1e-3
    assert errors[0.15] > 0.05  # diverged or stopped: reported, not hidden


def test_stability_report_names_each_condition():
    traj = plan_image_trajectory(GEOM, VEH, SWOOP, [0.0, 2.0, 4.0])
    d = traj.derivatives(np.linspace(0, 4, 200))
    rep = stability_conditions(GEOM, VEH, GAINS, d, e_v0=[0.01, 0.01], attitude_error0=0.01)
    names = [c.name for c in rep.conditions]
    assert names == ["(2.47)", "(2.48)", "(A.11)", "W_v>0", "(A.12)", "(A.13)", "(A.14)"]
    by = {c.name: c for c in rep.conditions}
    assert by["(2.47)"].holds and by["(A.11)"].holds
    assert by["(A.14)"].holds  # 0.014 is well inside V
    assert not stability_conditions(GEOM, VEH, GAINS, d, e_v0=[5.0, 5.0]).conditions[-1].holds
    assert (
        not stability_conditions(GEOM, VEH, GAINS, d, e_v0=[0, 0], attitude_error0=3.0)
        .conditions[5]
        .holds
    )
    assert "holds" in str(rep) or "FAILS" in str(rep)


def test_gains_must_be_positive():
    with pytest.raises(ValueError):
        ServoGains(k_p=-1)


def test_stability_constant_kp_prime_bounds_the_commanded_force():
    # (A.4): |J| |A(e_v) - A(0)| <= K'_p |e_v| for the implemented law, tight when γ1, γ2 are
    # attained at one point (a hover plan) and e_v lies along the top singular vector of J^-1.
    v_d = GEOM.gamma([0.1, 1.2])
    d = np.zeros((5, 3, 2))
    d[:, 0] = v_d
    rep = stability_conditions(GEOM, VEH, GAINS, d, e_v0=[0.0, 0.0], c1=0.1, c2=1e-4)
    J = GEOM.jacobian(GEOM.gamma_inv(v_d))
    _, _, vt = np.linalg.svd(np.linalg.inv(J))
    e = 1e-7 * vt[0]  # small: J is evaluated at v_d + e
    zero = np.zeros(2)
    a0 = ibvs_command(GEOM, VEH, GAINS, v_d, zero, v_d, zero, zero, 0.0).A
    a1 = ibvs_command(GEOM, VEH, GAINS, v_d + e, zero, v_d, zero, zero, 0.0).A
    lhs = np.linalg.norm(J, 2) * np.linalg.norm(a1 - a0)
    assert lhs <= rep.bounds["Kp'"] * np.linalg.norm(e) * (1 + 1e-9)
    assert lhs >= 0.999 * rep.bounds["Kp'"] * np.linalg.norm(e)
