"""Attitude (2.43)-(2.46) and image-based position control (2.49)-(2.53), and a check of the
sufficient stability conditions (2.47)-(2.48) and (A.11)-(A.14).

About (2.52): with A = G + m J^-1 [-K_p e_v - K_d ė_v + v̈_d] as printed, J A - J G leaves
the term m J̇ J^-1 v̇ of (A.16) in the error dynamics, so (A.25) m ë_v = -K_p e_v - K_d ė_v + X
does not follow. The law implemented here is the one for which (A.22)-(A.25) hold:

    A = G_{1:2} + J^-1 [-K_p e_v - K_d ė_v + m_q (v̈_d - J̇ J^-1 v̇)],

i.e. gains act on m ë_v as in the appendix (K_p [N per unit of v]); ``jdot_compensation=False``
drops the J̇ term (the printed law up to the gain scale m).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore.servo.dynamics import PlanarQuadrotor
from mavcore.servo.geometry import CylinderGeometry

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ServoGains:
    """K_p, K_d of (2.52) (on m ë_v), K_R, K_Ω of (2.46). Defaults: image loop ≈ 4 rad/s,
    attitude loop ≈ 30 rad/s for the default vehicle, both close to critically damped."""

    k_p: float = 8.0
    k_d: float = 3.6
    k_r: float = 2.25
    k_omega: float = 0.135
    jdot_compensation: bool = True

    def __post_init__(self) -> None:
        if min(self.k_p, self.k_d, self.k_r, self.k_omega) <= 0:
            raise ValueError(f"all gains must be > 0, got {self}")


def attitude_errors(
    theta: float, theta_dot: float, theta_d: float, theta_dot_d: float
) -> tuple[float, float]:
    """(2.43) e_R = sin(θ - θ_d), (2.44) e_Ω = θ̇ - θ̇_d."""
    return float(np.sin(theta - theta_d)), float(theta_dot - theta_dot_d)


def configuration_error(theta: float, theta_d: float) -> float:
    """(2.45) Ψ = ½ tr(I - R_d^T R) = 1 - cos(θ - θ_d) for planar rotations."""
    return float(1.0 - np.cos(theta - theta_d))


def attitude_moment(
    gains: ServoGains,
    inertia: float,
    theta: float,
    theta_dot: float,
    theta_d: float,
    theta_dot_d: float = 0.0,
    theta_ddot_d: float = 0.0,
) -> float:
    """(2.46) M = -K_R e_R - K_Ω e_Ω + J_q θ̈_d."""
    e_r, e_w = attitude_errors(theta, theta_dot, theta_d, theta_dot_d)
    return -gains.k_r * e_r - gains.k_omega * e_w + inertia * theta_ddot_d


@dataclass
class PositionCommand:
    """Output of the IBVS law: the vector A of (2.52), commanded pitch θ_c of (2.53) and the
    thrust f = A · R e_2 of (2.51) at the pitch it was computed for."""

    A: FloatArray
    theta_c: float
    thrust: float

    def thrust_at(self, theta: float) -> float:
        """(2.51) re-evaluated at the current pitch (the attitude loop runs faster)."""
        return float(self.A[0] * np.sin(theta) + self.A[1] * np.cos(theta))


def ibvs_command(
    geometry: CylinderGeometry,
    vehicle: PlanarQuadrotor,
    gains: ServoGains,
    v: ArrayLike,
    v_dot: ArrayLike,
    v_d: ArrayLike,
    v_dot_d: ArrayLike,
    v_ddot_d: ArrayLike,
    theta: float,
) -> PositionCommand:
    """(2.49)-(2.53) from the estimated image state (v, v̇) and the desired (v_d, v̇_d, v̈_d)."""
    v = np.asarray(v, float)
    v_dot = np.asarray(v_dot, float)
    r = geometry.gamma_inv(v)
    J = geometry.jacobian(r)
    e = v - np.asarray(v_d, float)  # (2.49)
    e_dot = v_dot - np.asarray(v_dot_d, float)
    wanted = -gains.k_p * e - gains.k_d * e_dot + vehicle.mass * np.asarray(v_ddot_d, float)
    if gains.jdot_compensation:
        r_dot = np.linalg.solve(J, v_dot)  # (2.31)
        wanted -= vehicle.mass * geometry.jacobian_dot(r, r_dot) @ r_dot
    A = vehicle.gravity_force + np.linalg.solve(J, wanted)  # (2.52)
    if A[1] <= 0:
        raise ValueError(
            f"commanded force {A.tolist()} points downwards: the image error is too large"
        )
    theta_c = float(np.arctan2(A[0], A[1]))  # (2.53) R_c e_2 = A / |A|
    return PositionCommand(A, theta_c, float(A[0] * np.sin(theta) + A[1] * np.cos(theta)))


# ------------------------------------------------------------------ stability conditions
@dataclass
class Condition:
    name: str
    holds: bool
    lhs: float
    rhs: float
    meaning: str

    def __str__(self) -> str:
        mark = "holds" if self.holds else "FAILS"
        return f"{self.name:8s} {mark:5s}  {self.lhs:.4g} vs {self.rhs:.4g}  ({self.meaning})"


@dataclass
class StabilityReport:
    conditions: list[Condition]
    c1: float
    c2: float
    bounds: dict = field(default_factory=dict)

    @property
    def all_hold(self) -> bool:
        return all(c.holds for c in self.conditions)

    def __str__(self) -> str:
        head = f"c1={self.c1:.4g} c2={self.c2:.4g}; " + ", ".join(
            f"{k}={v:.4g}" for k, v in self.bounds.items()
        )
        return "\n".join([head] + [str(c) for c in self.conditions])


def _w_theta(gains: ServoGains, inertia: float, c2: float) -> FloatArray:
    """W_θ of (A.3), the attitude matrix of [65, Prop. 1] for a scalar inertia J_q."""
    return np.array(
        [
            [c2 * gains.k_r / inertia, -c2 * gains.k_omega / (2 * inertia)],
            [-c2 * gains.k_omega / (2 * inertia), gains.k_omega - c2],
        ]
    )


def stability_conditions(
    geometry: CylinderGeometry,
    vehicle: PlanarQuadrotor,
    gains: ServoGains,
    v_d_derivs: ArrayLike,
    e_v0: ArrayLike,
    attitude_error0: float = 0.0,
    rate_error0: float = 0.0,
    c1: float | None = None,
    c2: float | None = None,
) -> StabilityReport:
    """Which of the sufficient conditions hold along a desired trajectory.

    ``v_d_derivs`` (N, ≥3, 2) samples v_d, v̇_d, v̈_d; γ1, γ2 bound |J|, |J^-1| over it.
    Constants are those of A.1.2 (K'_p, K'_d with the gain scale of the law above), with
    (A.6) read as |G| + m|J^-1||v̈_d| + |J^-1||v̇_d| and (A.14) read as
    dist(v_d, V^c) > |e_v(0)| (the initial error must stay inside V; the printed '<' is
    reversed). α bounds |e_R| from the initial attitude error as
    in [65]: α = sqrt(Ψ0 (2 - Ψ0)). When c1/c2 are not given, a grid search looks for a pair
    that satisfies (A.11), W_v > 0 and (A.12)."""
    vd = np.asarray(v_d_derivs, float)
    r = geometry.gamma_inv(vd[:, 0])
    J = geometry.jacobian(r)
    gamma1 = float(np.max(np.linalg.norm(J, ord=2, axis=(1, 2))))
    gamma2 = float(np.max(np.linalg.norm(np.linalg.inv(J), ord=2, axis=(1, 2))))
    vdot_max = float(np.max(np.linalg.norm(vd[:, 1], axis=1)))
    vddot_max = float(np.max(np.linalg.norm(vd[:, 2], axis=1)))
    m, Jq = vehicle.mass, vehicle.inertia
    psi0 = 1.0 - np.cos(attitude_error0)
    alpha = float(np.sqrt(max(psi0 * (2.0 - psi0), 0.0)))
    # (A.4)-(A.5) bound |J| |A(e_v, ė_v) - A(0, 0)| for the law as printed, whose gains sit
    # inside m J^-1; here they act on m ë_v (A = G + J^-1 [-K_p e_v - K_d ė_v + ...]), so the
    # m of the printed constants is already in K_p, K_d.
    Kp_ = gamma1 * gamma2 * gains.k_p  # (A.4)
    Kd_ = gamma1 * (gamma2 * gains.k_d + gamma2)  # (A.5)
    B = gamma1 * (
        np.linalg.norm(vehicle.gravity_force) + m * gamma2 * vddot_max + gamma2 * vdot_max
    )  # (A.6)

    def matrices(c1_: float, c2_: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        Wv1 = np.array(
            [
                [c1_ * gains.k_p / m, c1_ * gains.k_d / (2 * m)],
                [c1_ * gains.k_d / (2 * m), gains.k_d - c1_],
            ]
        )  # (A.8)
        off = 0.5 * alpha * (c1_ / m * Kd_ + Kp_)
        Wv2 = np.array([[c1_ * alpha * Kp_ / m, off], [off, alpha * Kd_]])  # (A.9)
        Wvt = np.array([[c1_ * B / m, 0.0], [B, 0.0]])  # (A.8)
        return Wv1 - Wv2, Wvt, _w_theta(gains, Jq, c2_)  # (A.10)

    def margins(c1_: float, c2_: float) -> tuple[float, float, float, float]:
        Wv, Wvt, Wt = matrices(c1_, c2_)
        lv = float(np.linalg.eigvalsh(Wv).min())
        lt = float(np.linalg.eigvalsh(Wt).min())
        rhs12 = 4 * np.linalg.norm(Wvt, 2) ** 2 / lv if lv > 0 else np.inf
        return lv, lt, float(rhs12), gains.k_p - c1_**2 / m

    if c1 is None or c2 is None:
        best, best_score = (1e-3 * np.sqrt(gains.k_p * m), 1e-3 * np.sqrt(gains.k_r * Jq)), -np.inf
        for a in np.geomspace(1e-4, 0.99, 60) * np.sqrt(gains.k_p * m):
            for b in np.geomspace(1e-4, 0.99, 60) * min(np.sqrt(gains.k_r * Jq), gains.k_omega):
                lv, lt, rhs12, a11 = margins(a, b)
                score = min(lt - rhs12, a11, lv) if np.isfinite(rhs12) else -np.inf
                if score > best_score:
                    best, best_score = (a, b), score
        c1 = best[0] if c1 is None else c1
        c2 = best[1] if c2 is None else c2
    lv, lt, rhs12, _ = margins(c1, c2)
    e0 = float(np.linalg.norm(e_v0))
    dist = _distance_to_boundary(geometry, vd[:, 0])
    conds = [
        Condition("(2.47)", psi0 < 2, psi0, 2.0, "initial attitude configuration error Ψ(0) < 2"),
        Condition(
            "(2.48)",
            rate_error0**2 < 2 / Jq * gains.k_r * (2 - psi0),
            rate_error0**2,
            2 / Jq * gains.k_r * (2 - psi0),
            "initial rate error |e_Ω(0)|^2 bound",
        ),
        Condition("(A.11)", gains.k_p > c1**2 / m, gains.k_p, c1**2 / m, "K_p > c1^2 / m"),
        Condition("W_v>0", lv > 0, lv, 0.0, "λmin(W_v) > 0, needed by (A.12)"),
        Condition("(A.12)", lt > rhs12, lt, rhs12, "λmin(W_θ) > 4 |W_vθ|^2 / λmin(W_v)"),
        Condition(
            "(A.13)",
            alpha < 1 / (m * gamma1 * gamma2),
            alpha,
            1 / (m * gamma1 * gamma2),
            "α < 1 / (m γ1 γ2)",
        ),
        Condition("(A.14)", dist > e0, dist, e0, "dist(v_d, V^c) > |e_v(0)|"),
    ]
    bounds = {
        "gamma1": gamma1,
        "gamma2": gamma2,
        "alpha": alpha,
        "Kp'": float(Kp_),
        "Kd'": float(Kd_),
        "B": float(B),
        "dist_Vc": dist,
    }
    return StabilityReport(conds, float(c1), float(c2), bounds)


def _distance_to_boundary(geometry: CylinderGeometry, v_d: FloatArray, n: int = 2000) -> float:
    """Smallest distance from samples of v_d to Γ(∂S): the arcs |r| = 2R_t and |r| = B_r
    above z = R_t (the line z = R_t maps to infinity)."""
    R, Br = geometry.radius, geometry.max_range
    pts = []
    for rho in (2 * R * (1 + 1e-9), Br * (1 - 1e-9)):
        lim = np.arcsin(min(R * (1 + 1e-6) / rho, 1.0))
        ang = np.linspace(lim, np.pi - lim, n)
        pts.append(np.stack([rho * np.cos(ang), rho * np.sin(ang)], axis=1))
    P = np.vstack(pts)
    P = P[geometry.in_valid_set(P)]
    edge = geometry.gamma(P)
    d = np.linalg.norm(v_d[:, None, :] - edge[None, :, :], axis=-1)
    return float(d.min())


__all__ = [
    "ServoGains",
    "PositionCommand",
    "attitude_errors",
    "configuration_error",
    "attitude_moment",
    "ibvs_command",
    "Condition",
    "StabilityReport",
    "stability_conditions",
]
