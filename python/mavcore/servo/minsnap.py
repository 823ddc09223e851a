"""Minimum-snap piecewise polynomials (2.42) in the image space.

Each segment i on [t_i, t_{i+1}] is p_i(t) = Σ_k c_ik τ^k with τ = (t - t_i) / T_i
(normalised time keeps the equality system well conditioned). The cost
Σ_i ∫ |p_i^(4)(t)|^2 dt is a quadratic form in the coefficients, the waypoint, boundary
and continuity conditions are linear, so with equalities only the QP is one KKT
solve; with inequalities (visibility bounds, attitude limit) it goes to OSQP.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import factorial

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

SNAP = 4


def _falling(k: int, d: int) -> float:
    """k (k-1) ... (k-d+1): the factor of the d-th derivative of τ^k."""
    return factorial(k) / factorial(k - d) if k >= d else 0.0


def _basis_row(degree: int, order: int, tau: float, duration: float) -> FloatArray:
    """Row b with d^order p / dt^order = b · c at normalised time τ."""
    row = np.zeros(degree + 1)
    for k in range(order, degree + 1):
        row[k] = _falling(k, order) * tau ** (k - order)
    return row / duration**order


def snap_cost_matrix(degree: int, duration: float) -> FloatArray:
    """Q with ∫_0^T (p^(4))^2 dt = c^T Q c for one segment of length T."""
    Q = np.zeros((degree + 1, degree + 1))
    for j in range(SNAP, degree + 1):
        for k in range(SNAP, degree + 1):
            Q[j, k] = _falling(j, SNAP) * _falling(k, SNAP) / (j + k - 2 * SNAP + 1)
    return Q / duration ** (2 * SNAP - 1)


@dataclass
class PiecewisePolynomial:
    """Piecewise polynomial trajectory of ``dim`` outputs over ``times`` (n_seg + 1,)."""

    times: FloatArray
    coeffs: FloatArray  # (n_seg, degree + 1, dim) in normalised time
    info: dict = field(default_factory=dict)

    @property
    def degree(self) -> int:
        return self.coeffs.shape[1] - 1

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0])

    def evaluate(self, t: ArrayLike, order: int = 0) -> FloatArray:
        """d^order/dt^order of the trajectory at times t (clamped to the span): (N, dim)."""
        tt = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), self.times[0], self.times[-1])
        seg = np.clip(np.searchsorted(self.times, tt, side="right") - 1, 0, len(self.times) - 2)
        T = np.diff(self.times)[seg]
        tau = (tt - self.times[seg]) / T
        out = np.zeros((tt.size, self.coeffs.shape[2]))
        for k in range(order, self.degree + 1):
            out += (_falling(k, order) * tau ** (k - order) / T**order)[:, None] * self.coeffs[
                seg, k
            ]
        return out

    def derivatives(self, t: ArrayLike, max_order: int = SNAP) -> FloatArray:
        """(N, max_order + 1, dim): value and derivatives up to max_order."""
        return np.stack([self.evaluate(t, d) for d in range(max_order + 1)], axis=1)

    def snap_cost(self) -> float:
        """Σ_dims Σ_i ∫ |p_i^(4)|^2 dt, exactly (2.42)."""
        total = 0.0
        for i, T in enumerate(np.diff(self.times)):
            Q = snap_cost_matrix(self.degree, float(T))
            c = self.coeffs[i]
            total += float(np.einsum("kd,kl,ld->", c, Q, c))
        return total


def _validate(waypoints: ArrayLike, times: ArrayLike) -> tuple[FloatArray, FloatArray]:
    W = np.asarray(waypoints, dtype=float)
    if W.ndim == 1:
        W = W[:, None]
    t = np.asarray(times, dtype=float)
    if W.shape[0] < 2:
        raise ValueError("need at least two waypoints")
    if t.shape != (W.shape[0],):
        raise ValueError(
            f"times must have one entry per waypoint ({W.shape[0]}), got shape {t.shape}"
        )
    if np.any(np.diff(t) <= 0):
        raise ValueError(f"waypoint times must increase strictly, got {t.tolist()}")
    if not (np.all(np.isfinite(W)) and np.all(np.isfinite(t))):
        raise ValueError("waypoints and times must be finite")
    return W, t


def _boundary(derivs: ArrayLike | None, dim: int, default_orders: int, name: str) -> FloatArray:
    if derivs is None:
        return np.zeros((default_orders, dim))
    d = np.asarray(derivs, dtype=float)
    if d.ndim == 1:
        d = d[:, None]
    if d.shape[1] != dim or d.shape[0] >= 8:
        raise ValueError(f"{name} must be (k, {dim}) derivatives of orders 1..k, got {d.shape}")
    return d


def equality_constraints(
    waypoints: ArrayLike,
    times: ArrayLike,
    start_derivatives: ArrayLike | None = None,
    end_derivatives: ArrayLike | None = None,
    degree: int = 7,
    continuity: int = SNAP,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(A, b, Q) of the equality-constrained problem over all segments, per output dimension.

    Waypoint positions are imposed at both sides of each interior waypoint, derivatives
    1..``continuity`` are continuous there and otherwise free; the first and last
    waypoints get the given derivatives of orders 1..k (rest-to-rest by default, k=3)."""
    W, t = _validate(waypoints, times)
    dim = W.shape[1]
    n_seg = len(t) - 1
    start = _boundary(start_derivatives, dim, 3, "start_derivatives")
    end = _boundary(end_derivatives, dim, 3, "end_derivatives")
    if continuity < SNAP:
        raise ValueError(
            f"continuity must be at least C{SNAP} (2.41 needs v^(4)), got C{continuity}"
        )
    n = degree + 1
    rows, rhs = [], []

    def row(seg: int, order: int, tau: float) -> FloatArray:
        r = np.zeros(n_seg * n)
        r[seg * n : (seg + 1) * n] = _basis_row(degree, order, tau, t[seg + 1] - t[seg])
        return r

    for order in range(start.shape[0] + 1):
        rows.append(row(0, order, 0.0))
        rhs.append(W[0] if order == 0 else start[order - 1])
    for order in range(end.shape[0] + 1):
        rows.append(row(n_seg - 1, order, 1.0))
        rhs.append(W[-1] if order == 0 else end[order - 1])
    for i in range(1, n_seg):
        rows.append(row(i - 1, 0, 1.0))
        rhs.append(W[i])
        rows.append(row(i, 0, 0.0))
        rhs.append(W[i])
        for order in range(1, continuity + 1):
            rows.append(row(i - 1, order, 1.0) - row(i, order, 0.0))
            rhs.append(np.zeros(dim))
    A = np.array(rows)
    b = np.array(rhs)
    if A.shape[0] > A.shape[1]:
        raise ValueError(
            f"degree {degree} is too low for {A.shape[0]} conditions on {n_seg} segments: "
            "raise the degree"
        )
    Q = np.zeros((n_seg * n, n_seg * n))
    for i in range(n_seg):
        Q[i * n : (i + 1) * n, i * n : (i + 1) * n] = snap_cost_matrix(degree, t[i + 1] - t[i])
    return A, b, Q


def min_snap(
    waypoints: ArrayLike,
    times: ArrayLike,
    start_derivatives: ArrayLike | None = None,
    end_derivatives: ArrayLike | None = None,
    degree: int = 7,
    continuity: int = SNAP,
) -> PiecewisePolynomial:
    """(2.42) with equality constraints only, in closed form: one KKT solve
    [[2Q, A^T], [A, 0]] [c; λ] = [0; b] for all output dimensions at once."""
    A, b, Q = equality_constraints(
        waypoints, times, start_derivatives, end_derivatives, degree, continuity
    )
    nv, nc = Q.shape[0], A.shape[0]
    K = np.zeros((nv + nc, nv + nc))
    K[:nv, :nv] = 2 * Q
    K[:nv, nv:] = A.T
    K[nv:, :nv] = A
    rhs = np.vstack([np.zeros((nv, b.shape[1])), b])
    if np.linalg.matrix_rank(K) < K.shape[0]:
        raise ValueError(
            "the minimum-snap KKT system is singular: lower the degree or add constraints"
        )
    sol = np.linalg.solve(K, rhs)[:nv]
    n_seg = len(np.asarray(times)) - 1
    return PiecewisePolynomial(
        np.asarray(times, float), sol.reshape(n_seg, degree + 1, -1), {"solver": "kkt"}
    )


def sample_rows(traj_times: FloatArray, degree: int, t: ArrayLike, order: int) -> FloatArray:
    """Rows M (len(t), n_seg*(degree+1)) with d^order p / dt^order (t) = M c for one output."""
    tt = np.atleast_1d(np.asarray(t, dtype=float))
    n = degree + 1
    seg = np.clip(np.searchsorted(traj_times, tt, side="right") - 1, 0, len(traj_times) - 2)
    M = np.zeros((tt.size, (len(traj_times) - 1) * n))
    for j, (s, tj) in enumerate(zip(seg, tt)):
        T = traj_times[s + 1] - traj_times[s]
        M[j, s * n : (s + 1) * n] = _basis_row(degree, order, (tj - traj_times[s]) / T, T)
    return M


def solve_qp(
    A_eq: FloatArray,
    b_eq: FloatArray,
    Q: FloatArray,
    G: FloatArray,
    h: FloatArray,
    dim: int,
    warm_start: FloatArray | None = None,
) -> FloatArray:
    """min x^T blkdiag(Q) x s.t. blkdiag(A_eq) x = b_eq, G x <= h with OSQP.

    x stacks the coefficients of each output dimension; returns (nv, dim). The equalities
    are eliminated first (x = x_0 + N z with N an orthonormal null-space basis of A_eq), which
    leaves OSQP a small, well-conditioned problem in z with inequalities only. Raises
    RuntimeError when the constraints cannot be met."""
    import osqp
    import scipy.linalg
    import scipy.sparse as sp

    x0 = np.linalg.lstsq(A_eq, b_eq, rcond=None)[0]  # (nv, dim) particular solution
    N = scipy.linalg.null_space(A_eq)  # (nv, nf)
    nf = N.shape[1]
    Qz = N.T @ Q @ N
    scale = 1.0 / max(np.abs(Qz).max(), 1e-300)  # cost scaling only: same minimiser
    P = sp.csc_matrix(np.kron(np.eye(dim), 2 * scale * Qz))
    q = np.concatenate([2 * scale * N.T @ Q @ x0[:, d] for d in range(dim)])
    Gz = G @ np.kron(np.eye(dim), N)
    hz = h - G @ x0.T.reshape(-1)
    row_norm = np.linalg.norm(Gz, axis=1)
    fixed = row_norm < 1e-12 * max(row_norm.max(initial=0.0), 1.0)  # rows on fixed waypoint values
    if np.any(hz[fixed] < -1e-9):
        raise RuntimeError(
            "an inequality is violated at a fixed waypoint (e.g. a waypoint outside the "
            "visibility bound): move the waypoint or relax the limit"
        )
    Gz, hz, row_norm = Gz[~fixed], hz[~fixed], row_norm[~fixed]  # unit rows: better conditioning
    solver = osqp.OSQP()
    solver.setup(
        P=sp.triu(P, format="csc"),
        q=q,
        A=sp.csc_matrix(Gz / row_norm[:, None]),
        l=np.full(len(hz), -np.inf),
        u=hz / row_norm,
        verbose=False,
        eps_abs=1e-9,
        eps_rel=1e-9,
        max_iter=50000,
        polishing=True,
    )
    if warm_start is not None:
        z0 = np.concatenate([N.T @ (warm_start[:, d] - x0[:, d]) for d in range(dim)])
        solver.warm_start(x=z0)
    res = solver.solve(raise_error=False)  # status checked below with a clearer message
    status = str(res.info.status).lower()
    if "infeasible" in status:
        raise RuntimeError(
            f"the trajectory constraints cannot be met ({res.info.status}): allow more time"
        )
    if status != "solved" and not status.startswith("solved"):
        raise RuntimeError(f"OSQP did not solve the minimum-snap QP: {res.info.status}")
    z = res.x.reshape(dim, nf).T
    return x0 + N @ z


__all__ = [
    "PiecewisePolynomial",
    "min_snap",
    "equality_constraints",
    "snap_cost_matrix",
    "sample_rows",
    "solve_qp",
]
