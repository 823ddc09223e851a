"""Reactive navigation from optical flow and IMU (thesis 2.1-2.3).

- :mod:`~mavcore.flow.optical_flow`: Shi-Tomasi + pyramidal LK with a forward-backward
  check, rotation compensation (2.3), translational flow (2.4), depth map (2.1)-(2.2).
- :mod:`~mavcore.flow.velocity`: closed-form absolute-scale velocity (2.5)-(2.15) for
  ``n_s >= 2`` stations and ``n_f`` features, with the unobservable case reported.
- :mod:`~mavcore.flow.control`: dynamic RoI (2.16), lateral error (2.17) and PD (2.23),
  cruise control (2.18)-(2.19), direction correction (2.20)-(2.21).
- :mod:`~mavcore.flow.vehicle`: point-mass quadrotor (1.1) with actuator lag (2.22).
- :mod:`~mavcore.flow.corridor`: the 25 m corridor scenario of thesis 2.3.

>>> from mavcore.flow import solve_velocity, station_terms, integrate_gyro
>>> R_k_from = integrate_gyro(gyro_newest_first, T)          # R_{k-j}^k, j = 0..n_s N
>>> R_s, a_bar, stations = station_terms(R_k_from, acc_newest_first, N, n_s)
>>> est = solve_velocity(f_k, f_stations, R_s, a_bar, stations, N, T)
>>> est.status, est.velocity, est.depths
"""

from mavcore.flow.control import (
    NavigationConfig,
    NavigationController,
    cruise_force,
    direction_correction,
    lateral_error,
    roi_offset,
    select_roi,
)
from mavcore.flow.corridor import CORRIDORS, Corridor, CorridorConfig, CorridorRun, run_corridor
from mavcore.flow.optical_flow import (
    FlowConfig,
    FlowTracks,
    compensate_rotation,
    depth_from_flow,
    depth_map,
    detect_shi_tomasi,
    pixels_to_bearings,
    track_lk,
    translational_flow,
)
from mavcore.flow.vehicle import PointMassQuadrotor
from mavcore.flow.velocity import (
    ImuWindowBuffer,
    VelocityEstimate,
    acceleration_moments,
    integrate_gyro,
    propagate_velocity,
    relative_displacement,
    solve_velocity,
    station_terms,
)

__all__ = [
    "CORRIDORS",
    "Corridor",
    "CorridorConfig",
    "CorridorRun",
    "FlowConfig",
    "FlowTracks",
    "ImuWindowBuffer",
    "NavigationConfig",
    "NavigationController",
    "PointMassQuadrotor",
    "VelocityEstimate",
    "acceleration_moments",
    "compensate_rotation",
    "cruise_force",
    "depth_from_flow",
    "depth_map",
    "detect_shi_tomasi",
    "direction_correction",
    "integrate_gyro",
    "lateral_error",
    "pixels_to_bearings",
    "propagate_velocity",
    "relative_displacement",
    "roi_offset",
    "run_corridor",
    "select_roi",
    "solve_velocity",
    "station_terms",
    "track_lk",
    "translational_flow",
]
