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

from __future__ import annotations

import importlib
from typing import Any

# The names are loaded on first use (PEP 562): the control and corridor modules import
# scipy.signal, seconds at start-up, which every `mavcore` command paid through the CLI's
# `mavcore.flow.cli` even when it never navigates by flow.
_SUBMODULE_OF = {
    "CORRIDORS": "corridor",
    "Corridor": "corridor",
    "CorridorConfig": "corridor",
    "CorridorRun": "corridor",
    "FlowConfig": "optical_flow",
    "FlowTracks": "optical_flow",
    "ImuWindowBuffer": "velocity",
    "NavigationConfig": "control",
    "NavigationController": "control",
    "PointMassQuadrotor": "vehicle",
    "VelocityEstimate": "velocity",
    "acceleration_moments": "velocity",
    "compensate_rotation": "optical_flow",
    "cruise_force": "control",
    "depth_from_flow": "optical_flow",
    "depth_map": "optical_flow",
    "detect_shi_tomasi": "optical_flow",
    "direction_correction": "control",
    "integrate_gyro": "velocity",
    "lateral_error": "control",
    "pixels_to_bearings": "optical_flow",
    "propagate_velocity": "velocity",
    "relative_displacement": "velocity",
    "roi_offset": "control",
    "run_corridor": "corridor",
    "select_roi": "control",
    "solve_velocity": "velocity",
    "station_terms": "velocity",
    "track_lk": "optical_flow",
    "translational_flow": "optical_flow",
}

__all__ = sorted(_SUBMODULE_OF)


def __getattr__(name: str) -> Any:
    if name not in _SUBMODULE_OF:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_SUBMODULE_OF[name]}"), name)
