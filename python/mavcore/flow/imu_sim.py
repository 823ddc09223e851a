"""Sampled rigid-body motion with the IMU model assumed by (2.6)-(2.12): world acceleration
and body angular rate held constant over each IMU period ``T``, so that the closed-form
velocity solver is exact on noise-free samples."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

FloatArray = NDArray[np.float64]


@dataclass
class ImuTrajectory:
    """Samples ``j = 0..n`` at ``t_j = j T``: position ``p`` and velocity ``v`` (world),
    ``R_world_body``; ``acc`` / ``gyro`` (body frame, gravity-free) for the interval
    ``[t_j, t_{j+1}]`` (the last row repeats the previous one)."""

    T: float
    t: FloatArray
    p: FloatArray
    v: FloatArray
    R: FloatArray
    acc: FloatArray
    gyro: FloatArray

    def velocity_body(self, j: int) -> FloatArray:
        """True velocity at sample j in the body frame j (the estimator's ``v_k``)."""
        return self.R[j].T @ self.v[j]

    def bearings(self, j: int, points_world: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Unit feature vectors (2.2) of world points in body frame j and their distances."""
        rel = (np.asarray(points_world) - self.p[j]) @ self.R[j]
        d = np.linalg.norm(rel, axis=1)
        return rel / d[:, None], d


def simulate_imu_trajectory(
    duration: float,
    T: float,
    accel_world: Callable[[float], NDArray],
    omega_body: Callable[[float], NDArray],
    p0: NDArray | None = None,
    v0: NDArray | None = None,
    R0: NDArray | None = None,
) -> ImuTrajectory:
    """Integrate exactly the sample-and-hold motion given the world acceleration and body
    rate functions (evaluated at the start of each period)."""
    n = int(round(duration / T))
    t = np.arange(n + 1, dtype=np.float64) * T
    p = np.zeros((n + 1, 3))
    v = np.zeros((n + 1, 3))
    R = np.zeros((n + 1, 3, 3))
    acc = np.zeros((n + 1, 3))
    gyro = np.zeros((n + 1, 3))
    p[0] = np.zeros(3) if p0 is None else p0
    v[0] = np.zeros(3) if v0 is None else v0
    R[0] = np.eye(3) if R0 is None else R0
    for j in range(n):
        A = np.asarray(accel_world(t[j]), dtype=float)
        w = np.asarray(omega_body(t[j]), dtype=float)
        # (2.6)-(2.7) in the world frame; attitude kinematics of (1.1) with constant rate.
        p[j + 1] = p[j] + v[j] * T + 0.5 * A * T**2
        v[j + 1] = v[j] + A * T
        R[j + 1] = R[j] @ Rotation.from_rotvec(w * T).as_matrix()
        acc[j] = R[j].T @ A
        gyro[j] = w
    acc[n] = acc[n - 1]
    gyro[n] = gyro[n - 1]
    return ImuTrajectory(T, t, p, v, R, acc, gyro)


def smooth_test_motion(
    seed: int = 0,
) -> tuple[Callable[[float], NDArray], Callable[[float], NDArray]]:
    """Sum-of-sines acceleration (about 1 m/s^2) and body rate (about 0.3 rad/s) with
    random phases: an excited, MAV-like motion for the velocity experiments."""
    rng = np.random.default_rng(seed)
    amp_a = rng.uniform(0.5, 1.2, (3, 2))
    f_a = rng.uniform(0.1, 0.6, (3, 2))
    ph_a = rng.uniform(0, 2 * np.pi, (3, 2))
    amp_w = rng.uniform(0.1, 0.3, (3, 2))
    f_w = rng.uniform(0.05, 0.3, (3, 2))
    ph_w = rng.uniform(0, 2 * np.pi, (3, 2))

    def accel(t: float) -> NDArray:
        return np.sum(amp_a * np.sin(2 * np.pi * f_a * t + ph_a), axis=1)

    def omega(t: float) -> NDArray:
        return np.sum(amp_w * np.sin(2 * np.pi * f_w * t + ph_w), axis=1)

    return accel, omega
