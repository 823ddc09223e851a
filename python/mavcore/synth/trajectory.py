"""Smooth analytic trajectories: every coordinate is a closed-form function of time, so
velocity, acceleration and angular rate are exact derivatives, not finite differences.

A :class:`Signal` is built from constants, sinusoids and minimum-jerk steps with ``+``
and ``*``; a :class:`RigidTrajectory` combines three position signals and three ZYX
Euler angles (yaw-pitch-roll, the matrix of thesis 4.1) of the body (IMU) frame.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from math import comb

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore.geometry import GRAVITY_M_S2
from mavcore.io.trajectory import Trajectory

MAX_ORDER = 3  # value, velocity, acceleration, jerk


class Signal(ABC):
    """A scalar function of time with exact derivatives up to order :data:`MAX_ORDER`."""

    def __call__(self, t: ArrayLike, order: int = 0) -> NDArray[np.float64]:
        if not 0 <= order <= MAX_ORDER:
            raise ValueError(f"derivative order must be in 0..{MAX_ORDER}, got {order}")
        return self._eval(np.asarray(t, dtype=float), order)

    @abstractmethod
    def _eval(self, t: NDArray, order: int) -> NDArray:
        """The ``order``-th derivative at times ``t`` (each signal kind defines it)."""

    def __add__(self, other: Signal | float) -> Signal:
        return Sum(self, _as_signal(other))

    __radd__ = __add__

    def __mul__(self, other: Signal | float) -> Signal:
        return Product(self, _as_signal(other))

    __rmul__ = __mul__


def _as_signal(x: Signal | float) -> Signal:
    return x if isinstance(x, Signal) else Const(float(x))


@dataclass(frozen=True)
class Const(Signal):
    value: float

    def _eval(self, t: NDArray, order: int) -> NDArray:
        return np.full(t.shape, self.value if order == 0 else 0.0)


@dataclass(frozen=True)
class Sine(Signal):
    """``amplitude * sin(2 pi frequency_hz t + phase)``."""

    amplitude: float
    frequency_hz: float
    phase: float = 0.0

    def _eval(self, t: NDArray, order: int) -> NDArray:
        w = 2.0 * np.pi * self.frequency_hz
        # d^k/dt^k sin(wt + p) = w^k sin(wt + p + k pi/2)
        return self.amplitude * w**order * np.sin(w * t + self.phase + order * np.pi / 2)


@dataclass(frozen=True)
class MinJerkStep(Signal):
    """From ``start`` (before ``t0``) to ``end`` (after ``t1``) along the quintic
    minimum-jerk profile 10s^3 - 15s^4 + 6s^5: zero velocity and acceleration at both ends."""

    start: float
    end: float
    t0: float
    t1: float

    def __post_init__(self) -> None:
        if self.t1 <= self.t0:
            raise ValueError(f"step needs t1 > t0, got {self.t0}, {self.t1}")

    def _eval(self, t: NDArray, order: int) -> NDArray:
        T = self.t1 - self.t0
        s = np.clip((t - self.t0) / T, 0.0, 1.0)
        inside = (t > self.t0) & (t < self.t1)
        coeffs = np.array([0.0, 0.0, 0.0, 10.0, -15.0, 6.0])
        for _ in range(order):
            coeffs = np.polynomial.polynomial.polyder(coeffs)
        value = np.polynomial.polynomial.polyval(s, coeffs) / T**order
        if order > 0:
            value = np.where(inside, value, 0.0)
        return (
            self.start + (self.end - self.start) * value
            if order == 0
            else (self.end - self.start) * value
        )


@dataclass(frozen=True)
class Sum(Signal):
    a: Signal
    b: Signal

    def _eval(self, t: NDArray, order: int) -> NDArray:
        return self.a._eval(t, order) + self.b._eval(t, order)


@dataclass(frozen=True)
class Product(Signal):
    a: Signal
    b: Signal

    def _eval(self, t: NDArray, order: int) -> NDArray:
        # General Leibniz rule: (ab)^(n) = sum_k C(n, k) a^(k) b^(n-k)
        return sum(
            comb(order, k) * self.a._eval(t, k) * self.b._eval(t, order - k)
            for k in range(order + 1)
        )


@dataclass
class RigidTrajectory:
    """Body (IMU) pose ``T_world_body(t)`` from analytic position and ZYX Euler angles,
    and the rigidly mounted camera ``T_body_cam``. World z is up (gravity -z)."""

    x: Signal
    y: Signal
    z: Signal
    roll: Signal
    pitch: Signal
    yaw: Signal
    T_body_cam: NDArray[np.float64] = field(default_factory=lambda: np.eye(4))
    duration: float = 10.0

    def positions(self, t: ArrayLike, order: int = 0) -> NDArray[np.float64]:
        """(N, 3) position (order 0), velocity (1), acceleration (2) in the world."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return np.stack([self.x(t, order), self.y(t, order), self.z(t, order)], axis=1)

    def euler(self, t: ArrayLike, order: int = 0) -> NDArray[np.float64]:
        """(N, 3) (roll, pitch, yaw) or their derivatives."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return np.stack([self.roll(t, order), self.pitch(t, order), self.yaw(t, order)], axis=1)

    def rotations(self, t: ArrayLike) -> NDArray[np.float64]:
        """(N, 3, 3) R_world_body = Rz(yaw) Ry(pitch) Rx(roll)."""
        return _zyx_batch(self.euler(t))

    def body_poses(self, t: ArrayLike) -> NDArray[np.float64]:
        """(N, 4, 4) T_world_body."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        T = np.tile(np.eye(4), (len(t), 1, 1))
        T[:, :3, :3] = self.rotations(t)
        T[:, :3, 3] = self.positions(t)
        return T

    def camera_poses(self, t: ArrayLike) -> NDArray[np.float64]:
        """(N, 4, 4) T_world_cam = T_world_body T_body_cam."""
        return self.body_poses(t) @ self.T_body_cam

    def angular_velocity_body(self, t: ArrayLike) -> NDArray[np.float64]:
        """(N, 3) body-frame angular rate (what an ideal gyro reads), rad/s.

        For R = Rz(psi) Ry(theta) Rx(phi): omega_b = [phi' - psi' sin(theta),
        theta' cos(phi) + psi' sin(phi) cos(theta), -theta' sin(phi) + psi' cos(phi) cos(theta)]."""
        e = self.euler(t)
        de = self.euler(t, 1)
        phi, theta = e[:, 0], e[:, 1]
        dphi, dtheta, dpsi = de[:, 0], de[:, 1], de[:, 2]
        return np.stack(
            [
                dphi - dpsi * np.sin(theta),
                dtheta * np.cos(phi) + dpsi * np.sin(phi) * np.cos(theta),
                -dtheta * np.sin(phi) + dpsi * np.cos(phi) * np.cos(theta),
            ],
            axis=1,
        )

    def specific_force_body(
        self, t: ArrayLike, gravity: float = GRAVITY_M_S2
    ) -> NDArray[np.float64]:
        """(N, 3) what an ideal accelerometer reads: R^T (a - g), g = (0, 0, -gravity)."""
        a = self.positions(t, 2)
        a[:, 2] += gravity
        return np.einsum("nji,nj->ni", self.rotations(t), a)

    def camera_trajectory(self, t: ArrayLike) -> Trajectory:
        """Ground truth of the camera, T_world_cam, at times ``t``."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return Trajectory(t, self.camera_poses(t))


def _zyx_batch(e: NDArray) -> NDArray:
    # Vectorized mavcore.geometry.euler_zyx_to_rotation over (N, 3) (roll, pitch, yaw).
    cr, sr = np.cos(e[:, 0]), np.sin(e[:, 0])
    cp, sp = np.cos(e[:, 1]), np.sin(e[:, 1])
    cy, sy = np.cos(e[:, 2]), np.sin(e[:, 2])
    R = np.empty((len(e), 3, 3))
    R[:, 0, 0] = cy * cp
    R[:, 0, 1] = cy * sp * sr - sy * cr
    R[:, 0, 2] = cy * sp * cr + sy * sr
    R[:, 1, 0] = sy * cp
    R[:, 1, 1] = sy * sp * sr + cy * cr
    R[:, 1, 2] = sy * sp * cr - cy * sr
    R[:, 2, 0] = -sp
    R[:, 2, 1] = cp * sr
    R[:, 2, 2] = cp * cr
    return R
