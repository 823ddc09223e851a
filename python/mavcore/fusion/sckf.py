"""Stochastic-cloning Kalman filter baseline (Mourikis, Roumeliotis, Burdick 2007).

A relative (displacement) measurement ``z = p(k) - p(k-N) + b_V + n`` couples the state
at two times. Stochastic cloning keeps a copy ``p_c`` of the position taken at the
previous vision frame, with its full cross-covariance, so the measurement becomes an
ordinary function of the augmented state ``[p, v, b_V, p_c]`` (12 states):

- second-order model driven by the IMU: ``p += T v + T^2/2 a~``, ``v += T a~`` with the
  input noise covariance of the gravity-compensated acceleration (the exact moments of
  :mod:`mavcore.fusion.moments`; its known mean is removed from the input, since a Kalman
  filter assumes zero-mean noise);
- the visual bias ``b_V`` as an augmented constant state with a Gaussian prior;
- the same time-varying visual variance ``sigma_V^2(d)`` as the Pareto estimator;
- after every vision frame the clone is replaced by the current position.

Vectorized over B independent runs (arrays (B, ...)).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

P_, V_, B_, C_ = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12)


class StochasticCloningKF:
    """SC-KF on ``[p, v, b_V, p_clone]`` with IMU propagation and cloned relative updates.

    ``bias_prior_mean`` / ``bias_prior_std`` (3,) describe what is known of the visual
    bias before the run; ``velocity_std`` is the initial velocity uncertainty (m/s).
    """

    def __init__(
        self,
        dt_imu: float,
        bias_prior_mean: ArrayLike = 0.0,
        bias_prior_std: ArrayLike = 1e-3,
        velocity_std: float = 1e-3,
    ):
        if dt_imu <= 0:
            raise ValueError(f"IMU period must be positive, got {dt_imu}")
        self.dt = float(dt_imu)
        self.bias_prior_mean = np.broadcast_to(
            np.asarray(bias_prior_mean, dtype=float), (3,)
        ).copy()
        self.bias_prior_std = np.broadcast_to(np.asarray(bias_prior_std, dtype=float), (3,)).copy()
        if np.any(self.bias_prior_std < 0) or velocity_std < 0:
            raise ValueError("prior standard deviations must be non-negative")
        self.velocity_std = float(velocity_std)
        self.x: FloatArray = np.zeros((1, 12))
        self.P: FloatArray = np.zeros((1, 12, 12))

    def reset(
        self, batch: int = 1, position: ArrayLike | None = None, velocity: ArrayLike | None = None
    ) -> None:
        """Start B runs at a known position (default origin) and velocity (default rest)."""
        self.x = np.zeros((batch, 12))
        if position is not None:
            self.x[:, P_] = position
        if velocity is not None:
            self.x[:, V_] = velocity
        self.x[:, B_] = self.bias_prior_mean
        self.x[:, C_] = self.x[:, P_]
        self.P = np.zeros((batch, 12, 12))
        idx = np.arange(3)
        self.P[:, 3 + idx, 3 + idx] = self.velocity_std**2
        self.P[:, 6 + idx, 6 + idx] = self.bias_prior_std**2

    def propagate(self, acc: ArrayLike, acc_cov: ArrayLike) -> None:
        """Integrate n IMU samples at once: ``acc`` (B, n, 3) zero-mean-corrected world
        accelerations, ``acc_cov`` (B, n, 3, 3) their error covariances.

        Exactly equal to n sequential Euler steps ``p += T v + T^2/2 a``, ``v += T a``: the
        transition over n steps is ``[[I, nT I], [0, I]]`` and sample j reaches the
        position with weight ``T^2 (n - j - 1/2)``.
        """
        a = np.asarray(acc, dtype=float)
        Q = np.asarray(acc_cov, dtype=float)
        n = a.shape[-2]
        T = self.dt
        alpha = T * T * (n - np.arange(n) - 0.5)  # position weight of each sample
        x, P = self.x, self.P
        x[:, P_] += n * T * x[:, V_] + np.einsum("j,bjk->bk", alpha, a)
        x[:, V_] += T * a.sum(axis=-2)
        # P <- F P F^T with F = I except F[p, v] = nT I (row then column operation)
        nT = n * T
        P[:, P_, :] += nT * P[:, V_, :]
        P[:, :, P_] += nT * P[:, :, V_]
        Qpp = np.einsum("j,bjkl->bkl", alpha * alpha, Q)
        Qpv = np.einsum("j,bjkl->bkl", alpha * T, Q)
        Qvv = (T * T) * Q.sum(axis=-3)
        P[:, P_, P_] += Qpp
        P[:, P_, V_] += Qpv
        P[:, V_, P_] += np.swapaxes(Qpv, -1, -2)
        P[:, V_, V_] += Qvv

    def update(self, z: ArrayLike, var: ArrayLike) -> None:
        """Relative-position update ``z = p - p_clone + b_V + n``, ``n ~ N(0, diag(var))``,
        then re-clone the position. ``z`` (B, 3), NaN rows for runs without this frame
        (they are only re-cloned); ``var`` (B, 3) or (3,)."""
        x, P = self.x, self.P
        z = np.asarray(z, dtype=float)
        missing = np.isnan(z).any(axis=-1)
        R = np.broadcast_to(np.asarray(var, dtype=float), x[:, :3].shape)
        # P H^T with H = [I, 0, I, -I]
        PHt = P[:, :, P_] + P[:, :, B_] - P[:, :, C_]
        S = PHt[:, P_, :] + PHt[:, B_, :] - PHt[:, C_, :]
        S = S + R[:, :, None] * np.eye(3)
        y = z - (x[:, P_] + x[:, B_] - x[:, C_])
        K = np.linalg.solve(S, np.swapaxes(PHt, -1, -2))  # (B, 3, 12) = S^-1 H P
        K = np.swapaxes(K, -1, -2)  # (B, 12, 3), S symmetric
        if missing.any():  # no gain, no innovation for those runs
            K = np.where(missing[:, None, None], 0.0, K)
            y = np.where(missing[:, None], 0.0, y)
        x += np.einsum("bij,bj->bi", K, y)
        P -= K @ np.swapaxes(PHt, -1, -2)  # P - K S K^T = P - K H P
        P[:] = 0.5 * (P + np.swapaxes(P, -1, -2))
        self.clone()

    def clone(self) -> None:
        """Stochastic cloning: the clone becomes the current position, correlations included."""
        x, P = self.x, self.P
        x[:, C_] = x[:, P_]
        P[:, C_, :] = P[:, P_, :]
        P[:, :, C_] = P[:, :, P_]

    @property
    def position(self) -> FloatArray:
        return self.x[:, P_]

    @property
    def velocity(self) -> FloatArray:
        return self.x[:, V_]

    @property
    def bias(self) -> FloatArray:
        return self.x[:, B_]
