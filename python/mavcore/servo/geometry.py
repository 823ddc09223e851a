"""Image-plane geometry of a horizontal cylinder seen by a downward camera (thesis 2.4.1).

Planar model in the vertical x-z plane: the cylinder of radius ``R_t`` lies at the
origin with its axis along y, the quadrotor (and its camera) is at ``r_q = (x_q, z_q)``
with z up. The level virtual camera looks straight down; its image axis points along
world -x, so a point ``r`` has the virtual calibrated coordinate

    v = f_x (x_q - x) / (z_q - z).

With this convention the projections of the two tangent points (2.26) are exactly
the closed form (2.28) (see ``tests/servo/test_geometry.py``): v_1 belongs to the
tangent point ``r_q R_t^2/|r_q|^2 + (-z_q, x_q) ...`` with the ``+`` sign and v_1 > v_2.

All functions accept one point ``(2,)`` or a stack ``(N, 2)`` and return the same
leading shape.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


class OutsideValidSetError(ValueError):
    """A quadrotor position (or image coordinates) outside the valid set S (or V = Γ(S))."""


@dataclass(frozen=True)
class CylinderGeometry:
    """Target radius ``R_t`` [m], workspace bound ``B_r`` [m] and focal length ``f_x``
    of the (calibrated, so 1 by default) virtual image plane. S = {2 R_t <= |r_q| <= B_r,
    z_q > R_t}."""

    radius: float = 0.05
    max_range: float = 3.0
    focal: float = 1.0

    def __post_init__(self) -> None:
        if not self.radius > 0:
            raise ValueError(f"cylinder radius must be > 0, got {self.radius}")
        if not self.max_range > 2 * self.radius:
            raise ValueError(
                f"max_range B_r must exceed 2 R_t = {2 * self.radius}, got {self.max_range}"
            )
        if not self.focal > 0:
            raise ValueError(f"focal length must be > 0, got {self.focal}")

    # ---------------------------------------------------------------- valid set S
    def in_valid_set(self, r_q: ArrayLike) -> NDArray[np.bool_]:
        """True where r_q lies in S (2 R_t <= |r_q| <= B_r and z_q > R_t)."""
        r = np.asarray(r_q, dtype=float)
        rho = np.linalg.norm(r, axis=-1)
        return (rho >= 2 * self.radius) & (rho <= self.max_range) & (r[..., 1] > self.radius)

    def check_valid(self, r_q: ArrayLike) -> FloatArray:
        """r_q as a float array; raises :class:`OutsideValidSetError` naming the first bad point."""
        r = _as_points(r_q, "r_q")
        ok = self.in_valid_set(r)
        if not np.all(ok):
            flat = r.reshape(-1, 2)
            i = int(np.flatnonzero(~ok.reshape(-1))[0])
            x, z = flat[i]
            raise OutsideValidSetError(
                f"quadrotor position (x={x:.4g}, z={z:.4g}) m (index {i}) is outside the valid set "
                f"S = {{{2 * self.radius:.4g} <= |r_q| <= {self.max_range:.4g}, "
                f"z_q > {self.radius:.4g}}}"
                f" (|r_q| = {np.hypot(x, z):.4g})"
            )
        return r

    # ---------------------------------------------------------------- (2.26) tangent points
    def tangent_points(self, r_q: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """(2.26): the two points of the circle whose rays from r_q are tangent to it,
        ordered as (r_t1, r_t2) so that Γ gives v_1 > v_2."""
        r = self.check_valid(r_q)
        R2 = self.radius**2
        rho2 = np.sum(r * r, axis=-1, keepdims=True)
        root = np.sqrt(rho2 / R2 - 1.0)
        perp = np.stack([-r[..., 1], r[..., 0]], axis=-1)
        scale = R2 / rho2
        return scale * (r + perp * root), scale * (r - perp * root)

    def project(self, r_q: ArrayLike, points: ArrayLike) -> FloatArray:
        """Virtual (level) image coordinate of world points seen from r_q:
        v = f_x (x_q - x) / (z_q - z)."""
        r = np.asarray(r_q, dtype=float)
        p = np.asarray(points, dtype=float)
        return self.focal * (r[..., 0] - p[..., 0]) / (r[..., 1] - p[..., 1])

    # ---------------------------------------------------------------- (2.28) Γ and Γ^-1
    def gamma(self, r_q: ArrayLike) -> FloatArray:
        """(2.28) v = Γ(r_q): virtual image coordinates (v_1, v_2) of the cylinder edges."""
        r = self.check_valid(r_q)
        x, z = r[..., 0], r[..., 1]
        R = self.radius
        Rq = R * np.sqrt(x * x + z * z - R * R)  # R_t^2 sqrt(|r|^2/R_t^2 - 1)
        D = z * z - R * R
        return self.focal / D[..., None] * np.stack([x * z + Rq, x * z - Rq], axis=-1)

    def gamma_inv(self, v: ArrayLike) -> FloatArray:
        """Γ^-1: the position r_q that sees the edges at v = (v_1, v_2).

        The rays at angles φ_i = arctan(v_i / f_x) from the down axis are both tangent to
        the cylinder, so its centre lies on their bisector φ_c at range R_t / sin(Δφ/2).
        Raises :class:`OutsideValidSetError` when v is not in V = Γ(S)."""
        vv = _as_points(v, "v")
        phi1 = np.arctan(vv[..., 0] / self.focal)
        phi2 = np.arctan(vv[..., 1] / self.focal)
        half = 0.5 * (phi1 - phi2)
        if np.any(half <= 0):
            i = int(np.flatnonzero((half <= 0).reshape(-1))[0])
            raise OutsideValidSetError(
                f"image coordinates {vv.reshape(-1, 2)[i].tolist()} (index {i}) are not in V: "
                "need v_1 > v_2 (the edges of a cylinder below the camera)"
            )
        centre = 0.5 * (phi1 + phi2)
        rho = self.radius / np.sin(half)
        # A direction at angle φ from the down axis, positive towards world -x, is
        # -(sin φ, cos φ); the camera sits at the opposite end of the ray to the centre.
        r = rho[..., None] * np.stack([np.sin(centre), np.cos(centre)], axis=-1)
        try:
            self.check_valid(r)
        except OutsideValidSetError as exc:
            raise OutsideValidSetError(f"image coordinates map outside S: {exc}") from None
        return r

    # ---------------------------------------------------------------- (2.29) J and J̇
    def _derivatives(self, r_q: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """First (…, 2, 2) and second (…, 2, 2, 2) partial derivatives of Γ at r_q."""
        r = self.check_valid(r_q)
        x, z = r[..., 0], r[..., 1]
        R = self.radius
        q = np.sqrt(x * x + z * z - R * R)
        D = z * z - R * R
        q3 = q**3
        jac = np.empty(r.shape[:-1] + (2, 2))
        hess = np.empty(r.shape[:-1] + (2, 2, 2))
        for i, sign in enumerate((1.0, -1.0)):
            # Γ_i = f N / D with N = x z ± R q (the row i of (2.28)).
            N = x * z + sign * R * q
            Nx = z + sign * R * x / q
            Nz = x + sign * R * z / q
            Nxx = sign * R * D / q3
            Nzz = sign * R * (x * x - R * R) / q3
            Nxz = 1.0 - sign * R * x * z / q3
            jac[..., i, 0] = Nx / D
            jac[..., i, 1] = Nz / D - 2 * z * N / D**2
            hess[..., i, 0, 0] = Nxx / D
            hess[..., i, 0, 1] = hess[..., i, 1, 0] = Nxz / D - 2 * z * Nx / D**2
            hess[..., i, 1, 1] = Nzz / D - 4 * z * Nz / D**2 - 2 * N / D**2 + 8 * z * z * N / D**3
        return self.focal * jac, self.focal * hess

    def jacobian(self, r_q: ArrayLike) -> FloatArray:
        """(2.29) image Jacobian J = ∂Γ/∂r_q, shape (…, 2, 2): v̇ = J ṙ_q."""
        return self._derivatives(r_q)[0]

    def jacobian_dot(self, r_q: ArrayLike, rdot_q: ArrayLike) -> FloatArray:
        """J̇ = Σ_k ∂J/∂r_k ṙ_k along a motion with velocity ṙ_q, shape (…, 2, 2)."""
        _, hess = self._derivatives(r_q)
        rd = np.asarray(rdot_q, dtype=float)
        return np.einsum("...ijk,...k->...ij", hess, rd)

    def image_state(self, r_q: ArrayLike, rdot_q: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """(v, v̇) of a position and velocity."""
        return self.gamma(r_q), np.einsum(
            "...ij,...j->...i", self.jacobian(r_q), np.asarray(rdot_q, float)
        )

    def cartesian_state(self, v: ArrayLike, vdot: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """(r_q, ṙ_q) from (v, v̇) through Γ^-1 and (2.31) ṙ_q = J^-1 v̇."""
        r = self.gamma_inv(v)
        return r, np.linalg.solve(self.jacobian(r), np.asarray(vdot, float)[..., None])[..., 0]


# ---------------------------------------------------------------- (2.54) measured -> virtual
def virtual_from_measured(v_measured: ArrayLike, pitch: ArrayLike) -> FloatArray:
    """(2.54) v_i = tan(arctan(v_i,m) + θ): de-rotate calibrated coordinates measured by the
    pitched camera (focal 1) onto the level virtual plane. ``pitch`` broadcasts over edges."""
    vm = np.asarray(v_measured, dtype=float)
    th = np.asarray(pitch, dtype=float)
    if th.ndim and th.shape == vm.shape[:-1]:
        th = th[..., None]
    return np.tan(np.arctan(vm) + th)


def measured_from_virtual(v: ArrayLike, pitch: ArrayLike) -> FloatArray:
    """Inverse of (2.54): what the camera pitched by θ measures, v_m = tan(arctan(v) - θ)."""
    vv = np.asarray(v, dtype=float)
    th = np.asarray(pitch, dtype=float)
    if th.ndim and th.shape == vv.shape[:-1]:
        th = th[..., None]
    return np.tan(np.arctan(vv) - th)


def pitch_rotation(theta: float) -> FloatArray:
    """R(θ) ∈ SO(2) of the planar model, body -> world in (x, z): the thrust direction is
    R e_2 = (sin θ, cos θ), so that (2.37) θ = arctan(F_1 / F_2) holds."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, s], [-s, c]])


def _as_points(a: ArrayLike, name: str) -> FloatArray:
    arr = np.asarray(a, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] != 2:
        raise ValueError(f"{name} must have shape (2,) or (N, 2), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains non-finite values")
    return arr


__all__ = [
    "CylinderGeometry",
    "OutsideValidSetError",
    "virtual_from_measured",
    "measured_from_virtual",
    "pitch_rotation",
]
