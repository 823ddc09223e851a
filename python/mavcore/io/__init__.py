"""Sensor data I/O: TUM RGB-D folders, EuRoC/ASL folders, TUM trajectories."""

from mavcore.io.trajectory import Trajectory, read_tum_trajectory, write_tum_trajectory

__all__ = ["Trajectory", "read_tum_trajectory", "write_tum_trajectory"]
