"""Inertial measurements of an analytic trajectory: exact gyro and specific force from
its derivatives, plus the usual continuous-time noise model (white noise density and
bias random walk, as in Kalibr / EuRoC ``imu0/sensor.yaml``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from mavcore.config import ConfigModel
from mavcore.geometry import GRAVITY_M_S2
from mavcore.synth.trajectory import RigidTrajectory


class ImuModel(ConfigModel):
    """IMU rate and noise. Defaults: the ADIS16448 of the EuRoC MAV datasets."""

    rate_hz: float = Field(200.0, gt=0, description="sample rate, Hz")
    gyroscope_noise_density: float = Field(1.6968e-4, ge=0, description="rad/s/sqrt(Hz)")
    gyroscope_random_walk: float = Field(1.9393e-5, ge=0, description="rad/s^2/sqrt(Hz)")
    accelerometer_noise_density: float = Field(2.0e-3, ge=0, description="m/s^2/sqrt(Hz)")
    accelerometer_random_walk: float = Field(3.0e-3, ge=0, description="m/s^3/sqrt(Hz)")
    gyroscope_initial_bias: tuple[float, float, float] = Field((0.0, 0.0, 0.0), description="rad/s")
    accelerometer_initial_bias: tuple[float, float, float] = Field(
        (0.0, 0.0, 0.0), description="m/s^2"
    )
    gravity: float = Field(GRAVITY_M_S2, gt=0, description="magnitude of gravity, m/s^2")


@dataclass
class ImuSamples:
    """Body-frame IMU samples at ``times`` (seconds of the trajectory clock)."""

    times: NDArray[np.float64]
    gyro: NDArray[np.float64]  # (N, 3) rad/s
    acc: NDArray[np.float64]  # (N, 3) m/s^2, specific force (reads +g up at rest)
    gyro_bias: NDArray[np.float64]  # (N, 3) true bias included in gyro
    acc_bias: NDArray[np.float64]


def simulate_imu(
    trajectory: RigidTrajectory,
    times: NDArray[np.float64],
    model: ImuModel,
    rng: np.random.Generator | None = None,
) -> ImuSamples:
    """IMU readings at ``times``. ``rng=None`` gives the exact, noise-free readings
    (biases held at their initial values); otherwise white noise of std
    density * sqrt(rate) and biases random-walking with std walk * sqrt(dt) per step."""
    times = np.asarray(times, dtype=float)
    gyro = trajectory.angular_velocity_body(times)
    acc = trajectory.specific_force_body(times, model.gravity)
    n = len(times)
    bg = np.tile(np.asarray(model.gyroscope_initial_bias, float), (n, 1))
    ba = np.tile(np.asarray(model.accelerometer_initial_bias, float), (n, 1))
    if rng is not None:
        dt = 1.0 / model.rate_hz
        steps_g = rng.normal(0.0, model.gyroscope_random_walk * np.sqrt(dt), (n, 3))
        steps_a = rng.normal(0.0, model.accelerometer_random_walk * np.sqrt(dt), (n, 3))
        steps_g[0] = steps_a[0] = 0.0
        bg += np.cumsum(steps_g, axis=0)
        ba += np.cumsum(steps_a, axis=0)
        gyro = gyro + rng.normal(0.0, model.gyroscope_noise_density / np.sqrt(dt), (n, 3))
        acc = acc + rng.normal(0.0, model.accelerometer_noise_density / np.sqrt(dt), (n, 3))
    return ImuSamples(times, gyro + bg, acc + ba, bg, ba)
