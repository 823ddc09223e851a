"""Analytic trajectories: derivatives against finite differences, gyro and accelerometer
against the pose's own rate of change."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.geometry import GRAVITY_M_S2, euler_zyx_to_rotation
from mavcore.synth import PRESETS, MinJerkStep, Sine
from scipy.spatial.transform import Rotation

H = 1e-4  # finite-difference step, s


def test_signal_derivatives_match_finite_differences() -> None:
    signal = 0.3 + MinJerkStep(0.0, 1.0, 1.0, 4.0) * Sine(0.5, 0.2, 0.3) + Sine(0.1, 0.7)
    # Off the step's ends, where the minimum-jerk profile's jerk jumps.
    t = np.linspace(0.0, 6.0, 301) + 0.007
    for order in range(3):
        numeric = (signal(t + H, order) - signal(t - H, order)) / (2 * H)
        np.testing.assert_allclose(signal(t, order + 1), numeric, atol=1e-5)
    step = MinJerkStep(2.0, 5.0, 1.0, 3.0)
    np.testing.assert_allclose(step([0.0, 1.0, 2.0, 3.0, 9.0]), [2.0, 2.0, 3.5, 5.0, 5.0])
    np.testing.assert_allclose(step([1.0, 3.0], 1), 0.0)
    with pytest.raises(ValueError, match="order"):
        signal(t, 4)
    with pytest.raises(ValueError, match="t1 > t0"):
        MinJerkStep(0.0, 1.0, 2.0, 2.0)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_gyro_and_accelerometer_are_the_pose_derivatives(name: str) -> None:
    for traj in PRESETS[name].make_trajectories():
        t = np.linspace(0.2, 20.0, 97)
        R = traj.rotations(t)
        # Batched rotations agree with the shared geometry helper.
        e = traj.euler(t[:3])
        np.testing.assert_allclose(R[:3], [euler_zyx_to_rotation(*row) for row in e], atol=1e-12)
        # Body rate: R(t)^T R(t + h) = Exp(omega h) to second order (central difference).
        rel = np.einsum("nji,njk->nik", traj.rotations(t - H), traj.rotations(t + H))
        omega_fd = Rotation.from_matrix(rel).as_rotvec() / (2 * H)
        np.testing.assert_allclose(traj.angular_velocity_body(t), omega_fd, atol=1e-6)
        # Specific force: R^T (p'' + g e_z).
        p = traj.positions
        acc_fd = (p(t + H) - 2 * p(t) + p(t - H)) / H**2
        acc_fd[:, 2] += GRAVITY_M_S2
        expected = np.einsum("nji,nj->ni", R, acc_fd)
        np.testing.assert_allclose(traj.specific_force_body(t), expected, atol=2e-4)
