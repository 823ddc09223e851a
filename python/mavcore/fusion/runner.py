"""Run the estimators over :class:`~mavcore.fusion.models.Measurements`, one vision period
at a time (as they would run on board), timing every step.

Step times are CPU time of the calling thread (all the work runs there): on the shared
development machine, wall time of a 0.05 ms step swings by 3x with the other processes'
load, which made Table 4.4's Pareto/SC-KF verdict a coin toss."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore.fusion.models import Measurements
from mavcore.fusion.moments import acceleration_error_moments, world_acceleration
from mavcore.fusion.pareto import Kernel, KneeMethod, ParetoFusion
from mavcore.fusion.sckf import StochasticCloningKF

FloatArray = NDArray[np.float64]

_clock = time.thread_time


@dataclass
class Estimate:
    """Positions (B, M + 1, 3) at the vision frames (frame 0 = start) and step timings.

    ``step_seconds`` (M,): thread CPU time of each vision period's work (all B runs);
    ``moment_seconds`` (M,): the part spent on the acceleration-error moments, which
    both fusion methods need. Method-specific diagnostics go in ``extras``.
    """

    name: str
    positions: FloatArray
    step_seconds: FloatArray
    moment_seconds: FloatArray
    extras: dict[str, FloatArray] = field(default_factory=dict)


def vision_only(meas: Measurements) -> Estimate:
    """Dead reckoning on the raw visual displacements (the thesis' "vision error");
    a missing frame contributes no motion."""
    steps = np.nan_to_num(meas.vision, nan=0.0)
    pos = np.concatenate([np.zeros((meas.batch, 1, 3)), np.cumsum(steps, axis=1)], axis=1)
    zeros = np.zeros(meas.frames)
    return Estimate("vision", pos, zeros, zeros)


def _period_inputs(meas: Measurements, m: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """World accelerations and their error moments (mean, cov) for period m (1-based)."""
    N = meas.samples_per_frame
    sl = slice((m - 1) * N, m * N)
    acc = world_acceleration(meas.acc_body[:, sl], meas.euler[:, sl])
    a_m = meas.acc_body[:, sl] if meas.moment_acc_body is None else meas.moment_acc_body[:, sl]
    e_m = meas.euler[:, sl] if meas.moment_euler is None else meas.moment_euler[:, sl]
    # moments given once (batch 1, e.g. from the truth) are shared by all runs
    mom = acceleration_error_moments(a_m, e_m, meas.imu_noise.sigma_acc, meas.imu_noise.sigma_euler)
    shape = acc.shape
    return acc, np.broadcast_to(mom.mean, shape), np.broadcast_to(mom.cov, shape + (3,))


def _initial(meas: Measurements, initial_position: ArrayLike | None) -> FloatArray:
    p0 = np.zeros(3) if initial_position is None else np.asarray(initial_position, dtype=float)
    return np.broadcast_to(p0, (meas.batch, 3)).copy()


def run_pareto(
    meas: Measurements,
    kernel: Kernel = "triangular",
    knee: KneeMethod = "exact",
    rho_step: float = 0.01,
    initial_position: ArrayLike | None = None,
    overlap_covariance: bool = True,
) -> Estimate:
    """Pareto fusion (4.4)-(4.29) over all vision periods of ``meas`` (see
    :class:`~mavcore.fusion.pareto.ParetoFusion` for the options)."""
    M = meas.frames
    est = ParetoFusion(
        meas.samples_per_frame,
        meas.dt_imu,
        kernel,
        knee,
        rho_step,
        overlap_covariance=overlap_covariance,
    )
    est.reset(meas.batch, _initial(meas, initial_position))
    pos = np.empty((meas.batch, M + 1, 3))
    pos[:, 0] = est.state.position  # type: ignore[union-attr]
    betas, p1s, p2s, etas, gammas = (np.empty((meas.batch, M, 3)) for _ in range(5))
    step_s, mom_s = np.empty(M), np.empty(M)
    for m in range(1, M + 1):
        t0 = _clock()
        acc, mean, cov = _period_inputs(meas, m)
        var = np.diagonal(cov, axis1=-2, axis2=-1)
        t1 = _clock()
        diag = est.step(
            acc, mean, var, meas.vision[:, m - 1], meas.vision_var[:, m - 1], meas.vision_bias
        )
        step_s[m - 1] = _clock() - t0
        mom_s[m - 1] = t1 - t0
        pos[:, m] = est.state.position  # type: ignore[union-attr]
        betas[:, m - 1], p1s[:, m - 1], p2s[:, m - 1] = diag.beta, diag.p1, diag.p2
        etas[:, m - 1], gammas[:, m - 1] = diag.eta_a, diag.gamma
    extras = {"beta": betas, "p1": p1s, "p2": p2s, "eta_a": etas, "gamma": gammas}
    return Estimate("pareto", pos, step_s, mom_s, extras)


def run_sckf(
    meas: Measurements,
    bias_prior_mean: ArrayLike = 0.0,
    bias_prior_std: ArrayLike = 1e-3,
    velocity_std: float = 1e-3,
    initial_position: ArrayLike | None = None,
    initial_velocity: ArrayLike | None = None,
    per_sample: bool = False,
) -> Estimate:
    """The SC-KF baseline over all vision periods. ``per_sample``: propagate one IMU
    sample at a time instead of one closed-form step per period (same result)."""
    M, N = meas.frames, meas.samples_per_frame
    kf = StochasticCloningKF(meas.dt_imu, bias_prior_mean, bias_prior_std, velocity_std)
    kf.reset(meas.batch, _initial(meas, initial_position), initial_velocity)
    pos = np.empty((meas.batch, M + 1, 3))
    pos[:, 0] = kf.position
    bias = np.empty((meas.batch, M, 3))
    pos_var = np.empty((meas.batch, M, 3))
    step_s, mom_s = np.empty(M), np.empty(M)
    for m in range(1, M + 1):
        t0 = _clock()
        acc, mean, cov = _period_inputs(meas, m)
        t1 = _clock()
        if per_sample:
            for j in range(N):
                kf.propagate(acc[:, j : j + 1] - mean[:, j : j + 1], cov[:, j : j + 1])
        else:
            kf.propagate(acc - mean, cov)
        z = meas.vision[:, m - 1]
        if np.isnan(z).all():
            kf.clone()
        else:
            kf.update(z, meas.vision_var[:, m - 1])
        step_s[m - 1] = _clock() - t0
        mom_s[m - 1] = t1 - t0
        pos[:, m] = kf.position
        bias[:, m - 1] = kf.bias
        pos_var[:, m - 1] = np.diagonal(kf.P[:, :3, :3], axis1=-2, axis2=-1)
    return Estimate("sckf", pos, step_s, mom_s, {"bias": bias, "position_var": pos_var})


def error_norms(est: Estimate, truth_frames: ArrayLike) -> FloatArray:
    """||p_est - p_true|| at every vision frame, (B, M + 1)."""
    return np.linalg.norm(est.positions - np.asarray(truth_frames, dtype=float)[None], axis=-1)
