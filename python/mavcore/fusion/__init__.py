"""Visual-inertial Pareto fusion against a stochastic-cloning Kalman filter (thesis ch. 4).

- :mod:`~mavcore.fusion.moments`: exact moments of the gravity-compensated IMU
  acceleration under noisy Euler angles (4.3), Lemmas A.2.1-A.2.2 (corrected).
- :mod:`~mavcore.fusion.pareto`: the Pareto estimator (4.4)-(4.29) with derived
  synchronous/asynchronous bias and variance recursions and a closed-form knee point.
- :mod:`~mavcore.fusion.sckf`: the stochastic-cloning Kalman filter baseline.
- :mod:`~mavcore.fusion.models`, :mod:`~mavcore.fusion.trajectories`: measurement models
  and the 3D-circle scenarios of 4.4; :mod:`~mavcore.fusion.runner`: step-by-step runs.
"""

from __future__ import annotations

from mavcore.fusion.models import (
    GroundTruth,
    ImuNoise,
    Measurements,
    VisionNoise,
    simulate_measurements,
)
from mavcore.fusion.moments import AccelerationErrorMoments, acceleration_error_moments
from mavcore.fusion.pareto import (
    ParetoFusion,
    displacement_kernel,
    knee_beta_exact,
    knee_beta_grid,
    optimal_beta,
)
from mavcore.fusion.runner import Estimate, error_norms, run_pareto, run_sckf, vision_only
from mavcore.fusion.sckf import StochasticCloningKF
from mavcore.fusion.trajectories import TIME_LAWS, circle_motion

__all__ = [
    "AccelerationErrorMoments",
    "Estimate",
    "GroundTruth",
    "ImuNoise",
    "Measurements",
    "ParetoFusion",
    "StochasticCloningKF",
    "TIME_LAWS",
    "VisionNoise",
    "acceleration_error_moments",
    "circle_motion",
    "displacement_kernel",
    "error_norms",
    "knee_beta_exact",
    "knee_beta_grid",
    "optimal_beta",
    "run_pareto",
    "run_sckf",
    "simulate_measurements",
    "vision_only",
]
