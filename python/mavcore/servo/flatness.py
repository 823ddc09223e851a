"""Differential flatness with the image coordinates as flat outputs (2.35)-(2.41)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore.servo import jets
from mavcore.servo.dynamics import PlanarQuadrotor
from mavcore.servo.geometry import CylinderGeometry

FloatArray = NDArray[np.float64]


@dataclass
class FlatState:
    """State and inputs recovered from v and its first four derivatives (arrays over samples)."""

    r: FloatArray  # (N, 2) position r_q
    rdot: FloatArray  # (N, 2)
    racc: FloatArray  # (N, 2)
    force: FloatArray  # (N, 2) F_{1:2} of (2.36)
    thrust: FloatArray  # (N,) f of (2.37)
    thrust_dot: FloatArray  # (N,) ḟ of (2.38)
    theta: FloatArray  # (N,) θ of (2.37)
    theta_dot: FloatArray  # (N,) θ̇ of (2.39)
    theta_ddot: FloatArray  # (N,) θ̈ of (2.40)
    moment: FloatArray  # (N,) M of (2.41)


def cartesian_jet(geometry: CylinderGeometry, v_derivs: ArrayLike) -> FloatArray:
    """Derivatives (N, K+1, 2) of r_q = Γ^-1(v) from those of v, (N, K+1, 2), exactly.

    Uses the bisector form of Γ^-1 (see :meth:`CylinderGeometry.gamma_inv`) on jets."""
    vd = np.asarray(v_derivs, dtype=float)
    if vd.ndim != 3 or vd.shape[-1] != 2:
        raise ValueError(f"v derivatives must have shape (N, K+1, 2), got {vd.shape}")
    geometry.gamma_inv(vd[:, 0])  # raises outside V
    vj = jets.from_derivatives(np.swapaxes(vd, 1, 2))  # (N, 2, K+1)
    phi1 = jets.atan(vj[:, 0] / geometry.focal)
    phi2 = jets.atan(vj[:, 1] / geometry.focal)
    s_half, _ = jets.sincos(0.5 * (phi1 - phi2))
    s_c, c_c = jets.sincos(0.5 * (phi1 + phi2))
    one = np.zeros_like(s_half)
    one[:, 0] = geometry.radius
    rho = jets.div(one, s_half)
    r = np.stack([jets.mul(rho, s_c), jets.mul(rho, c_c)], axis=1)
    return np.swapaxes(jets.to_derivatives(r), 1, 2)


def flat_to_inputs(
    geometry: CylinderGeometry, vehicle: PlanarQuadrotor, v_derivs: ArrayLike
) -> FlatState:
    """State and inputs (f, θ, θ̇, M) from v, v̇, v̈, v^(3), v^(4): array (N, 5, 2).

    (2.36) F = m r̈ + G with r̈ = J^-1 (v̈ - J̇ J^-1 v̇) (2.32); (2.37) f = |F|, θ = arctan(F_1/F_2);
    (2.38)-(2.41) from Ḟ = m r^(3) and F̈ = m r^(4)."""
    vd = np.asarray(v_derivs, dtype=float)
    if vd.ndim == 2:
        vd = vd[None]
    if vd.shape[1:] != (5, 2):
        raise ValueError(
            f"flatness needs v and its first 4 derivatives, shape (N, 5, 2), got {vd.shape}"
        )
    rj = cartesian_jet(geometry, vd)
    m = vehicle.mass
    F = m * rj[:, 2] + vehicle.gravity_force  # (2.36)
    Fd = m * rj[:, 3]
    Fdd = m * rj[:, 4]
    f = np.linalg.norm(F, axis=-1)
    theta = np.arctan2(F[:, 0], F[:, 1])  # (2.37), F_2 > 0 in normal flight
    c, s = np.cos(theta), np.sin(theta)
    Re1 = np.stack([c, -s], axis=-1)  # R e_1
    Re2 = np.stack([s, c], axis=-1)  # R e_2
    fdot = np.sum(Re2 * Fd, axis=-1)  # (2.38)
    thetadot = np.sum(Re1 * Fd, axis=-1) / f  # (2.39)
    thetaddot = (np.sum(Re1 * Fdd, axis=-1) - 2 * fdot * thetadot) / f  # (2.40)
    return FlatState(
        r=rj[:, 0],
        rdot=rj[:, 1],
        racc=rj[:, 2],
        force=F,
        thrust=f,
        thrust_dot=fdot,
        theta=theta,
        theta_dot=thetadot,
        theta_ddot=thetaddot,
        moment=vehicle.inertia * thetaddot,  # (2.41)
    )


def image_jet(geometry: CylinderGeometry, r_derivs: ArrayLike) -> FloatArray:
    """Derivatives (N, K+1, 2) of v = Γ(r_q) from those of r_q (N, K+1, 2), exactly, by (2.28)."""
    rd = np.asarray(r_derivs, dtype=float)
    geometry.check_valid(rd[:, 0])
    rj = jets.from_derivatives(np.swapaxes(rd, 1, 2))
    x, z = rj[:, 0], rj[:, 1]
    R2 = np.zeros_like(x)
    R2[:, 0] = geometry.radius**2
    Rq = geometry.radius * jets.sqrt(jets.mul(x, x) + jets.mul(z, z) - R2)
    D = jets.mul(z, z) - R2
    xz = jets.mul(x, z)
    v = geometry.focal * np.stack([jets.div(xz + Rq, D), jets.div(xz - Rq, D)], axis=1)
    return np.swapaxes(jets.to_derivatives(v), 1, 2)


__all__ = ["FlatState", "flat_to_inputs", "cartesian_jet", "image_jet"]
