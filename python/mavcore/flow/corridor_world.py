"""The corridors of thesis 2.3 as plan-view worlds: walls given as polylines ``y(x)``
of the left (y < centre) and right wall, with clearance, wall features and line of
sight. World frame of (1.1): x along the corridor, y to the right, z down."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Corridor:
    """Walls from knots: ``x`` (m), free ``width`` (m) and ``centre`` (m, y of the centre
    line), linear in between."""

    x: tuple[float, ...]
    width: tuple[float, ...]
    centre: tuple[float, ...]
    name: str = "corridor"

    def __post_init__(self) -> None:
        if not (len(self.x) == len(self.width) == len(self.centre)) or len(self.x) < 2:
            raise ValueError("corridor knots x, width, centre must have the same length >= 2")
        if np.any(np.diff(self.x) <= 0):
            raise ValueError("corridor knots must have increasing x")
        if min(self.width) <= 0:
            raise ValueError("corridor width must be positive")

    @property
    def length(self) -> float:
        return self.x[-1] - self.x[0]

    def width_at(self, x: NDArray | float) -> NDArray | float:
        return np.interp(x, self.x, self.width)

    def centre_at(self, x: NDArray | float) -> NDArray | float:
        return np.interp(x, self.x, self.centre)

    def walls(self) -> tuple[FloatArray, FloatArray]:
        """Left and right wall polylines, (n, 2) arrays of (x, y)."""
        x = np.asarray(self.x, float)
        c = np.asarray(self.centre, float)
        w = np.asarray(self.width, float)
        return np.column_stack([x, c - w / 2]), np.column_stack([x, c + w / 2])

    def segments(self) -> FloatArray:
        """All wall segments (m, 2, 2) (left first)."""
        segs: list[FloatArray] = []
        for wall in self.walls():
            segs.extend(np.stack([wall[:-1], wall[1:]], axis=1))
        return np.array(segs)

    def clearance(self, xy: NDArray) -> FloatArray:
        """Distance (m) of each (x, y) to the nearest wall; negative outside the corridor."""
        P = np.atleast_2d(np.asarray(xy, float))
        segs = self.segments()
        a, b = segs[:, 0], segs[:, 1]
        ab = b - a
        t = np.clip(
            np.einsum("pmk,mk->pm", P[:, None, :] - a[None], ab) / np.sum(ab**2, axis=1), 0, 1
        )
        closest = a[None] + t[..., None] * ab[None]
        d = np.min(np.linalg.norm(P[:, None, :] - closest, axis=2), axis=1)
        x = P[:, 0]
        inside = np.abs(P[:, 1] - self.centre_at(x)) <= self.width_at(x) / 2
        return np.where(inside, d, -d)

    def sample_wall_points(
        self, rng: np.random.Generator, density: float, z_range: tuple[float, float] = (-0.5, 0.5)
    ) -> tuple[FloatArray, NDArray[np.int8]]:
        """Random feature points on both walls (``density`` per metre of wall), with a
        side label (-1 left, +1 right)."""
        pts, sides = [], []
        for side, wall in zip((-1, 1), self.walls()):
            seg_len = np.linalg.norm(np.diff(wall, axis=0), axis=1)
            cum = np.concatenate([[0.0], np.cumsum(seg_len)])
            n = rng.poisson(density * cum[-1])
            s = np.sort(rng.uniform(0, cum[-1], n))
            xy = np.column_stack([np.interp(s, cum, wall[:, 0]), np.interp(s, cum, wall[:, 1])])
            z = rng.uniform(*z_range, n)
            pts.append(np.column_stack([xy, z]))
            sides.append(np.full(n, side, np.int8))
        return np.concatenate(pts), np.concatenate(sides)

    def visible(self, position: NDArray, points: NDArray, max_range: float) -> NDArray[np.bool_]:
        """Points within range whose line of sight (in plan view) crosses no wall."""
        p = np.asarray(position, float)[:2]
        q = np.asarray(points, float)[:, :2]
        rel = q - p
        in_range = np.linalg.norm(rel, axis=1) <= max_range
        segs = self.segments()
        a, e = segs[:, 0], segs[:, 1] - segs[:, 0]
        # Solve p + t rel = a + u e for every (point, segment) pair.
        denom = rel[:, None, 0] * e[None, :, 1] - rel[:, None, 1] * e[None, :, 0]
        ap = a[None] - p[None, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (ap[..., 0] * e[None, :, 1] - ap[..., 1] * e[None, :, 0]) / denom
            u = (ap[..., 0] * rel[:, None, 1] - ap[..., 1] * rel[:, None, 0]) / denom
        blocked = (np.abs(denom) > 1e-12) & (t > 1e-9) & (t < 1 - 1e-6) & (u >= 0) & (u <= 1)
        return in_range & ~blocked.any(axis=1)


CORRIDORS: dict[str, Corridor] = {
    # 2 m <-> 1 m several times with centre shifts (Figs 2.7-2.9).
    "thesis": Corridor(
        x=(0, 4, 5.5, 8.5, 10, 13, 14.5, 17.5, 19, 25),
        width=(2, 2, 1, 1, 2, 2, 1, 1, 2, 2),
        centre=(0, 0, 0.3, 0.3, 0, 0, -0.3, -0.3, 0.2, 0.2),
        name="thesis",
    ),
    # Narrower, with sideways path deviations (Figs 2.10-2.11).
    "narrow": Corridor(
        x=(0, 3, 4.5, 7, 8.5, 11, 12.5, 15, 16.5, 19, 20.5, 25),
        width=(1.6, 1.6, 1.0, 1.0, 1.4, 1.4, 0.9, 0.9, 1.4, 1.4, 1.0, 1.0),
        centre=(0, 0, 0.4, 0.4, -0.2, -0.2, 0.3, 0.3, -0.3, -0.3, 0.2, 0.2),
        name="narrow",
    ),
}


def corridor_min_width(corridor: Corridor) -> float:
    return float(min(corridor.width))


def corridor_max_width(corridor: Corridor) -> float:
    return float(max(corridor.width))
