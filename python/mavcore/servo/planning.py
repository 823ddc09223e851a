"""Image-space trajectory planning for a swoop (2.6, Fig 2.16): waypoints from Cartesian
start / pickup / finish through Γ, minimum snap in v, optional attitude and visibility
limits (a linear bound |v_i| <= tan(φ_fov - θ_max) keeps the cylinder in view whatever the
pitch within the limit, since the measured ray angle is arctan(v_i) - θ by (2.54))."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore.servo.dynamics import PlanarQuadrotor
from mavcore.servo.flatness import FlatState, flat_to_inputs
from mavcore.servo.geometry import CylinderGeometry
from mavcore.servo.minsnap import (
    PiecewisePolynomial,
    equality_constraints,
    min_snap,
    sample_rows,
    solve_qp,
)

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PlanLimits:
    """Inequality limits of the planner; None disables one."""

    max_pitch: float | None = None  # |θ| <= max_pitch [rad] (attitude limit)
    half_fov: float | None = None  # camera half field of view across the cylinder [rad]
    samples_per_segment: int = 40  # where the inequalities are imposed
    max_iterations: int = 12  # attitude-limit linearisation passes


def swoop_waypoints(
    geometry: CylinderGeometry, start: ArrayLike, pickup: ArrayLike, finish: ArrayLike
) -> FloatArray:
    """Image-space waypoints Γ(start), Γ(pickup), Γ(finish): (3, 2). Raises outside S."""
    return geometry.gamma(np.array([start, pickup, finish], dtype=float))


def plan_image_trajectory(
    geometry: CylinderGeometry,
    vehicle: PlanarQuadrotor,
    waypoints_cartesian: ArrayLike,
    times: ArrayLike,
    limits: PlanLimits | None = None,
    degree: int = 9,
) -> PiecewisePolynomial:
    """Minimum-snap trajectory in v through Γ of the Cartesian waypoints, rest to rest,
    C4 at the intermediate waypoints with their derivatives free (Fig 2.16).

    With ``limits`` the QP gets the visibility bound (linear in v) and the attitude limit;
    the latter is linear in v̈ once J and J̇ṙ are frozen along the current iterate, so it is
    re-linearised and re-solved until the flat-output pitch meets it. Degree 9 (rather than
    the 7 that suffices without limits) leaves the QP room to reshape the swoop. Raises
    RuntimeError if the limits cannot be met."""
    W = geometry.gamma(np.asarray(waypoints_cartesian, dtype=float))
    t = np.asarray(times, dtype=float)
    traj = min_snap(W, t, degree=degree)
    if limits is None or (limits.max_pitch is None and limits.half_fov is None):
        return traj
    A, b, Q = equality_constraints(W, t, degree=degree)
    nv = Q.shape[0]
    ts = np.concatenate(
        [
            np.linspace(t[i], t[i + 1], limits.samples_per_segment, endpoint=False)
            for i in range(len(t) - 1)
        ]
        + [t[-1:]]
    )
    M0 = sample_rows(t, degree, ts, 0)
    M2 = sample_rows(t, degree, ts, 2)
    Z = np.zeros_like(M0)
    rows, rhs = [], []
    if limits.half_fov is not None:
        if limits.max_pitch is not None and limits.max_pitch >= limits.half_fov:
            raise ValueError("max_pitch must be below half_fov for the cylinder to stay visible")
        bound = np.tan(limits.half_fov - (limits.max_pitch or 0.0)) * geometry.focal
        for dim in range(2):
            sel = [M0, Z] if dim == 0 else [Z, M0]
            rows += [np.hstack(sel), -np.hstack(sel)]
            rhs += [np.full(len(ts), bound)] * 2
    G_vis = np.vstack(rows) if rows else np.zeros((0, 2 * nv))
    h_vis = np.concatenate(rhs) if rhs else np.zeros(0)
    coeffs = traj.coeffs.transpose(0, 1, 2).reshape(nv, 2)
    target = limits.max_pitch
    for passes in range(1, limits.max_iterations + 1):
        traj_info_passes = passes
        G, h = G_vis, h_vis
        if target is not None:  # the attitude limit (None: none)
            G_att, h_att = _attitude_rows(geometry, vehicle, traj, ts, M2, target)
            G, h = np.vstack([G_vis, G_att]), np.concatenate([h_vis, h_att])
        coeffs = solve_qp(A, b, Q, G, h, dim=2, warm_start=coeffs)
        traj = PiecewisePolynomial(t, coeffs.reshape(len(t) - 1, degree + 1, 2), {"solver": "osqp"})
        if limits.max_pitch is None:
            break
        pitch = np.abs(flat_to_inputs(geometry, vehicle, traj.derivatives(ts)).theta).max()
        if pitch <= limits.max_pitch * (1 + 2e-3):
            break
        # The frozen J, J̇ṙ lag one pass behind. Re-linearising at the limit itself converges
        # onto it (a tightened bound would leave the plan needlessly below the limit, at a
        # higher snap cost); only if that has not settled in half the passes, tighten the
        # bound by the overshoot seen.
        if passes >= limits.max_iterations // 2 and target is not None:
            target *= limits.max_pitch / pitch
    else:
        raise RuntimeError(
            f"attitude limit {np.degrees(limits.max_pitch or 0.0):.1f} deg not met after "
            f"{limits.max_iterations} passes (peak {np.degrees(pitch):.1f} deg): allow more time"
        )
    traj.info["iterations"] = traj_info_passes
    return traj


def _attitude_rows(
    geometry: CylinderGeometry,
    vehicle: PlanarQuadrotor,
    traj: PiecewisePolynomial,
    ts: FloatArray,
    M2: FloatArray,
    max_pitch: float,
) -> tuple[FloatArray, FloatArray]:
    """|F_1| <= tan(θ_max) F_2 with F = m J^-1 (v̈ - J̇ ṙ) + G (2.36), J and J̇ṙ frozen at traj."""
    d = traj.derivatives(ts, 2)
    r = geometry.gamma_inv(d[:, 0])
    Jinv = np.linalg.inv(geometry.jacobian(r))
    rdot = np.einsum("nij,nj->ni", Jinv, d[:, 1])
    bias = np.einsum("nij,njk,nk->ni", Jinv, geometry.jacobian_dot(r, rdot), rdot)
    m, tan_max = vehicle.mass, np.tan(max_pitch)
    # F_k = m Σ_j Jinv[k, j] (M2 c_j) - m bias_k + G_k, linear in the stacked (c_x, c_y).
    F_lin = [np.hstack([m * Jinv[:, k, 0:1] * M2, m * Jinv[:, k, 1:2] * M2]) for k in range(2)]
    F_off = [-m * bias[:, k] + vehicle.gravity_force[k] for k in range(2)]
    G = np.vstack([F_lin[0] - tan_max * F_lin[1], -F_lin[0] - tan_max * F_lin[1]])
    h = np.concatenate([-(F_off[0] - tan_max * F_off[1]), -(-F_off[0] - tan_max * F_off[1])])
    return G, h


def desired_states(
    geometry: CylinderGeometry, vehicle: PlanarQuadrotor, traj: PiecewisePolynomial, t: ArrayLike
) -> tuple[FloatArray, FlatState]:
    """(v_d derivatives (N, 5, 2), flat state) of a planned trajectory at times t."""
    d = traj.derivatives(t)
    return d, flat_to_inputs(geometry, vehicle, d)


__all__ = ["PlanLimits", "swoop_waypoints", "plan_image_trajectory", "desired_states"]
