"""Point-mass quadrotor of (1.1) with the second-order actuator lag (2.22) acting on the
commanded forces (thesis 2.3: four linear, decoupled axes)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore.geometry import GRAVITY_M_S2, scipy_rotation

FloatArray = NDArray[np.float64]
GRAVITY = GRAVITY_M_S2


def attitude_from_force(
    force_world: ArrayLike, yaw: float, mass: float, g: float = GRAVITY
) -> FloatArray:
    """``R_world_body`` that produces the horizontal force with the thrust of (1.1)
    (``m x_dd = -R tau e3 + m g e3``, z down): the body z axis is along
    ``m g e3 - F``, and the yaw fixes the rest."""
    F = np.asarray(force_world, dtype=float).reshape(3)
    b3 = np.array([0.0, 0.0, mass * g]) - F
    b3 /= np.linalg.norm(b3)
    c1 = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    b2 = np.cross(b3, c1)
    b2 /= np.linalg.norm(b2)
    b1 = np.cross(b2, b3)
    return np.column_stack([b1, b2, b3])


@dataclass
class PointMassQuadrotor:
    """Per axis: ``F = L(s) u`` (2.22), ``m x_dd = F``; gravity is compensated by the
    thrust so only the commanded (horizontal) force accelerates the vehicle. Stepped with
    the exact zero-order-hold discretization at period ``T``."""

    T: float
    mass: float = 0.5
    omega: float = 15.92
    damping: float = 1.22
    yaw: float = 0.0
    position: FloatArray = field(default_factory=lambda: np.zeros(3))
    velocity: FloatArray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        w, z, m = self.omega, self.damping, self.mass
        # state [x, x_d, F, F_d], input u (commanded force)
        A = np.array(
            [[0, 1, 0, 0], [0, 0, 1 / m, 0], [0, 0, 0, 1], [0, 0, -(w**2), -2 * z * w]], float
        )
        B = np.array([[0], [0], [0], [w**2]], float)
        from scipy import signal  # seconds to import: on use, not at CLI start-up

        Ad, Bd, *_ = signal.cont2discrete((A, B, np.eye(4), np.zeros((4, 1))), self.T, method="zoh")
        self._Ad, self._Bd = Ad, Bd[:, 0]
        self.position = np.asarray(self.position, float).copy()
        self.velocity = np.asarray(self.velocity, float).copy()
        self._force = np.zeros(3)
        self._force_rate = np.zeros(3)

    @property
    def force(self) -> FloatArray:
        """Actual (lagged) force, world frame."""
        return self._force.copy()

    @property
    def attitude(self) -> FloatArray:
        return attitude_from_force(self._force, self.yaw, self.mass)

    def step(self, command: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Advance one period ``T`` with the force command held. Returns the IMU sample of
        the period: ``(gyro, acc)`` in the body frame at its start, gravity-free as the
        ideal IMU of 2.1.2, ``acc`` the mean acceleration (velocity change / T)."""
        u = np.asarray(command, dtype=float).reshape(3)
        R0 = self.attitude
        v0 = self.velocity.copy()
        state = np.stack([self.position, self.velocity, self._force, self._force_rate])  # (4, 3)
        new = self._Ad @ state + np.outer(self._Bd, u)
        self.position, self.velocity, self._force, self._force_rate = new
        R1 = self.attitude
        gyro = scipy_rotation().from_matrix(R0.T @ R1).as_rotvec() / self.T
        acc = R0.T @ ((self.velocity - v0) / self.T)
        return gyro, acc
