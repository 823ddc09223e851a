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
  filters). Same guarantee, less space lost. (The inspection scenario failed with it
  at 0.4 m/s, "trajectory still leaves the free space after 6 refinements": not the
  growth, but waypoint routes whose straight segments were blocked, which refining
  cannot fix: the planner's exact ends were unchecked, and scan routes made on an
  older map were flown on a newer one; see GridPlanner and route_through.)

``boundary_margin``: the workspace box's faces count as obstacles, exactly: the vehicle's
centre stays in the inner box, the radius inside the side faces and the half-height
inside floor and ceiling. Cubes wholly outside it are blocked; a cube partly outside it
(an *edge* cube) stays free in the mask, and :meth:`PlanningGrid.is_free`,
:meth:`PlanningGrid.segment_blocked` and :meth:`PlanningGrid.centre_of` keep points,
segments and waypoints in it inside the inner box. Blocking whole cubes there lost up
to a cube along each face: at 10 cm the 0.354 m radius blocked 4 cubes (0.4 m) where the
exact margin leaves the 4th cube's outer 4.6 cm free, and the docking scenario's way
between its box (cubes from y = 0.8 m) and the wall, a 9.2 cm band of centres across
the cube boundary y = 0.4 m, had no whole cube.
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
    ``obstacles`` is the mask before growing. With the boundary margin, ``inner`` is the
    box (rows lo, hi) the vehicle's centre must stay in and ``edge`` marks the cubes
    partly outside it (not around the vehicle): a point there is free only inside."""

    lo: NDArray[np.float64]
    cube_size: float
    obstacles: NDArray[np.bool_]
    blocked: NDArray[np.bool_]
    inner: NDArray[np.float64] | None = None
    edge: NDArray[np.bool_] | None = None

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
            # The outside grown by the vehicle, exactly: the centre stays in the inner box,
            # the radius (half-height) inside the side faces (floor and ceiling). A cube
            # wholly outside it is blocked; one partly outside (the 0.3-0.4 m cube for the
            # 0.354 m radius at 10 cm: a whole-cube margin would block it) is an edge cube,
            # free inside the inner box only (is_free, segment_blocked, centre_of).
            reach = np.array([vehicle.horizontal_radius] * 2 + [vehicle.half_height])
            inner = np.stack([grid.lo + reach, grid.hi - reach])
            out = np.zeros(src.shape, bool)
            edge = np.zeros(src.shape, bool)
            for axis in range(3):
                c_lo = grid.lo[axis] + cube_size * np.arange(src.shape[axis])
                c_hi = c_lo + cube_size
                tol = 1e-9 * cube_size
                out_k = (c_hi <= inner[0, axis] + tol) | (c_lo >= inner[1, axis] - tol)
                part_k = ~out_k & ((c_lo < inner[0, axis] - tol) | (c_hi > inner[1, axis] + tol))
                shape = [1, 1, 1]
                shape[axis] = -1
                out |= out_k.reshape(shape)
                edge |= part_k.reshape(shape)
            edge &= ~out
            for sl in around:
                out[sl] = edge[sl] = False
            blocked |= out
            grid.inner, grid.edge = inner, edge & ~blocked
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
        """Cell centres; of an edge cube (boundary margin), the centre of its part inside
        the inner box (its own centre may be outside: 0.35 m for the 0.354 m radius)."""
        c = np.asarray(cells, float).reshape(-1, 3)
        out = self.lo + (c + 0.5) * self.cube_size
        on_edge = self._on_edge(c.astype(np.int64))
        if on_edge.any():
            assert self.inner is not None
            lo = np.maximum(self.lo + c[on_edge] * self.cube_size, self.inner[0])
            hi = np.minimum(self.lo + (c[on_edge] + 1) * self.cube_size, self.inner[1])
            out[on_edge] = 0.5 * (lo + hi)
        return out

    def _on_edge(self, cells: NDArray[np.int64]) -> NDArray[np.bool_]:
        out = np.zeros(len(cells), bool)
        if self.edge is not None:
            ok = self.inside(cells)
            out[ok] = self.edge[tuple(cells[ok].T)]
        return out

    def _in_inner(self, points: NDArray[np.float64]) -> NDArray[np.bool_]:
        if self.inner is None:
            return np.ones(len(points), bool)
        tol = 1e-9 * self.cube_size
        return np.all((points >= self.inner[0] - tol) & (points <= self.inner[1] + tol), axis=1)

    def inside(self, cells: NDArray[np.int64]) -> NDArray[np.bool_]:
        return np.all((cells >= 0) & (cells < np.array(self.shape)), axis=1)

    def is_free(self, points: ArrayLike, grown: bool = True) -> NDArray[np.bool_]:
        """Per point: inside the workspace and in a free cell (of the grown mask)."""
        cells = self.cell_of(points)
        ok = self.inside(cells)
        mask = self.blocked if grown else self.obstacles
        out = np.zeros(len(cells), bool)
        out[ok] = ~mask[tuple(cells[ok].T)]
        if grown:  # an edge cube of the boundary margin: inside the inner box only
            p = np.asarray(points, float).reshape(-1, 3)
            out &= ~self._on_edge(cells) | self._in_inner(p)
        return out

    def segment_cells(self, a: ArrayLike, b: ArrayLike) -> NDArray[np.int64]:
        """Every cell whose inside the straight segment from ``a`` to ``b`` passes
        through, exactly (no sampling step to slip between), and the cells of its ends:
        the cells of the stretches between two crossings of cell boundary planes. A cell
        the segment only touches, at an edge or corner where it passes from one cell to a
        diagonal neighbour, does not count: the closed volumes of the cells it passes
        through keep the vehicle's clearance, and the C++ planner's ``LineOfSight``
        (the shortcut) accepts such a line whenever rounding breaks the tie of its
        crossings. A segment lying in a boundary plane gets the cells :meth:`is_free`
        gives its points. Cells may lie outside the grid."""
        stretches, ends, _ = self._traversal(a, b)
        return np.unique(np.concatenate([stretches, ends]), axis=0)

    def _traversal(
        self, a: ArrayLike, b: ArrayLike
    ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
        """(cells of the m stretches between plane crossings, cells of the two ends,
        points (m + 1, 3) bounding the stretches)."""
        pa, pb = np.asarray(a, float).reshape(3), np.asarray(b, float).reshape(3)
        ga, gb = (pa - self.lo) / self.cube_size, (pb - self.lo) / self.cube_size
        d = gb - ga
        crossings = [np.zeros(0)]
        for k in range(3):
            if abs(d[k]) > 1e-12:
                lo, hi = sorted((ga[k], gb[k]))
                planes = np.arange(np.floor(lo) + 1.0, np.ceil(hi))
                crossings.append((planes - ga[k]) / d[k])
        t = np.concatenate([[0.0], np.sort(np.concatenate(crossings)), [1.0]])
        # crossings a rounding error apart are one (through an edge or a corner)
        keep = np.concatenate([[True], np.diff(t) > 1e-9])
        keep[-1] = True
        knots = t[keep]
        if len(knots) > 2 and knots[-1] - knots[-2] <= 1e-9:
            knots = np.delete(knots, -2)
        mids = 0.5 * (knots[:-1] + knots[1:])
        stretches = np.floor(ga + mids[:, None] * d).astype(np.int64)
        ends = np.floor(np.stack([ga, gb])).astype(np.int64)
        return stretches, ends, pa + knots[:, None] * (pb - pa)

    def segment_blocked(self, a: ArrayLike, b: ArrayLike) -> NDArray[np.int64]:
        """The cells of :meth:`segment_cells` that are blocked (grown) or outside the
        grid, and the edge cubes (boundary margin) it crosses outside the inner box."""
        stretches, end_cells, ends = self._traversal(a, b)
        cells = np.unique(np.concatenate([stretches, end_cells]), axis=0)
        ok = self.inside(cells)
        ok[ok] = ~self.blocked[tuple(cells[ok].T)]
        if self.edge is None:
            return cells[~ok]
        # a stretch lies inside the (convex) inner box when both its ends do
        out = ~(self._in_inner(ends[:-1]) & self._in_inner(ends[1:]))
        edge_out = stretches[out & self._on_edge(stretches)]
        return np.unique(np.concatenate([cells[~ok], edge_out]), axis=0)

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
