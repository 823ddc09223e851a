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
    chunk: int = 20_000,
) -> RecursionCheck:
    """Run the Pareto estimator ``runs`` times on fresh noise and compare moments.

    Runs go in batches of at most ``chunk`` (memory); the moments are pooled. At the
    synchronous scenario's noise the standard error of the mean is up to ~9 % of P1 at
    20000 runs, so resolving 5 % there takes ~500000 runs. The first batch draws from
    ``default_rng(seed)``, batch i > 0 from ``default_rng([seed, i])``."""
    if runs < 1 or chunk < 1:
        raise ValueError(f"runs and chunk must be >= 1, got {runs}, {chunk}")
    K = (len(truth.t) - 1) // samples_per_frame * samples_per_frame
    frames = truth.position[: K + 1 : samples_per_frame]
    total, total_sq, first = 0.0, 0.0, None
    for i, start in enumerate(range(0, runs, chunk)):
        batch = min(chunk, runs - start)
        rng = np.random.default_rng(seed if i == 0 else [seed, i])
        meas = simulate_measurements(truth, samples_per_frame, imu, vision, target, batch, rng)
        meas.moment_acc_body = specific_force(truth.acceleration[:K], truth.euler[:K])[None]
        meas.moment_euler = truth.euler[:K][None]
        est = run_pareto(meas, kernel=kernel, overlap_covariance=overlap_covariance)
        err = np.diff(est.positions, axis=1) - np.diff(frames, axis=0)
        beta = est.extras["beta"]
        if first is None:
            first = est.extras
        if np.any(beta != first["beta"][:1]):
            raise RuntimeError("beta differs between runs: the moments are not the truth's")
        total = total + err.sum(axis=0)
        total_sq = total_sq + np.square(err).sum(axis=0)
    assert first is not None
    mean = np.asarray(total, dtype=float) / runs  # (M, 3) after the first chunk
    return RecursionCheck(
        p1=first["p1"][0],
        p2=first["p2"][0],
        mean=mean,
        var=np.maximum(total_sq / runs - mean * mean, 0.0),
        beta=first["beta"][0],
        runs=runs,
    )
