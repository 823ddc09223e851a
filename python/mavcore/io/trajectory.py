"""Timestamped pose sequences and the TUM trajectory format
(``timestamp tx ty tz qx qy qz qw``, seconds)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore.atomic import atomic_write
from mavcore.errors import DataFormatError
from mavcore.geometry import pose_to_tum, quat_to_rotation
from mavcore.io.textfiles import check_timestamps, read_numeric_table


@dataclass
class Trajectory:
    """Poses ``T_world_body`` (N, 4, 4) at strictly increasing ``timestamps`` (N,), seconds."""

    timestamps: NDArray[np.float64]
    poses: NDArray[np.float64]

    def __post_init__(self) -> None:
        self.timestamps = np.asarray(self.timestamps, dtype=float).reshape(-1)
        self.poses = np.asarray(self.poses, dtype=float).reshape(-1, 4, 4)
        if len(self.timestamps) != len(self.poses):
            raise ValueError(f"{len(self.timestamps)} timestamps for {len(self.poses)} poses")
        if not np.all(np.isfinite(self.timestamps)):
            raise ValueError("trajectory timestamps must be finite (no nan or inf)")
        if not np.all(np.isfinite(self.poses)):
            i = int(np.argwhere(~np.isfinite(self.poses))[0, 0])
            raise ValueError(f"trajectory pose {i} is not finite (nan or inf)")
        if len(self.timestamps) > 1 and np.any(np.diff(self.timestamps) <= 0):
            raise ValueError("trajectory timestamps must be strictly increasing")
        R = self.poses[:, :3, :3]
        rigid = np.abs(R @ np.swapaxes(R, 1, 2) - np.eye(3)).max(axis=(1, 2)) < 1e-4
        rigid &= np.abs(self.poses[:, 3] - [0.0, 0.0, 0.0, 1.0]).max(axis=1) < 1e-9
        rigid &= np.linalg.det(R) > 0
        if not np.all(rigid):
            i = int(np.flatnonzero(~rigid)[0])
            raise ValueError(
                f"trajectory pose {i} is not a rigid transform (rotation orthonormal, "
                "det +1, last row 0 0 0 1)"
            )

    def __len__(self) -> int:
        return len(self.timestamps)

    @property
    def positions(self) -> NDArray[np.float64]:
        return self.poses[:, :3, 3]

    @property
    def duration(self) -> float:
        return float(self.timestamps[-1] - self.timestamps[0]) if len(self) > 1 else 0.0

    def interpolate(self, times: NDArray | float) -> NDArray[np.float64]:
        """Poses at ``times`` (linear position, slerp rotation). Raises ValueError for
        times outside the covered interval."""
        t = np.atleast_1d(np.asarray(times, dtype=float))
        lo, hi = self.timestamps[0], self.timestamps[-1]
        if np.any(t < lo - 1e-9) or np.any(t > hi + 1e-9):
            raise ValueError(
                f"times [{t.min():.6f}, {t.max():.6f}] outside trajectory [{lo:.6f}, {hi:.6f}]"
            )
        t = np.clip(t, lo, hi)
        out = np.tile(np.eye(4), (len(t), 1, 1))
        for axis in range(3):
            out[:, axis, 3] = np.interp(t, self.timestamps, self.poses[:, axis, 3])
        if len(self) == 1:
            out[:, :3, :3] = self.poses[0, :3, :3]
        else:
            from scipy.spatial.transform import Rotation, Slerp  # slow import: on use

            slerp = Slerp(self.timestamps, Rotation.from_matrix(self.poses[:, :3, :3]))
            out[:, :3, :3] = slerp(t).as_matrix()
        return out

    def transformed(self, T_new_old: NDArray) -> Trajectory:
        """The trajectory expressed in another world frame: T_new_body = T_new_old T_old_body."""
        return Trajectory(self.timestamps.copy(), np.asarray(T_new_old) @ self.poses)

    def with_body_to_sensor(self, T_body_sensor: NDArray) -> Trajectory:
        """Poses of a sensor rigidly attached to the body: T_world_body @ T_body_sensor."""
        return Trajectory(self.timestamps.copy(), self.poses @ np.asarray(T_body_sensor))


def unit_quaternions(path: Path, q: np.ndarray, lines: ArrayLike) -> np.ndarray:
    """The (N, 4) quaternions of file ``path`` normalized; a norm off 1 by more than
    1 % (a zero, a garbled or a truncated value) is an error naming its line."""
    norms = np.linalg.norm(q, axis=1)
    bad = ~(np.abs(norms - 1.0) <= 1e-2)  # NaN norms are bad too
    if np.any(bad):
        i = int(np.argmax(bad))
        line = int(np.asarray(lines)[i])
        raise DataFormatError(path, f"quaternion norm {norms[i]:.4f} is not 1", line)
    return q / norms[:, None]


def read_tum_trajectory(path: str | Path) -> Trajectory:
    """Read a TUM trajectory file; errors name the file and line."""
    path = Path(path)
    table, lines = read_numeric_table(path, 8)
    if len(table) == 0:
        raise DataFormatError(path, "no poses in trajectory file")
    check_timestamps(path, table[:, 0], lines)
    poses = np.tile(np.eye(4), (len(table), 1, 1))
    poses[:, :3, :3] = quat_to_rotation(unit_quaternions(path, table[:, 4:8], lines))
    poses[:, :3, 3] = table[:, 1:4]
    return Trajectory(table[:, 0], poses)


def write_tum_trajectory(
    path: str | Path, trajectory: Trajectory, header: str | None = None
) -> None:
    """Write ``timestamp tx ty tz qx qy qz qw`` rows (atomic: see :mod:`mavcore.atomic`)."""
    with atomic_write(path) as f:
        if header:
            for line in header.splitlines():
                f.write(f"# {line}\n")
        for t, T in zip(trajectory.timestamps, trajectory.poses):
            row = pose_to_tum(T)
            f.write(f"{t:.6f} " + " ".join(f"{v:.9f}" for v in row) + "\n")
