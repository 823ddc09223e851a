"""OctoMap occupancy of the sampled clouds (free space by ray casting), thesis 3.5.3."""

from __future__ import annotations

from enum import IntEnum
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore import _core
from mavcore.errors import DataFormatError
from mavcore.mapping.cloud import PointCloud
from mavcore.mapping.config import OccupancyConfig


class Occupancy(IntEnum):
    UNKNOWN = 0
    FREE = 1
    OCCUPIED = 2


def _points3(points: ArrayLike, name: str = "points") -> NDArray[np.float64]:
    p = np.asarray(points, dtype=float)
    if p.ndim == 1 and p.shape == (3,):
        p = p[None]
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"{name} must be (3,) or (N, 3), got shape {p.shape}")
    return np.ascontiguousarray(p)


class OccupancyMap:
    """Probabilistic octree of the space (OctoMap); ``.bt``/``.ot`` files open in octovis.

    Thread-safe: a mapping thread may insert while a planner thread queries (the C++
    calls release the GIL and lock the map)."""

    def __init__(
        self, config: OccupancyConfig | None = None, _tree: _core.OccupancyMap | None = None
    ):
        self.config = config or OccupancyConfig()
        self._tree = _tree if _tree is not None else _core.OccupancyMap(self.config.to_core())

    def insert(self, cloud: PointCloud) -> None:
        """Insert a world cloud from its sensor origin (rays clear the cells they cross)."""
        self._tree.insert(
            np.ascontiguousarray(cloud.points, dtype=np.float32), np.asarray(cloud.origin, float)
        )

    def state_at(self, points: ArrayLike) -> NDArray[np.uint8]:
        """:class:`Occupancy` code of each (N, 3) point."""
        return self._tree.at(_points3(points))

    def along(self, a: ArrayLike, b: ArrayLike) -> tuple[NDArray[np.uint8], NDArray[np.float64]]:
        """(codes (K,), centres (K, 3)) of the cells from the cell of a to that of b."""
        return self._tree.along(_points3(a, "a")[0], _points3(b, "b")[0])

    def cells(self, state: Occupancy = Occupancy.OCCUPIED) -> NDArray[np.float64]:
        """(N, 3) centres of the occupied (or free) cells at the map resolution."""
        if state == Occupancy.UNKNOWN:
            raise ValueError("unknown space is not stored; ask for FREE or OCCUPIED cells")
        return self._tree.cells(_core.Occupancy(int(state)))

    @property
    def resolution(self) -> float:
        return self._tree.resolution

    @property
    def memory_bytes(self) -> int:
        return self._tree.memory_bytes

    @property
    def num_leaves(self) -> int:
        return self._tree.num_leaves

    def save(self, path: str | Path) -> Path:
        """Write OctoMap's ``.bt`` (binary occupancy) or ``.ot`` (full probabilities)."""
        path = Path(path)
        if path.suffix not in (".bt", ".ot"):
            raise ValueError(f"occupancy files end in .bt or .ot, got {path.name}")
        path.parent.mkdir(parents=True, exist_ok=True)
        self._tree.save(str(path))
        return path

    @classmethod
    def load(cls, path: str | Path) -> OccupancyMap:
        """Read a ``.bt`` or ``.ot`` file (ours or from any OctoMap tool)."""
        path = Path(path)
        if not path.is_file():
            raise DataFormatError(path, "occupancy file not found")
        try:
            tree = _core.OccupancyMap.load(str(path))
        except RuntimeError as exc:
            raise DataFormatError(path, str(exc)) from None
        return cls(OccupancyConfig(resolution=tree.resolution), _tree=tree)
