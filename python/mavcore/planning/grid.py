"""The planner's view of the cube map (thesis 3.5.3): a dense boolean grid over the
workspace, aligned with the cube map's cubes, obstacles grown by the vehicle's size.

Blocked before growing: OBSTACLE and TARGET cubes (a target is a physical object), and
UNKNOWN cubes when asked. FREE, OCCUPIED (fewer inliers than the obstacle threshold: the
thesis' outlier filter) and IGNORED cubes are flyable. Growing (``growth``):

- ``"box"`` (default): every cube within ``ceil(radius / cube_size)`` cubes along each
  axis of a blocked one is blocked (a box dilation), so a vehicle centre in a free cell
  is at least that far from every blocked cube's volume (the L-infinity distance to a
  box bounds the Euclidean one from below). It also blocks the x-y corners of the box,
  up to sqrt(2) x the radius away: a goal 0.42 m diagonally from a pillar's corner is
  unreachable for the 0.354 m radius (the one failed run of planning_bench's random
  room runs).
- ``"cylinder"``: a cube is blocked when its volume comes closer to a blocked cube's
  volume than the horizontal radius (Euclidean, in x-y) while also closer than the
  half-height in z: the Minkowski sum of the cube with the vertical cylinder that holds
  the vehicle in any yaw, grown as the union of a few boxes (separable maximum
  filters). Same guarantee, less space lost; not the default because the inspection
  scenario then fails at 0.4 m/s (the quintic through a detour round the box on the
  wall keeps leaving the tighter free space: "trajectory still leaves the free space
  after 6 refinements", then escapes), where the box growth succeeds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

from mavcore.mapping.cubes import CubeMap, CubeState
from mavcore.planning.config import VehicleShape

BLOCKING = (CubeState.OBSTACLE, CubeState.TARGET)
# the 8 sign combinations (-1 / +1 per axis) that nudge a point into each cell around it
_CORNER_NUDGES = np.array(np.meshgrid(*[[-1.0, 1.0]] * 3, indexing="ij")).reshape(3, -1).T


def inflation_cells(vehicle: VehicleShape, cube_size: float) -> tuple[int, int, int]:
    """Cubes to grow along x, y, z (the growth's extent along each axis)."""
    k_h = int(np.ceil(vehicle.horizontal_radius / cube_size - 1e-9))
    k_v = int(np.ceil(vehicle.half_height / cube_size - 1e-9))
    return k_h, k_h, k_v


def inflation_boxes(
    vehicle: VehicleShape, cube_size: float, growth: str = "box"
) -> list[tuple[int, int, int]]:
    """Half-sizes in cubes (along x, y, z) of the boxes whose union is the growth. For
    the cylinder: the offsets (di, dj) whose cube volumes are less than the horizontal
    radius apart, ``hypot(max(|di| - 1, 0), max(|dj| - 1, 0)) < radius / cube_size``,
    for |dk| up to the vertical extent; one box per row |dj| = j whose half-width w(j)
    is wider than the next row's (the narrower rows' boxes contain the rest)."""
    k_h, _, k_v = inflation_cells(vehicle, cube_size)
    if growth == "box":
        return [(k_h, k_h, k_v)]
    if growth != "cylinder":
        raise ValueError(f"growth must be 'box' or 'cylinder', got {growth!r}")
    r = vehicle.horizontal_radius / cube_size - 1e-9
    widths = []
    for j in range(k_h + 1):
        b = max(j - 1, 0)
        a_max = int(np.floor(np.sqrt(max(r * r - b * b, 0.0))))
        if a_max * a_max + b * b >= r * r:  # strict: volumes exactly r apart are clear
            a_max -= 1
        widths.append(a_max + 1 if a_max >= 0 else 0)
    return [(widths[j], j, k_v) for j in range(k_h + 1) if j == k_h or widths[j] > widths[j + 1]]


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
        boundary_margin: bool = False,
        growth: str = "box",
    ) -> PlanningGrid:
        """Grow an obstacle mask by the vehicle (``growth``: see the module docstring).
        ``free_around``: positions (N, 3) whose cells are cleared before growing (used
        for the vehicle's own volume, which its camera never sees but which it occupies,
        so it is empty). ``boundary_margin``:
        the space outside the grid's box counts as an obstacle too, so the cubes whose
        volume is within the vehicle's radius of a side face (its half-height of the
        floor or ceiling) are blocked, except around the ``free_around`` positions
        (a vehicle that is inside that margin can still plan its way out)."""
        obst = np.asarray(obstacles, dtype=bool).copy()
        if obst.ndim != 3:
            raise ValueError(f"obstacle mask must be 3-D, got shape {obst.shape}")
        grid = cls(np.asarray(lo, float).reshape(3), float(cube_size), obst, obst)
        vehicle = vehicle or VehicleShape()
        k = inflation_cells(vehicle, cube_size)
        around = []
        if free_around is not None:
            for p in np.asarray(free_around, float).reshape(-1, 3):
                c = grid.cell_of(p[None])[0]
                sl = tuple(slice(max(c[i] - k[i], 0), max(c[i] + k[i] + 1, 0)) for i in range(3))
                grid.obstacles[sl] = False
                around.append(sl)
        src = grid.obstacles.view(np.uint8)
        blocked = np.zeros(src.shape, bool)
        for w, j, kz in inflation_boxes(vehicle, cube_size, growth):
            size = (2 * w + 1, 2 * j + 1, 2 * kz + 1)
            blocked |= ndimage.maximum_filter(src, size=size, mode="constant", cval=0) > 0
        if boundary_margin:
            # The outside grown by the cylinder: a slab of k cubes inside each face (the
            # cube k cubes in is k x cube_size >= the radius / half-height away).
            margin = np.zeros(src.shape, bool)
            for axis, kk in enumerate(k):
                index: list[slice] = [slice(None)] * 3
                index[axis] = slice(0, kk)
                margin[tuple(index)] = True
                index[axis] = slice(max(src.shape[axis] - kk, 0), None)
                margin[tuple(index)] = True
            for sl in around:
                margin[sl] = False
            blocked |= margin
        grid.blocked = blocked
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
        boundary_margin: bool = False,
        growth: str = "box",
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
        return cls.from_mask(mask, lo_c, cs, vehicle, free_around, boundary_margin, growth)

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

    def segment_cells(self, a: ArrayLike, b: ArrayLike) -> NDArray[np.int64]:
        """Every cell the straight segment from ``a`` to ``b`` passes through, exactly
        (no sampling step to slip between): the cells of ``a``, of ``b`` and of the
        midpoint of every stretch between two crossings of a cell boundary plane, and
        where it crosses an edge or a corner of cells, every cell meeting there (as the
        C++ planner's ``LineOfSight`` does). A segment lying in a boundary plane gets the
        cells :meth:`is_free` gives its points. Cells may lie outside the grid."""
        ga = (np.asarray(a, float).reshape(3) - self.lo) / self.cube_size
        gb = (np.asarray(b, float).reshape(3) - self.lo) / self.cube_size
        d = gb - ga
        crossings = [np.zeros(0)]
        for k in range(3):
            if abs(d[k]) > 1e-12:
                lo, hi = sorted((ga[k], gb[k]))
                planes = np.arange(np.floor(lo) + 1.0, np.ceil(hi))
                crossings.append((planes - ga[k]) / d[k])
        t = np.unique(np.concatenate(crossings))
        t = t[(t > 1e-12) & (t < 1.0 - 1e-12)]
        knots = np.concatenate([[0.0], t, [1.0]])
        mids = 0.5 * (knots[:-1] + knots[1:])
        # each crossing point nudged a hair both ways along the axes it crosses a plane
        # of (several at an edge or corner): the cells meeting there
        cross = ga + t[:, None] * d
        crossed = (np.abs(cross - np.round(cross)) < 1e-9) & (np.abs(d) > 1e-12)
        at = cross[:, None, :] + 1e-7 * _CORNER_NUDGES[None] * crossed[:, None, :]
        pts = np.concatenate([ga[None], gb[None], ga + mids[:, None] * d, at.reshape(-1, 3)])
        return np.unique(np.floor(pts).astype(np.int64), axis=0)

    def segment_blocked(self, a: ArrayLike, b: ArrayLike) -> NDArray[np.int64]:
        """The cells of :meth:`segment_cells` that are blocked (grown) or outside."""
        cells = self.segment_cells(a, b)
        ok = self.inside(cells)
        ok[ok] = ~self.blocked[tuple(cells[ok].T)]
        return cells[~ok]

    def segment_free(self, a: ArrayLike, b: ArrayLike) -> bool:
        """The straight segment from ``a`` to ``b`` crosses only free cells of the grown
        mask, inside the workspace (exact: :meth:`segment_cells`)."""
        return len(self.segment_blocked(a, b)) == 0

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
