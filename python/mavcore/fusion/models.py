"""Measurement models of the fusion problem (thesis 4.1, 4.4.1) and their simulation.

- IMU (4.1)-(4.3): body-frame specific force with white Gaussian noise per axis and Euler
  angles with white Gaussian noise; the estimators rebuild the world acceleration
  ``R(phi~) a~_I - g``.
- Vision: the displacement since the previous vision frame, in the world frame, with a
  constant bias ``b_V`` and white noise whose variance grows linearly with the distance
  ``d`` to the observed target between ``sigma_V_min^2`` at ``d_min`` and ``sigma_V_max^2``
  at ``d_max`` (4.4.1).

Index convention shared by the estimators: IMU samples ``j = 0 .. M N - 1`` at
``t_j = j T_i``; vision frame ``m = 0 .. M`` at IMU index ``k = m N`` (frame 0 is the start
and has no measurement); displacement ``m = 1 .. M`` spans ``[t_{(m-1)N}, t_{mN}]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore.fusion.moments import specific_force

FloatArray = NDArray[np.float64]


@dataclass
class ImuNoise:
    """Accelerometer noise std per body axis (m/s^2) and attitude noise std (rad) (4.2)."""

    sigma_acc: FloatArray
    sigma_euler: FloatArray

    def __post_init__(self) -> None:
        self.sigma_acc = np.broadcast_to(np.asarray(self.sigma_acc, dtype=float), (3,)).copy()
        self.sigma_euler = np.broadcast_to(np.asarray(self.sigma_euler, dtype=float), (3,)).copy()
        if np.any(self.sigma_acc < 0) or np.any(self.sigma_euler < 0):
            raise ValueError("noise standard deviations must be non-negative")


@dataclass
class VisionNoise:
    """Distance-dependent visual displacement noise (4.4.1) and bias ``b_V`` (m)."""

    sigma_min: float
    sigma_max: float
    bias: FloatArray
    d_min: float
    d_max: float

    def __post_init__(self) -> None:
        self.bias = np.broadcast_to(np.asarray(self.bias, dtype=float), (3,)).copy()
        if not 0 <= self.sigma_min <= self.sigma_max:
            raise ValueError(
                f"need 0 <= sigma_min <= sigma_max, got {self.sigma_min}, {self.sigma_max}"
            )
        if not self.d_max > self.d_min:
            raise ValueError(f"need d_max > d_min, got {self.d_min}, {self.d_max}")

    def variance(self, distance: ArrayLike) -> FloatArray:
        """sigma_V^2(d), linear in d between the two ends (4.4.1); clipped outside them."""
        d = np.clip(np.asarray(distance, dtype=float), self.d_min, self.d_max)
        lo, hi = self.sigma_min**2, self.sigma_max**2
        return lo + (hi - lo) * (d - self.d_min) / (self.d_max - self.d_min)


@dataclass
class GroundTruth:
    """The true motion sampled at the IMU rate: ``position``, world ``acceleration`` and
    attitude ``euler`` (roll, pitch, yaw), arrays (K, 3) at ``t`` (K,)."""

    t: FloatArray
    position: FloatArray
    acceleration: FloatArray
    euler: FloatArray

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])


@dataclass
class Measurements:
    """Sensor data of B runs of one motion, as the estimators consume it.

    ``acc_body`` / ``euler`` (B, M N, 3): measured specific force and attitude at the IMU
    samples; ``vision`` (B, M, 3): visual displacements, NaN rows for missing frames;
    ``vision_var`` (B, M, 3): their variances; ``vision_bias`` (3,): the known bias.
    ``moment_acc_body`` / ``moment_euler``: where the acceleration-error moments are
    evaluated (default: the measured values, as a real system must; the truth can be
    given to test the recursions on their exact assumptions).
    """

    dt_imu: float
    samples_per_frame: int
    acc_body: FloatArray
    euler: FloatArray
    imu_noise: ImuNoise
    vision: FloatArray
    vision_var: FloatArray
    vision_bias: FloatArray
    moment_acc_body: FloatArray | None = None
    moment_euler: FloatArray | None = None

    def __post_init__(self) -> None:
        B, M = self.vision.shape[:2]
        K = M * self.samples_per_frame
        for name in ("acc_body", "euler"):
            arr = getattr(self, name)
            if arr.shape != (B, K, 3):
                raise ValueError(
                    f"{name} has shape {arr.shape}, expected {(B, K, 3)} for {M} frames"
                )
        for name in ("moment_acc_body", "moment_euler"):
            arr = getattr(self, name)
            if arr is not None and arr.shape not in ((B, K, 3), (1, K, 3)):
                raise ValueError(
                    f"{name} has shape {arr.shape}, expected {(B, K, 3)} or {(1, K, 3)}"
                )
        if self.vision_var.shape != (B, M, 3):
            raise ValueError(f"vision_var has shape {self.vision_var.shape}, expected {(B, M, 3)}")
        if np.any(np.isnan(self.vision[:, 0])):
            raise ValueError("the first visual displacement must be present")

    @property
    def batch(self) -> int:
        return int(self.vision.shape[0])

    @property
    def frames(self) -> int:
        return int(self.vision.shape[1])


def simulate_measurements(
    truth: GroundTruth,
    samples_per_frame: int,
    imu_noise: ImuNoise,
    vision_noise: VisionNoise,
    target: ArrayLike,
    batch: int,
    rng: np.random.Generator,
    dropout: float = 0.0,
) -> Measurements:
    """Simulate B independent runs of IMU and vision data for one true motion.

    The distance ``d`` of (4.4.1) is from the vehicle to the fixed ``target`` point at each
    vision frame. ``dropout``: probability that a visual displacement is missing (never the
    first one).
    """
    N = int(samples_per_frame)
    M = (len(truth.t) - 1) // N
    if M < 2:
        raise ValueError(f"need at least 2 vision frames, got {M} from {len(truth.t)} IMU samples")
    K = M * N
    a_body = specific_force(truth.acceleration[:K], truth.euler[:K])
    acc = a_body + rng.standard_normal((batch, K, 3)) * imu_noise.sigma_acc  # (4.3)
    euler = truth.euler[:K] + rng.standard_normal((batch, K, 3)) * imu_noise.sigma_euler  # (4.2)
    frames = truth.position[: K + 1 : N]  # (M + 1, 3)
    dist = np.linalg.norm(frames[1:] - np.asarray(target, dtype=float), axis=1)
    var = np.broadcast_to(vision_noise.variance(dist)[None, :, None], (batch, M, 3)).copy()
    vis = (
        np.diff(frames, axis=0)
        + vision_noise.bias
        + rng.standard_normal((batch, M, 3)) * np.sqrt(var)
    )
    if dropout > 0:
        missing = rng.random((batch, M)) < dropout
        missing[:, 0] = False
        vis[missing] = np.nan
    return Measurements(
        dt_imu=truth.dt,
        samples_per_frame=N,
        acc_body=acc,
        euler=euler,
        imu_noise=imu_noise,
        vision=vis,
        vision_var=var,
        vision_bias=vision_noise.bias,
        moment_acc_body=None,
        moment_euler=None,
    )
