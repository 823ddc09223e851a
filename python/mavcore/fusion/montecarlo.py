"""Monte-Carlo check of the bias and variance recursions (4.25), (4.27).

The estimator predicts, for every fused displacement, its bias P1 and variance P2. Over
many independent runs of the same motion with the error moments evaluated at the truth
(the recursions' own assumption, which makes beta the same in every run), the empirical
mean and variance of the displacement error must match them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore.fusion.models import GroundTruth, ImuNoise, VisionNoise, simulate_measurements
from mavcore.fusion.moments import specific_force
from mavcore.fusion.pareto import Kernel
from mavcore.fusion.runner import run_pareto

FloatArray = NDArray[np.float64]


@dataclass
class RecursionCheck:
    """Predicted (``p1``, ``p2``) and empirical (``mean``, ``var``) moments, (M, 3)."""

    p1: FloatArray
    p2: FloatArray
    mean: FloatArray
    var: FloatArray
    beta: FloatArray
    runs: int

    @property
    def variance_ratio(self) -> FloatArray:
        """Empirical over predicted variance, (M, 3); 1 when the recursion is right."""
        return self.var / self.p2

    @property
    def mean_gap(self) -> FloatArray:
        """|empirical mean - P1| relative to |P1|, (M, 3)."""
        return np.abs(self.mean - self.p1) / np.abs(self.p1)

    @property
    def mean_sampling_error(self) -> FloatArray:
        """Standard error of the empirical mean, relative to |P1|, (M, 3)."""
        return np.sqrt(self.p2 / self.runs) / np.abs(self.p1)


def check_recursions(
    truth: GroundTruth,
    samples_per_frame: int,
    imu: ImuNoise,
    vision: VisionNoise,
    target: ArrayLike,
    runs: int,
    seed: int = 0,
    kernel: Kernel = "triangular",
    overlap_covariance: bool = True,
) -> RecursionCheck:
    """Run the Pareto estimator ``runs`` times on fresh noise and compare moments."""
    meas = simulate_measurements(
        truth, samples_per_frame, imu, vision, target, runs, np.random.default_rng(seed)
    )
    K = meas.acc_body.shape[1]
    meas.moment_acc_body = specific_force(truth.acceleration[:K], truth.euler[:K])[None]
    meas.moment_euler = truth.euler[:K][None]
    est = run_pareto(meas, kernel=kernel, overlap_covariance=overlap_covariance)
    frames = truth.position[: K + 1 : samples_per_frame]
    err = np.diff(est.positions, axis=1) - np.diff(frames, axis=0)
    if np.any(np.ptp(est.extras["beta"], axis=0) != 0):
        raise RuntimeError("beta differs between runs: the moments are not the truth's")
    return RecursionCheck(
        p1=est.extras["p1"][0],
        p2=est.extras["p2"][0],
        mean=err.mean(axis=0),
        var=err.var(axis=0),
        beta=est.extras["beta"][0],
        runs=runs,
    )
