"""Planar quadrotor dynamics in the x-z plane (2.30) and in the image plane (2.33)-(2.34)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore.geometry import GRAVITY_M_S2
from mavcore.servo.geometry import CylinderGeometry, pitch_rotation

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PlanarQuadrotor:
    """Mass m_q [kg], pitch inertia J_q [kg m^2] and gravity g [m/s^2] of the planar model.

    Defaults are those of a small (Hummingbird-class) quadrotor with a gripper."""

    mass: float = 0.5
    inertia: float = 2.5e-3
    gravity: float = GRAVITY_M_S2

    def __post_init__(self) -> None:
        if not (self.mass > 0 and self.inertia > 0 and self.gravity > 0):
            raise ValueError(f"mass, inertia and gravity must be > 0, got {self}")

    @property
    def gravity_force(self) -> FloatArray:
        """G_{1:2} of (2.30): the weight in (x, z), so that m r̈ = f R e_2 - G_{1:2}."""
        return np.array([0.0, self.mass * self.gravity])

    def cartesian_acceleration(self, theta: ArrayLike, thrust: ArrayLike) -> FloatArray:
        """(2.30) translational part: r̈_q = (f R(θ) e_2 - G_{1:2}) / m_q."""
        th = np.asarray(theta, float)
        f = np.asarray(thrust, float)
        force = np.stack([f * np.sin(th), f * np.cos(th)], axis=-1)
        return (force - self.gravity_force) / self.mass

    def pitch_acceleration(self, moment: ArrayLike) -> FloatArray:
        """(2.34) θ̈ = M / J_q."""
        return np.asarray(moment, float) / self.inertia

    def image_acceleration(
        self, geometry: CylinderGeometry, v: ArrayLike, vdot: ArrayLike, theta: float, thrust: float
    ) -> FloatArray:
        """(2.33) v̈ = J (f R e_2 - G_{1:2}) / m + J̇ J^-1 v̇, everything from (v, v̇)."""
        r = geometry.gamma_inv(v)
        J = geometry.jacobian(r)
        rdot = np.linalg.solve(J, np.asarray(vdot, float))  # (2.31)
        Jdot = geometry.jacobian_dot(r, rdot)
        force = thrust * pitch_rotation(theta)[:, 1] - self.gravity_force
        return J @ force / self.mass + Jdot @ rdot

    def derivative(self, state: ArrayLike, thrust: float, moment: float) -> FloatArray:
        """Time derivative of the state (x, z, θ, ẋ, ż, θ̇) under inputs (f, M)."""
        s = np.asarray(state, float)
        acc = self.cartesian_acceleration(s[2], thrust)
        return np.array([s[3], s[4], s[5], acc[0], acc[1], self.pitch_acceleration(moment)])


__all__ = ["PlanarQuadrotor"]
