"""Pareto fusion of visual displacements with inertial displacements (thesis 4.1-4.3).

Per axis, the displacement over one vision period is the convex combination (4.4)-(4.6)

    dx(m) = (1 - beta) dx_V(m) + beta dx_a(m),

where the inertial prediction ``dx_a`` is the previous fused displacement plus the
change of displacement that the accelerometer integrates. ``beta`` minimises the
scalarised bias/variance trade-off (4.18) ``(1 - rho) P2 + rho P1^2`` and ``rho`` is the
knee of the Pareto curve (``P2 = P1^2``, (4.29)).

Inertial displacement, derived (the thesis' (4.11)-(4.13) are inconsistent)
--------------------------------------------------------------------------
With ``N`` IMU samples per vision period ``T_V = N T_i`` and ``k`` the IMU index of a
vision frame, the change of displacement between consecutive periods is a second
difference with step ``N T_i``:

    x(k) - 2 x(k-N) + x(k-2N) = int_{-h}^{h} (h - |s|) a(t_{k-N} + s) ds,   h = N T_i.

Sampling the integral at the IMU rate gives (4.13) in closed form,

    dx_a(k) = dx(k-N) + sum_{j=k-2N}^{k-1} c_j a~(j),

a fixed kernel ``c`` of ``2N`` weights. Two kernels are offered:

- ``"triangular"`` (default): ``c = T_i^2 (N - |j - (k-N)|)``, the trapezoidal rule of the
  integral, exact for accelerations linear in time (cubic positions). For ``N = 1`` it is
  the synchronous (4.10) with ``a(k-1)``, the central second difference that the error
  recursion (4.19) actually uses (printed (4.10) has ``a(k)``, a one-sample lag).
- ``"zoh"``: the thesis' Taylor step (4.11) with the acceleration held over each IMU
  period, i.e. (4.12) inserted into (4.13) with the velocity sums *subtracted* (as the
  text says) rather than added (as (4.25) prints); weights ``T_i^2 (i + 1/2)`` on the
  older period and ``T_i^2 (N - i - 1/2)`` on the newer one. Half a sample of lag.

Bias and variance recursions, derived
-------------------------------------
The error is ``w(m) = (1-beta) w_V(m) + beta (w(m-1) + sum_j c_j w_a(j))`` (4.24). The
older half of the kernel re-uses the accelerations that entered ``w(m-1)`` through the
newer half of the previous kernel, so ``w(m-1)`` and this step's acceleration noise are
*correlated* (the thesis' independence claim before (4.27) is false for ``N > 1``, and
the velocity sums of the two periods partly cancel instead of adding). Exactly:

    P1(m) = b_V + beta gamma,          gamma = P1(m-1) + sum_j c_j E{w_a(j)} - b_V      (4.25)
    P2(m) = (1-beta)^2 s_V + beta^2 eta_a,
    eta_a = P2(m-1) + sum_j c_j^2 s_a(j) + 2 beta(m-1) sum_{i<N} c_i c_{N+i} s_a(k-2N+i)  (4.27)

with ``s_V`` the visual variance and ``s_a`` the per-axis acceleration variance. The
``eta`` of (4.28) is ``s_V + eta_a``. The tests verify these against Monte-Carlo runs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
Kernel = Literal["triangular", "zoh"]
KneeMethod = Literal["exact", "grid"]


def displacement_kernel(n: int, dt_imu: float, kind: Kernel = "triangular") -> FloatArray:
    """Weights ``c`` (2n,) of ``a~(k-2n) .. a~(k-1)`` in the change of displacement (4.13)."""
    if n < 1:
        raise ValueError(f"IMU samples per vision period must be >= 1, got {n}")
    if dt_imu <= 0:
        raise ValueError(f"IMU period must be positive, got {dt_imu}")
    i = np.arange(2 * n, dtype=float)
    if kind == "triangular":
        w = n - np.abs(i - n)
    elif kind == "zoh":
        w = np.where(i < n, i + 0.5, 2 * n - i - 0.5)
    else:
        raise ValueError(f"unknown kernel {kind!r}: use 'triangular' or 'zoh'")
    return w * dt_imu**2


def optimal_beta(
    rho: ArrayLike, var_v: ArrayLike, bias_v: ArrayLike, eta_a: ArrayLike, gamma: ArrayLike
) -> FloatArray:
    """beta*(rho) of (4.28): minimiser of (1-rho) P2 + rho P1^2 over [-1, 1].

    The objective is a convex quadratic in beta, so clipping its stationary point
    ``xi`` is the constrained minimiser. Where the denominator vanishes (rho = 1 and
    gamma = 0: the bias does not depend on beta) the variance minimiser is returned.
    """
    rho = np.asarray(rho, dtype=float)
    s, b, h, g = (np.asarray(x, dtype=float) for x in (var_v, bias_v, eta_a, gamma))
    num = (1.0 - rho) * s - rho * g * b
    den = (1.0 - rho) * (s + h) + rho * g * g
    with np.errstate(divide="ignore", invalid="ignore"):
        xi = np.where(den > 0, num / np.where(den > 0, den, 1.0), s / np.maximum(s + h, 1e-300))
    return np.clip(xi, -1.0, 1.0)


def bias_and_variance(
    beta: ArrayLike, var_v: ArrayLike, bias_v: ArrayLike, eta_a: ArrayLike, gamma: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """(P1, P2) of the fused displacement for a weight ``beta`` (4.25), (4.27)."""
    beta = np.asarray(beta, dtype=float)
    p1 = np.asarray(bias_v) + beta * np.asarray(gamma)
    p2 = (1.0 - beta) ** 2 * np.asarray(var_v) + beta**2 * np.asarray(eta_a)
    return p1, p2


def rho_grid(step: float = 0.01) -> FloatArray:
    """The thesis' discretisation of rho in [0, 1] with step T_rho (n2 = 1/T_rho)."""
    if not 0 < step <= 1:
        raise ValueError(f"rho step must be in (0, 1], got {step}")
    n = int(round(1.0 / step))
    return np.linspace(0.0, 1.0, n + 1)


def knee_beta_grid(
    var_v: ArrayLike, bias_v: ArrayLike, eta_a: ArrayLike, gamma: ArrayLike, rho_step: float = 0.01
) -> tuple[FloatArray, FloatArray]:
    """Knee point by search over rho (4.29), as in the thesis: (beta*, rho*).

    For every rho of the grid, beta*(rho) (4.28) and |P2 - P1^2| are evaluated; the rho
    with the smallest gap wins. Cost O(1/T_rho) per axis and step.
    """
    rhos = rho_grid(rho_step)
    args = [np.asarray(x, dtype=float)[..., None] for x in (var_v, bias_v, eta_a, gamma)]
    betas = optimal_beta(rhos, *args)
    p1, p2 = bias_and_variance(betas, *args)
    best = np.argmin(np.abs(p2 - p1 * p1), axis=-1)
    beta = np.take_along_axis(betas, best[..., None], axis=-1)[..., 0]
    return beta, rhos[best]


def knee_beta_exact(
    var_v: ArrayLike, bias_v: ArrayLike, eta_a: ArrayLike, gamma: ArrayLike
) -> FloatArray:
    """Knee point (4.29) in closed form: the beta of the Pareto set where P2 = P1^2.

    As rho runs over [0, 1], beta*(rho) sweeps monotonically (a ratio of affine functions
    of rho) from the variance minimiser ``beta_v = s/(s + eta_a)`` to the bias zero
    ``beta_b = -b/gamma``, clipped to [-1, 1]. Along that path P2 grows (it is convex with
    its minimum at beta_v) and P1^2 shrinks (P1 is affine with its zero at beta_b), so
    ``f = P2 - P1^2`` is monotone and the knee is unique: beta_v if f(beta_v) >= 0, the
    (clipped) bias end if f is still negative there, otherwise the root of the quadratic
    f between them. This is the limit of :func:`knee_beta_grid` as T_rho -> 0, at the cost
    of one quadratic root.
    """
    s, b, h, g = (np.asarray(x, dtype=float) for x in (var_v, bias_v, eta_a, gamma))
    sh = s + h
    beta_v = np.divide(s, sh, out=np.zeros(sh.shape), where=sh > 0)
    # gamma = 0: P1 does not depend on beta and the path is the single point beta_v
    beta_b = np.divide(-b, g, out=np.array(beta_v, dtype=float), where=g != 0)
    beta_v = np.minimum(np.maximum(beta_v, -1.0), 1.0)
    beta_b = np.minimum(np.maximum(beta_b, -1.0), 1.0)
    # f(beta) = A beta^2 + B beta + C
    A = sh - g * g
    B = -2.0 * (s + b * g)
    C = s - b * b
    f_v = (A * beta_v + B) * beta_v + C
    f_b = (A * beta_b + B) * beta_b + C
    # roots by the cancellation-free pair q/A, C/q (C/q stays the root as A -> 0)
    q = -0.5 * (B + np.copysign(np.sqrt(np.maximum(B * B - 4.0 * A * C, 0.0)), B))
    # A = 0 (s + eta_a = gamma^2): f is linear, its only root is C/q; r1 must not be taken
    r1 = np.divide(q, A, out=np.full(np.shape(A), np.inf), where=A != 0)
    r2 = np.divide(C, q, out=np.array(beta_v, dtype=float), where=q != 0)
    inside = (r1 - beta_v) * (r1 - beta_b) <= 0
    root = np.where(inside, r1, r2)
    return np.where(f_v >= 0, beta_v, np.where(f_b <= 0, beta_b, root))


def rho_of_beta(
    beta: ArrayLike, var_v: ArrayLike, bias_v: ArrayLike, eta_a: ArrayLike, gamma: ArrayLike
) -> FloatArray:
    """The rho whose (unclipped) beta*(rho) equals ``beta``: inverse of (4.28), for reports."""
    beta, s, b, h, g = (np.asarray(x, dtype=float) for x in (beta, var_v, bias_v, eta_a, gamma))
    num = beta * (s + h) - s
    den = beta * (s + h) - beta * g * g - s - g * b
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.clip(np.where(den != 0, num / np.where(den != 0, den, 1.0), 0.0), 0.0, 1.0)


@dataclass
class ParetoState:
    """Per-axis state of the Pareto estimator, arrays (B, 3) over B parallel runs."""

    position: FloatArray
    displacement: FloatArray  # fused displacement of the last period, dx(m-1)
    p1: FloatArray  # bias of dx(m-1), (4.16)
    p2: FloatArray  # variance of dx(m-1), (4.17)
    beta: FloatArray  # beta(m-1), weights the kernel overlap in (4.27)
    steps: int = 0


@dataclass
class ParetoStep:
    """Diagnostics of one fusion step, arrays (B, 3)."""

    beta: FloatArray
    p1: FloatArray
    p2: FloatArray
    eta_a: FloatArray
    gamma: FloatArray


class ParetoFusion:
    """Visual-inertial Pareto fusion, synchronous (N = 1) or asynchronous (N > 1).

    Feed one vision period at a time to :meth:`step`: the period's N accelerations with
    their error moments (the estimator keeps the previous period's for the kernel
    window), and the visual displacement with its variance and bias. The first period
    has no previous displacement and takes the visual one (beta = 0).

    ``knee``: ``"exact"`` (closed form) or ``"grid"`` (the thesis' search over rho with
    step ``rho_step``). ``overlap_covariance=False`` drops the kernel-overlap term of
    (4.27), i.e. the thesis' independence assumption (wrong for N > 1; for tests).
    """

    def __init__(
        self,
        samples_per_frame: int,
        dt_imu: float,
        kernel: Kernel = "triangular",
        knee: KneeMethod = "exact",
        rho_step: float = 0.01,
        overlap_covariance: bool = True,
    ):
        self.n = int(samples_per_frame)
        self.c = displacement_kernel(self.n, dt_imu, kernel)
        # c_i c_{N+i}: how the previous kernel's newer half re-enters this one (4.27)
        # (False reproduces the thesis' independence assumption, for comparison only)
        overlap = np.zeros(2 * self.n)
        overlap[: self.n] = self.c[: self.n] * self.c[self.n :] * float(overlap_covariance)
        self._weights = np.stack([self.c, self.c**2, overlap])  # (3, 2N)
        self._window = np.zeros((1, 2 * self.n, 9))
        if knee not in ("exact", "grid"):
            raise ValueError(f"unknown knee method {knee!r}: use 'exact' or 'grid'")
        self.knee = knee
        self.rho_step = rho_step
        self.state: ParetoState | None = None

    def reset(self, batch: int = 1, position: ArrayLike | None = None) -> ParetoState:
        """Start B runs at ``position`` (B, 3) or the origin, exactly known."""
        z = np.zeros((batch, 3))
        p0 = (
            z.copy()
            if position is None
            else np.broadcast_to(np.asarray(position, float), (batch, 3)).copy()
        )
        self.state = ParetoState(p0, z.copy(), z.copy(), z.copy(), z.copy())
        # kernel window of the last 2N samples: columns acc | E{w_a} | var(w_a), 3 axes each
        self._window = np.zeros((batch, 2 * self.n, 9))
        return self.state

    def step(
        self,
        acc: ArrayLike,
        acc_mean_error: ArrayLike,
        acc_var: ArrayLike,
        vision: ArrayLike | None,
        vision_var: ArrayLike,
        vision_bias: ArrayLike,
    ) -> ParetoStep:
        """Fuse one vision period.

        ``acc``, ``acc_mean_error``, ``acc_var``: (B, N, 3) world accelerations of this
        period's IMU samples, the means E{w_a} and variances of their errors; ``vision``
        (B, 3) visual displacement, NaN rows (or None for all runs) where the frame is
        missing: those runs take the inertial prediction alone (beta = 1);
        ``vision_var``, ``vision_bias``: its variance and bias (broadcast to (B, 3)).
        """
        st = self.state
        if st is None:
            raise RuntimeError("call reset() before step()")
        n, win = self.n, self._window
        if np.shape(acc)[-2:] != (n, 3):
            raise ValueError(f"expected {n} accelerations per period, got shape {np.shape(acc)}")
        win[:, :n] = win[:, n:]  # the previous period becomes the older half of the kernel
        win[:, n:, 0:3] = acc
        win[:, n:, 3:6] = acc_mean_error
        win[:, n:, 6:9] = acc_var
        s = np.asarray(vision_var, dtype=float)  # broadcasts against the (B, 3) state
        b = np.asarray(vision_bias, dtype=float)
        if vision is None:
            z, missing = None, np.ones(st.p1.shape[:-1] + (1,), dtype=bool)
        else:
            z = np.asarray(vision, dtype=float)
            missing = np.isnan(z).any(axis=-1, keepdims=True)
        if st.steps == 0:
            if z is None or missing.any():
                raise ValueError("the first period needs a visual displacement")
            beta = np.zeros_like(st.p1)
            eta_a = np.zeros_like(st.p1)
            gamma = np.zeros_like(st.p1) - b
            dx = z
        else:
            # one product for all kernel sums: rows c, c^2, overlap weights
            sums = self._weights @ win  # (B, 3, 9)
            dx_a = st.displacement + sums[:, 0, 0:3]  # (4.13) derived
            gamma = st.p1 + sums[:, 0, 3:6] - b  # (4.25): bias of dx_a minus b_V
            eta_a = st.p2 + sums[:, 1, 6:9] + 2.0 * st.beta * sums[:, 2, 6:9]  # (4.27) + overlap
            if z is None:
                beta = np.ones_like(st.p1)
                dx = dx_a
            else:
                if self.knee == "exact":
                    beta = knee_beta_exact(s, b, eta_a, gamma)
                else:
                    beta = knee_beta_grid(s, b, eta_a, gamma, self.rho_step)[0]
                dx = (1.0 - beta) * z + beta * dx_a  # (4.4)-(4.6)
                if missing.any():  # runs without this frame: inertial prediction alone
                    beta = np.where(missing, 1.0, beta)
                    dx = np.where(missing, dx_a, dx)
        p1, p2 = bias_and_variance(beta, s, b, eta_a, gamma)
        st.position = st.position + dx  # (4.7)
        st.displacement, st.p1, st.p2, st.beta = dx, p1, p2, beta
        st.steps += 1
        return ParetoStep(beta=beta, p1=p1, p2=p2, eta_a=eta_a, gamma=gamma)
