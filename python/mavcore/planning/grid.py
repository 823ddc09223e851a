"""The planner's view of the cube map (thesis 3.5.3): a dense boolean grid over the
workspace, aligned with the cube map's cubes, obstacles grown by the vehicle's size.

Blocked before growing: OBSTACLE and TARGET cubes (a target is a physical object), and
UNKNOWN cubes when asked. FREE, OCCUPIED (fewer inliers than the obstacle threshold: the
thesis' outlier filter) and IGNORED cubes are flyable. Growing: every cube within
``ceil(radius / cube_size)`` cubes along each axis of a blocked one is blocked (a box
dilation), so a vehicle centre in a free cell is at least that far from every blocked
cube's volume (the L-infinity distance to a box bounds the Euclidean one from below).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

from mavcore.mapping.cubes import CubeMap, CubeState
from mavcore.planning.config import VehicleShape

BLOCKING = (CubeState.OBSTACLE, CubeState.TARGET)


def inflation_cells(vehicle: VehicleShape, cube_size: float) -> tuple[int, int, int]:
    """Cubes to grow along x, y, z."""
    k_h = int(np.ceil(vehicle.horizontal_radius / cube_size - 1e-9))
    k_v = int(np.ceil(vehicle.half_height / cube_size - 1e-9))
    return k_h, k_h, k_v


@dataclass
class PlanningGrid:
    """``blocked[ix, iy, iz]`` for the cube whose lower corner is ``lo + i cube_size``;
    ``obstacles`` is the mask before growing."""

    lo: NDArray[np.float64]
    cube_size: float
    obstacles: NDArray[np.bool_]
    blocked: NDArray[np.bool_]

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(self.blocked.shape)  # type: ignore[return-value]

    @property
    def hi(self) -> NDArray[np.float64]:
        return self.lo + self.cube_size * np.array(self.shape)

    @classmethod
    def from_mask(
        cls,
        obstacles: ArrayLike,
        lo: ArrayLike,
        cube_size: float,
        vehicle: VehicleShape | None = None,
        free_around: ArrayLike | None = None,
    ) -> PlanningGrid:
        """Grow an obstacle mask by the vehicle. ``free_around``: positions (N, 3) whose
        cells are cleared before growing (used for the vehicle's own volume, which its
        camera never sees but which it occupies, so it is empty)."""
        obst = np.asarray(obstacles, dtype=bool).copy()
        if obst.ndim != 3:
            raise ValueError(f"obstacle mask must be 3-D, got shape {obst.shape}")
        grid = cls(np.asarray(lo, float).reshape(3), float(cube_size), obst, obst)
        k = inflation_cells(vehicle or VehicleShape(), cube_size)
        if free_around is not None:
            for p in np.asarray(free_around, float).reshape(-1, 3):
                c = grid.cell_of(p[None])[0]
                sl = tuple(slice(max(c[i] - k[i], 0), max(c[i] + k[i] + 1, 0)) for i in range(3))
                grid.obstacles[sl] = False
        size = tuple(2 * ki + 1 for ki in k)
        grid.blocked = ndimage.maximum_filter(
            grid.obstacles.view(np.uint8), size=size, mode="constant", cval=0
        ).astype(bool)
        return grid

    @classmethod
    def from_cube_map(
        cls,
        cubes: CubeMap,
        lo: ArrayLike,
        hi: ArrayLike,
        vehicle: VehicleShape | None = None,
        block_unknown: bool = False,
        free_around: ArrayLike | None = None,
    ) -> PlanningGrid:
        """The workspace box [lo, hi] (snapped outwards to the cube map's cube
        boundaries) as a grown grid; see the module docstring for what blocks."""
        cs = cubes.config.cube_size
        lo_c = np.floor(np.asarray(lo, float) / cs + 1e-9) * cs
        hi_c = np.ceil(np.asarray(hi, float) / cs - 1e-9) * cs
        shape = np.maximum(np.round((hi_c - lo_c) / cs).astype(int), 1)
        stored = cubes.in_box(lo_c, hi_c)
        idx = np.floor((stored.centres - lo_c) / cs).astype(int)
        inside = np.all((idx >= 0) & (idx < shape), axis=1)
        idx, states = idx[inside], stored.states[inside]
        mask = np.full(tuple(shape), bool(block_unknown))
        blocking = np.isin(states, BLOCKING)
        mask[tuple(idx.T)] = blocking
        return cls.from_mask(mask, lo_c, cs, vehicle, free_around)

    # ------------------------------------------------------------------ queries
    def cell_of(self, points: ArrayLike) -> NDArray[np.int64]:
        p = np.asarray(points, float).reshape(-1, 3)
        return np.floor((p - self.lo) / self.cube_size).astype(np.int64)

    def centre_of(self, cells: ArrayLike) -> NDArray[np.float64]:
        c = np.asarray(cells, float).reshape(-1, 3)
        return self.lo + (c + 0.5) * self.cube_size

    def inside(self, cells: NDArray[np.int64]) -> NDArray[np.bool_]:
        return np.all((cells >= 0) & (cells < np.array(self.shape)), axis=1)

    def is_free(self, points: ArrayLike, grown: bool = True) -> NDArray[np.bool_]:
        """Per point: inside the workspace and in a free cell (of the grown mask)."""
        cells = self.cell_of(points)
        ok = self.inside(cells)
        mask = self.blocked if grown else self.obstacles
        out = np.zeros(len(cells), bool)
        out[ok] = ~mask[tuple(cells[ok].T)]
        return out

    def segment_free(self, a: ArrayLike, b: ArrayLike, step: float | None = None) -> bool:
        """Samples every quarter cube (or ``step``) along the segment."""
        a, b = np.asarray(a, float), np.asarray(b, float)
        h = step or 0.25 * self.cube_size
        n = max(int(np.ceil(np.linalg.norm(b - a) / h)), 1)
        u = np.linspace(0.0, 1.0, n + 1)[:, None]
        return bool(self.is_free(a + u * (b - a)).all())

    def nearest_free(self, point: ArrayLike, max_cells: int = 20) -> NDArray[np.float64] | None:
        """Centre of the free cell nearest to ``point`` (None within ``max_cells``)."""
        c = self.cell_of(point)[0]
        sl = tuple(
            slice(max(c[i] - max_cells, 0), min(c[i] + max_cells + 1, self.shape[i]))
            for i in range(3)
        )
        free = np.argwhere(~self.blocked[sl])
        if len(free) == 0:
            return None
        cells = free + np.array([s.start for s in sl])
        centres = self.centre_of(cells)
        d = np.linalg.norm(centres - np.asarray(point, float).reshape(3), axis=1)
        return centres[int(np.argmin(d))]
