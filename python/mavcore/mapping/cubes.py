"""The thesis' cube map (3.5.3): sparse cubes with inlier counts, last camera position,
states for the planner, and spatial/temporal vanishing.

States (see ``cpp/mapping/cube_map.h`` for the transitions): UNKNOWN (no cube stored:
never observed or vanished), FREE (crossed by a ray, no inliers), OCCUPIED (inliers
below the threshold), OBSTACLE (inliers at or above the threshold), TARGET (marked),
IGNORED (on an optical ray from a target view point to the target). Per cloud a cube
gains the points that fell in it and loses ``round(free_weight x rays that crossed it)``
(``free_weight=0``: the thesis' pure counting), which keeps stray points out.

File format (``cubes.txt``, text): comment lines starting with ``#`` hold
``# mavcore cube map 1``, ``# cube_size <m>``, ``# obstacle_threshold <n>``,
``# odometer <m>``, ``# time <s>`` and the state codes; then one line per cube with
10 numbers ``x y z state inliers cam_x cam_y cam_z last_time last_odometer`` (cube
centre in metres, state code, inlier count, last camera that added an inlier, time and
travelled distance of the last refresh).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore import _core
from mavcore.atomic import atomic_write
from mavcore.errors import DataFormatError
from mavcore.io.textfiles import read_numeric_table, read_text_file
from mavcore.mapping.cloud import PointCloud
from mavcore.mapping.config import CubeConfig
from mavcore.mapping.occupancy import _points3

FORMAT_TAG = "mavcore cube map 1"


class CubeState(IntEnum):
    UNKNOWN = 0
    FREE = 1
    OCCUPIED = 2
    OBSTACLE = 3
    TARGET = 4
    IGNORED = 5


@dataclass
class Cubes:
    """A set of cubes as arrays (one row per cube)."""

    centres: NDArray[np.float64]
    states: NDArray[np.uint8]
    inliers: NDArray[np.uint32]
    last_camera: NDArray[np.float32]
    last_time: NDArray[np.float64]
    last_odometer: NDArray[np.float64]

    def __len__(self) -> int:
        return len(self.states)

    def count(self, state: CubeState) -> int:
        return int(np.sum(self.states == state))

    def blocked(self) -> bool:
        """True when one of the cubes is an obstacle (what a planner refuses to cross)."""
        return bool(np.any(self.states == CubeState.OBSTACLE))

    def sorted(self) -> Cubes:
        """The same cubes ordered by centre (x, then y, then z): a map's cubes come in
        its hash table's order, which differs between two maps of the same cubes."""
        order = np.lexsort(np.round(self.centres, 6).T[::-1])
        return Cubes(
            self.centres[order],
            self.states[order],
            self.inliers[order],
            self.last_camera[order],
            self.last_time[order],
            self.last_odometer[order],
        )


class CubeMap:
    """Sparse cube map; feed it sampled clouds with their time, query it by point, box
    or segment. Thread-safe like :class:`OccupancyMap` (queries return copies)."""

    def __init__(self, config: CubeConfig | None = None):
        self.config = config or CubeConfig()
        self._map = _core.CubeMap(self.config.to_core())

    def insert(self, cloud: PointCloud, time: float) -> None:
        """Count the points into their cubes from the camera at ``cloud.origin``, mark the
        cubes their rays cross free, then drop the stale cubes (vanishing)."""
        self._map.insert(
            np.ascontiguousarray(cloud.points, dtype=np.float32),
            np.asarray(cloud.origin, float),
            float(time),
        )

    def mark_target(self, points: ArrayLike, camera: ArrayLike, time: float) -> None:
        """Cubes of the target ``points`` become TARGET; cubes on the optical rays from the
        view point ``camera`` to them become IGNORED."""
        self._map.mark_target(
            _points3(points).astype(np.float32), _points3(camera, "camera")[0], float(time)
        )

    def update_pose(self, camera: ArrayLike, time: float) -> int:
        """Move the vehicle without a cloud and apply vanishing; returns the cubes dropped."""
        self._map.update_pose(_points3(camera, "camera")[0], float(time))
        return int(self._map.vanish())

    def state_at(self, points: ArrayLike) -> NDArray[np.uint8]:
        """:class:`CubeState` code of the cube of each (N, 3) point."""
        return self._map.state_at(_points3(points))

    def along(self, a: ArrayLike, b: ArrayLike) -> Cubes:
        """Every cube from the cube of a to the cube of b, in order (UNKNOWN rows for cubes
        not stored)."""
        return Cubes(**self._map.along(_points3(a, "a")[0], _points3(b, "b")[0]))

    def in_box(self, lo: ArrayLike, hi: ArrayLike) -> Cubes:
        """The stored cubes whose centres lie in the axis-aligned box [lo, hi]."""
        return Cubes(**self._map.in_box(_points3(lo, "lo")[0], _points3(hi, "hi")[0]))

    def cubes(self) -> Cubes:
        return Cubes(**self._map.cubes())

    def __len__(self) -> int:
        return int(self._map.size)

    @property
    def odometer(self) -> float:
        """Distance travelled by the camera so far (m)."""
        return float(self._map.odometer)

    def save(self, path: str | Path) -> Path:
        """Write the cube map file described in this module's docstring."""
        c = self.cubes()
        table = np.column_stack(
            [c.centres, c.states, c.inliers, c.last_camera, c.last_time, c.last_odometer]
        )
        names = ", ".join(f"{s.value} {s.name.lower()}" for s in CubeState)
        header = "\n".join(
            [
                FORMAT_TAG,
                f"cube_size {self.config.cube_size!r}",
                f"obstacle_threshold {self.config.obstacle_threshold}",
                f"odometer {self.odometer!r}",
                f"time {float(self._map.time)!r}",
                f"states {names}",
                "columns x y z state inliers cam_x cam_y cam_z last_time last_odometer",
            ]
        )
        path = Path(path)
        with atomic_write(path) as f:  # old file or complete new one, never torn
            np.savetxt(
                f,
                table,
                fmt=["%.6f"] * 3 + ["%d", "%d"] + ["%.6f"] * 3 + ["%.6f", "%.6f"],
                header=header,
            )
        return path

    @classmethod
    def load(cls, path: str | Path, config: CubeConfig | None = None) -> CubeMap:
        """Read a cube map file; the cube size and threshold come from its header."""
        path = Path(path)
        if not path.is_file():
            raise DataFormatError(path, "cube map file not found")
        meta: dict[str, str] = {}
        lines = read_text_file(path, "cube map file").splitlines()
        if not lines or lines[0].lstrip("# ").strip() != FORMAT_TAG:
            raise DataFormatError(
                path, f"not a cube map file (first line must be '# {FORMAT_TAG}')", 1
            )
        for line in lines:
            if line.startswith("#"):
                key, _, value = line.lstrip("# ").partition(" ")
                meta[key] = value
        try:
            size = float(meta["cube_size"])
            threshold = int(meta["obstacle_threshold"])
            odometer = float(meta.get("odometer", 0.0))
            clock = float(meta.get("time", 0.0))
        except (KeyError, ValueError):
            raise DataFormatError(
                path, "header lacks a valid cube_size, obstacle_threshold, odometer or time"
            ) from None
        if not (np.isfinite(size) and size > 0 and threshold >= 1):
            raise DataFormatError(path, f"bad cube_size {size} or obstacle_threshold {threshold}")
        if not (np.isfinite(odometer) and np.isfinite(clock)):
            raise DataFormatError(path, f"bad odometer {odometer} or time {clock}")
        base = config or CubeConfig()
        try:
            out = cls(base.model_copy(update={"cube_size": size, "obstacle_threshold": threshold}))
        except ValueError as exc:
            raise DataFormatError(path, f"bad header: {exc}") from None
        table, numbers = read_numeric_table(path, 10)
        states = table[:, 3]
        bad = np.flatnonzero(
            (states != np.round(states)) | (states < 0) | (states > max(CubeState))
        )
        if len(bad):
            raise DataFormatError(
                path, f"bad state code {table[bad[0], 3]:g}", int(numbers[bad[0]])
            )
        counts = table[:, 4]
        bad = np.flatnonzero((counts != np.round(counts)) | (counts < 0) | (counts >= 2**32))
        if len(bad):
            raise DataFormatError(
                path, f"bad inlier count {counts[bad[0]]:g}", int(numbers[bad[0]])
            )
        try:
            out._map.restore(
                table[:, :3],
                states.astype(np.uint8),
                table[:, 4].astype(np.uint32),
                table[:, 5:8].astype(np.float32),
                table[:, 8].copy(),
                table[:, 9].copy(),
            )
        except ValueError as exc:  # e.g. a cube outside the map's key range
            raise DataFormatError(path, str(exc)) from None
        out._map.set_clock(odometer, clock)
        return out
