"""Scenes of textured primitives and exact ray casting against them.

Three primitives build every scene: :class:`TexturedPlane` (a rectangle: room walls,
floor, ceiling, posters, rugs), :class:`Box` (six outward-facing rectangles, turned
about the vertical) and :class:`Cylinder` (vertical, with caps). Each carries a
:class:`Material`: how bright and how textured it looks to the colour camera, and how it
returns the Kinect's infrared pattern (dark and shiny surfaces give no depth). A :class:`Scene`
compiles them into flat arrays so that one camera frame is cast with a handful of
vectorized numpy operations per surface, restricted to the pixels inside the surface's
projected bounding box.

World frame: z up (gravity along -z), metres.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Union

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore.camera import PinholeCamera
from mavcore.synth.textures import Texture, photo_texture

Vec3 = tuple[float, float, float]

# Rays are ignored closer than this to the optical centre (avoids the 1/z blow-up).
NEAR_CLIP_M = 1e-3
# Fixed room lighting: mostly from above, so walls, floor and box faces differ in brightness.
# Vertex pairs of the edges of a rectangle (corners()) and of a box (_cylinder_corners).
_RECT_EDGES = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])
_BOX_EDGES = np.array(
    [[0, 1], [2, 3], [4, 5], [6, 7], [0, 2], [1, 3], [4, 6], [5, 7], [0, 4], [1, 5], [2, 6], [3, 7]]
)
_LIGHT_DIR = np.array([0.35, 0.25, 1.0]) / np.linalg.norm([0.35, 0.25, 1.0])
_AMBIENT = 0.55


def _unit(v: ArrayLike) -> NDArray[np.float64]:
    v = np.asarray(v, dtype=float).reshape(3)
    n = np.linalg.norm(v)
    if n < 1e-12:
        raise ValueError("axis vector must be non-zero")
    return v / n


@dataclass(frozen=True)
class Material:
    """Reflectance of a surface for the colour camera and for the Kinect's IR projector.

    ``albedo`` scales the photograph's colours (a dark surface: 0.1-0.3); ``contrast``
    scales the texture about its mean colour (a weakly textured painted wall or
    whiteboard: 0.05-0.2). ``ir_reflectance`` is the diffuse reflectance at the
    projector's 830 nm (white paint about 0.8, black plastic or fabric 0.03-0.08): the
    returned pattern weakens with it and with distance squared, and the Kinect reads
    nothing where it is too weak. ``specular`` is the share of light reflected as a
    mirror lobe of half-width ``gloss_deg``: it is lost to the diffuse return, and within
    the lobe (the ray nearly along the normal, as projector and camera sit side by side)
    the mirrored pattern saturates the IR camera, again without a reading."""

    albedo: float = 1.0
    contrast: float = 1.0
    ir_reflectance: float = 0.8
    specular: float = 0.0
    gloss_deg: float = 0.0

    def __post_init__(self) -> None:
        for name in ("albedo", "contrast", "ir_reflectance", "specular"):
            value = getattr(self, name)
            if not 0.0 <= value <= (1.0 if name == "specular" else 2.0):
                raise ValueError(f"material {name} out of range, got {value}")
        if not 0.0 <= self.gloss_deg < 90.0:
            raise ValueError(f"material gloss_deg must be in [0, 90), got {self.gloss_deg}")


MATTE = Material()


@dataclass(frozen=True)
class TexturedPlane:
    """A textured rectangle.

    ``x_axis`` / ``y_axis`` are the in-plane directions of the photograph's columns and
    rows (orthogonal; normalized here), ``size`` its (width, height) in metres along
    them. ``tile`` is the width in metres covered by one copy of the photograph
    (mirrored repeats beyond), or None to stretch it once over the rectangle (a poster).
    ``two_sided=False`` marks a face of a closed solid, seen only from outside (its
    normal ``x_axis x y_axis`` points out)."""

    center: Vec3
    x_axis: Vec3
    y_axis: Vec3
    size: tuple[float, float]
    texture: str = "brick"
    tile: float | None = 1.0
    two_sided: bool = True
    material: Material = MATTE

    def __post_init__(self) -> None:
        ex, ey = _unit(self.x_axis), _unit(self.y_axis)
        if abs(float(ex @ ey)) > 1e-6:
            raise ValueError(f"plane axes must be orthogonal, got {self.x_axis} and {self.y_axis}")
        if not (self.size[0] > 0 and self.size[1] > 0):
            raise ValueError(f"plane size must be positive, got {self.size}")
        if self.tile is not None and self.tile <= 0:
            raise ValueError(f"texture tile must be positive, got {self.tile}")

    @property
    def normal(self) -> NDArray[np.float64]:
        return np.cross(_unit(self.x_axis), _unit(self.y_axis))

    def corners(self) -> NDArray[np.float64]:
        """(4, 3) corners, counter-clockwise about the normal."""
        ex = 0.5 * self.size[0] * _unit(self.x_axis)
        ey = 0.5 * self.size[1] * _unit(self.y_axis)
        c = np.asarray(self.center, dtype=float)
        return np.array([c - ex - ey, c + ex - ey, c + ex + ey, c - ex + ey])


@dataclass(frozen=True)
class Box:
    """An axis-aligned box turned by ``yaw`` (rad) about the vertical through its centre."""

    center: Vec3
    size: Vec3
    yaw: float = 0.0
    texture: str = "coins"
    tile: float | None = 0.5
    material: Material = MATTE

    def __post_init__(self) -> None:
        if min(self.size) <= 0:
            raise ValueError(f"box size must be positive, got {self.size}")

    def faces(self) -> list[TexturedPlane]:
        """The six faces with outward normals; photo rows run downward on the sides."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        ax = np.array([c, s, 0.0])
        ay = np.array([-s, c, 0.0])
        az = np.array([0.0, 0.0, 1.0])
        hx, hy, hz = (0.5 * v for v in self.size)
        ctr = np.asarray(self.center, dtype=float)
        sx, sy, sz = self.size
        specs = [
            (ctr + hx * ax, -ay, -az, (sy, sz)),  # +x face: normal (-ay) x (-az) = +ax
            (ctr - hx * ax, ay, -az, (sy, sz)),
            (ctr + hy * ay, ax, -az, (sx, sz)),
            (ctr - hy * ay, -ax, -az, (sx, sz)),
            (ctr + hz * az, ax, ay, (sx, sy)),  # top: normal +z
            (ctr - hz * az, ax, -ay, (sx, sy)),  # bottom: normal -z
        ]
        return [
            TexturedPlane(
                tuple(p),
                tuple(u),
                tuple(v),
                size,
                self.texture,
                self.tile,
                two_sided=False,
                material=self.material,
            )
            for p, u, v, size in specs
        ]


@dataclass(frozen=True)
class Cylinder:
    """A vertical cylinder standing on ``base`` (x, y, z of the bottom centre), with caps."""

    base: Vec3
    radius: float
    height: float
    texture: str = "rocket"
    tile: float | None = 0.6
    material: Material = MATTE

    def __post_init__(self) -> None:
        if self.radius <= 0 or self.height <= 0:
            raise ValueError(
                f"cylinder radius and height must be positive, got {self.radius}, {self.height}"
            )


Primitive = Union[TexturedPlane, Box, Cylinder]


@dataclass
class RayHits:
    """Per-pixel result of casting one camera frame (H, W arrays).

    ``depth``: z of the first hit in the camera frame, metres (inf where nothing is hit);
    ``surface``: index into :attr:`Scene.surfaces` (-1 where nothing is hit);
    ``s``, ``t``: texture coordinates (photo widths / heights); ``cos_incidence``: cosine
    between the ray and the surface normal; ``shade``: Lambertian lighting factor."""

    depth: NDArray[np.float32]
    surface: NDArray[np.int32]
    s: NDArray[np.float32]
    t: NDArray[np.float32]
    cos_incidence: NDArray[np.float32]
    shade: NDArray[np.float32]


@dataclass(frozen=True)
class _Surface:
    texture: Texture
    s_per_m: float  # photo widths per metre along the surface's first axis
    t_per_m: float
    material: Material = MATTE


class Scene:
    """A static scene of primitives, ray cast exactly.

    >>> scene = Scene([TexturedPlane((0, 0, 0), (1, 0, 0), (0, -1, 0), (4, 4), "gravel")])
    >>> rgb, depth = render_rgbd(scene, camera, T_world_cam)  # mavcore.synth.render_rgbd
    """

    def __init__(self, primitives: Sequence[Primitive], name: str = "scene") -> None:
        self.name = name
        self.primitives: list[Primitive] = list(primitives)
        if not self.primitives:
            raise ValueError("a scene needs at least one primitive")
        planes: list[TexturedPlane] = []
        self.cylinders: list[Cylinder] = []
        for prim in self.primitives:
            if isinstance(prim, TexturedPlane):
                planes.append(prim)
            elif isinstance(prim, Box):
                planes.extend(prim.faces())
            elif isinstance(prim, Cylinder):
                self.cylinders.append(prim)
            else:
                raise TypeError(f"unsupported primitive {type(prim).__name__}")
        self.planes = planes
        self.surfaces: list[_Surface] = []
        n = len(planes)
        self._centers = np.zeros((n, 3))
        self._ex = np.zeros((n, 3))
        self._ey = np.zeros((n, 3))
        self._normals = np.zeros((n, 3))
        self._half = np.zeros((n, 2))
        self._one_sided = np.zeros(n, bool)
        self._plane_shade = np.zeros(n)
        self._corners = np.array([p.corners() for p in planes]).reshape(n, 4, 3)
        for i, p in enumerate(planes):
            self._centers[i] = p.center
            self._ex[i] = _unit(p.x_axis)
            self._ey[i] = _unit(p.y_axis)
            self._normals[i] = p.normal
            self._half[i] = 0.5 * np.asarray(p.size)
            self._one_sided[i] = not p.two_sided
            cos_light = float(self._normals[i] @ _LIGHT_DIR)
            self._plane_shade[i] = _AMBIENT + (1 - _AMBIENT) * (
                abs(cos_light) if p.two_sided else max(cos_light, 0.0)
            )
            self.surfaces.append(self._surface(p.texture, p.tile, p.size, p.material))
        # Each cylinder adds two surfaces: its side, then its two caps.
        for cyl in self.cylinders:
            self.surfaces.append(
                self._surface(
                    cyl.texture, cyl.tile, (2 * np.pi * cyl.radius, cyl.height), cyl.material
                )
            )
            self.surfaces.append(
                self._surface(cyl.texture, cyl.tile, (2 * cyl.radius, 2 * cyl.radius), cyl.material)
            )
        corners = np.concatenate(
            [self._corners.reshape(-1, 3)] + [self._cylinder_corners(c) for c in self.cylinders]
        )
        self.bounds = np.stack([corners.min(axis=0), corners.max(axis=0)])

    @staticmethod
    def _surface(
        texture: str, tile: float | None, size: tuple[float, float], material: Material
    ) -> _Surface:
        tex = photo_texture(texture)
        h, w = tex.shape
        if tile is None:
            return _Surface(tex, 1.0 / size[0], 1.0 / size[1], material)
        return _Surface(tex, 1.0 / tile, w / (tile * h), material)

    def material_maps(self, surface: NDArray[np.int32]) -> dict[str, NDArray[np.float32]]:
        """Per-pixel material properties (``ir_reflectance``, ``specular``, ``gloss_deg``)
        of a :attr:`RayHits.surface` image; zero where nothing is hit."""
        table = np.zeros((len(self.surfaces) + 1, 3), np.float32)  # last row: no surface
        for i, surf in enumerate(self.surfaces):
            m = surf.material
            table[i] = (m.ir_reflectance, m.specular, m.gloss_deg)
        rows = table[np.where(surface >= 0, surface, len(self.surfaces))]
        return {
            "ir_reflectance": rows[..., 0],
            "specular": rows[..., 1],
            "gloss_deg": rows[..., 2],
        }

    @staticmethod
    def _cylinder_corners(cyl: Cylinder) -> NDArray[np.float64]:
        x, y, z = cyl.base
        r = cyl.radius
        return np.array(
            [
                [x + sx * r, y + sy * r, z + sz * cyl.height]
                for sz in (0, 1)
                for sy in (-1, 1)
                for sx in (-1, 1)
            ]
        )

    # ------------------------------------------------------------------ ray casting
    def raycast(self, camera: PinholeCamera, T_world_cam: ArrayLike) -> RayHits:
        """Cast one ray per pixel centre of ``camera`` at pose ``T_world_cam``."""
        T = np.asarray(T_world_cam, dtype=float)
        if T.shape != (4, 4):
            raise ValueError(f"T_world_cam must be 4x4, got shape {T.shape}")
        R = T[:3, :3]
        origin = T[:3, 3]
        cam_rays = _camera_rays(camera)
        rays_cam, ray_norm = cam_rays.rays, cam_rays.norms
        # Ray directions in the world with unit camera-z, so the ray parameter of a hit is
        # directly its depth z in the camera frame.
        dirs = rays_cam @ R.T.astype(np.float32)
        h, w = camera.height, camera.width
        depth = np.full((h, w), np.inf, np.float32)
        surface = np.full((h, w), -1, np.int32)
        s = np.zeros((h, w), np.float32)
        t = np.zeros((h, w), np.float32)
        cos_inc = np.zeros((h, w), np.float32)
        shade = np.zeros((h, w), np.float32)
        hits = RayHits(depth, surface, s, t, cos_inc, shade)
        corners = self._corners
        for i in range(len(self.planes)):
            num = float(self._normals[i] @ (self._centers[i] - origin))
            if self._one_sided[i] and num >= 0.0:
                continue  # camera behind an outward face of a solid: never its first hit
            box = _pixel_bbox(corners[i], _RECT_EDGES, R, origin, cam_rays)
            if box is None:
                continue
            v0, v1, u0, u1 = box
            blk = dirs[v0:v1, u0:u1]
            M = np.stack([self._normals[i], self._ex[i], self._ey[i]], axis=1).astype(np.float32)
            proj = blk @ M
            dn = proj[..., 0]
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                hit_t = num / dn
            rel = origin - self._centers[i]
            a = float(rel @ self._ex[i]) + hit_t * proj[..., 1]
            b = float(rel @ self._ey[i]) + hit_t * proj[..., 2]
            hx, hy = self._half[i]
            d_blk = depth[v0:v1, u0:u1]
            hit = (hit_t > NEAR_CLIP_M) & (hit_t < d_blk) & (np.abs(a) <= hx) & (np.abs(b) <= hy)
            if not hit.any():
                continue
            surf = self.surfaces[i]
            d_blk[hit] = hit_t[hit]
            surface[v0:v1, u0:u1][hit] = i
            s[v0:v1, u0:u1][hit] = (a[hit] + hx) * surf.s_per_m
            t[v0:v1, u0:u1][hit] = (b[hit] + hy) * surf.t_per_m
            cos_inc[v0:v1, u0:u1][hit] = np.abs(dn[hit]) / ray_norm[v0:v1, u0:u1][hit]
            shade[v0:v1, u0:u1][hit] = self._plane_shade[i]
        for k, cyl in enumerate(self.cylinders):
            box = _pixel_bbox(self._cylinder_corners(cyl), _BOX_EDGES, R, origin, cam_rays)
            if box is None:
                continue
            side_id = len(self.planes) + 2 * k
            _cast_cylinder(cyl, side_id, self.surfaces, box, dirs, ray_norm, origin, hits)
        return hits

    # ------------------------------------------------------------------ distances
    def distance_to_surface(self, points_world: ArrayLike) -> NDArray[np.float64]:
        """Unsigned distance (metres) from each of the (N, 3) points to the nearest surface."""
        pts = np.asarray(points_world, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f"points_world must be (N, 3), got shape {pts.shape}")
        out = np.empty(len(pts))
        chunk = 32768
        for start in range(0, len(pts), chunk):
            p = pts[start : start + chunk]
            q = p[:, None, :] - self._centers[None]  # (n, R, 3)
            a = np.einsum("nrk,rk->nr", q, self._ex)
            b = np.einsum("nrk,rk->nr", q, self._ey)
            h = np.einsum("nrk,rk->nr", q, self._normals)
            da = np.maximum(np.abs(a) - self._half[None, :, 0], 0.0)
            db = np.maximum(np.abs(b) - self._half[None, :, 1], 0.0)
            best = (
                np.sqrt(da**2 + db**2 + h**2).min(axis=1)
                if len(self.planes)
                else np.full(len(p), np.inf)
            )
            for cyl in self.cylinders:
                best = np.minimum(best, _cylinder_distance(cyl, p))
            out[start : start + chunk] = best
        return out


@dataclass(frozen=True)
class _CameraRays:
    """Per-pixel rays of a camera and, per column / row, the range of their normalized
    image coordinates (x/z, y/z), which turns a bounding box in normalized coordinates
    into a conservative pixel box even under lens distortion."""

    rays: NDArray[np.float32]  # (H, W, 3), z = 1
    norms: NDArray[np.float32]  # (H, W)
    col_lo: NDArray[np.float64]
    col_hi: NDArray[np.float64]
    row_lo: NDArray[np.float64]
    row_hi: NDArray[np.float64]


def _camera_rays(camera: PinholeCamera) -> _CameraRays:
    """Rays through the pixel centres (cached per camera)."""
    key = (
        camera.fx,
        camera.fy,
        camera.cx,
        camera.cy,
        camera.width,
        camera.height,
        camera.distortion,
    )
    cached = _RAY_CACHE.get(key)
    if cached is not None:
        return cached
    u, v = np.meshgrid(
        np.arange(camera.width, dtype=np.float64), np.arange(camera.height, dtype=np.float64)
    )
    if any(d != 0.0 for d in camera.distortion):
        # Invert the radial-tangential model per pixel (iterated to 1e-12 so the rays
        # reproject onto their pixel centres).
        pixels = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
        criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
        dist = np.asarray(camera.distortion, float)
        if hasattr(cv2, "undistortPointsIter"):  # OpenCV 4
            normalized = cv2.undistortPointsIter(pixels, camera.K, dist, None, None, criteria)
        else:  # OpenCV 5: undistortPoints takes the criteria
            normalized = cv2.undistortPoints(pixels, camera.K, dist, criteria=criteria)
        normalized = normalized.reshape(camera.height, camera.width, 2)
        x, y = normalized[..., 0], normalized[..., 1]
    else:
        x, y = (u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy
    rays = np.dstack([x, y, np.ones_like(x)])
    cached = _CameraRays(
        rays.astype(np.float32),
        np.linalg.norm(rays, axis=2).astype(np.float32),
        x.min(axis=0),
        x.max(axis=0),
        y.min(axis=1),
        y.max(axis=1),
    )
    if len(_RAY_CACHE) > 8:
        _RAY_CACHE.clear()
    _RAY_CACHE[key] = cached
    return cached


_RAY_CACHE: dict[tuple, _CameraRays] = {}


def _pixel_bbox(
    vertices_world: NDArray,
    edges: NDArray,
    R_world_cam: NDArray,
    origin: NDArray,
    rays: _CameraRays,
) -> tuple[int, int, int, int] | None:
    """Pixel rows/cols (v0, v1, u0, u1) covering the projection of a convex solid given by
    its vertices and edges, clipped at the near plane; None when it is out of view."""
    pc = (vertices_world - origin) @ R_world_cam  # world -> camera: R^T (p - o)
    z = pc[:, 2]
    front = z > NEAR_CLIP_M
    if not front.any():
        return None
    pts = [pc[front]]
    za, zb = z[edges[:, 0]], z[edges[:, 1]]
    crossing = (za > NEAR_CLIP_M) != (zb > NEAR_CLIP_M)
    if crossing.any():
        e = edges[crossing]
        lam = (NEAR_CLIP_M - z[e[:, 0]]) / (z[e[:, 1]] - z[e[:, 0]])
        pts.append(pc[e[:, 0]] + lam[:, None] * (pc[e[:, 1]] - pc[e[:, 0]]))
    p = np.concatenate(pts)
    # The solid's rays have normalized coordinates inside this box (convex hull).
    x = p[:, 0] / p[:, 2]
    y = p[:, 1] / p[:, 2]
    eps = 1e-6  # round-off margin: a ray grazing the outline may still count as a hit
    cols = np.flatnonzero((rays.col_hi >= x.min() - eps) & (rays.col_lo <= x.max() + eps))
    rows = np.flatnonzero((rays.row_hi >= y.min() - eps) & (rays.row_lo <= y.max() + eps))
    if len(cols) == 0 or len(rows) == 0:
        return None
    return int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1


def _cast_cylinder(
    cyl: Cylinder,
    side_id: int,
    surfaces: list[_Surface],
    box: tuple[int, int, int, int],
    dirs: NDArray,
    ray_norm: NDArray,
    origin: NDArray,
    hits: RayHits,
) -> None:
    v0, v1, u0, u1 = box
    depth, surface, s, t = hits.depth, hits.surface, hits.s, hits.t
    cos_inc, shade = hits.cos_incidence, hits.shade
    # Float64 here: the quadratic loses precision near tangent rays in float32.
    d = dirs[v0:v1, u0:u1].astype(np.float64)
    cx, cy, z0 = cyl.base
    z1 = z0 + cyl.height
    r = cyl.radius
    ox, oy, oz = origin[0] - cx, origin[1] - cy, origin[2]
    d_blk = depth[v0:v1, u0:u1]
    side = surfaces[side_id]
    cap = surfaces[side_id + 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        # Side: |o_xy + t d_xy - c_xy| = r.
        A = d[..., 0] ** 2 + d[..., 1] ** 2
        B = 2.0 * (ox * d[..., 0] + oy * d[..., 1])
        C = ox * ox + oy * oy - r * r
        disc = B * B - 4.0 * A * C
        sq = np.sqrt(np.maximum(disc, 0.0))
        best = d_blk.astype(np.float64)
        for sign in (-1.0, 1.0):
            tt = (-B + sign * sq) / (2.0 * A)
            zz = oz + tt * d[..., 2]
            hit = (
                (disc >= 0)
                & (A > 1e-12)
                & (tt > NEAR_CLIP_M)
                & (tt < best)
                & (zz >= z0)
                & (zz <= z1)
            )
            if hit.any():
                px = ox + tt[hit] * d[..., 0][hit]
                py = oy + tt[hit] * d[..., 1][hit]
                phi = np.arctan2(py, px) + np.pi
                nx, ny = px / r, py / r
                dot = (nx * d[..., 0][hit] + ny * d[..., 1][hit]) / ray_norm[v0:v1, u0:u1][hit]
                best[hit] = tt[hit]
                d_blk[hit] = tt[hit]
                surface[v0:v1, u0:u1][hit] = side_id
                s[v0:v1, u0:u1][hit] = phi * r * side.s_per_m
                t[v0:v1, u0:u1][hit] = (z1 - zz[hit]) * side.t_per_m
                cos_inc[v0:v1, u0:u1][hit] = np.abs(dot)
                cos_light = nx * _LIGHT_DIR[0] + ny * _LIGHT_DIR[1]
                shade[v0:v1, u0:u1][hit] = _AMBIENT + (1 - _AMBIENT) * np.maximum(cos_light, 0.0)
        # Caps: discs at z0 and z1, seen from outside only.
        for zc, up in ((z1, True), (z0, False)):
            if (oz > zc) != up:
                continue
            tt = (zc - oz) / d[..., 2]
            px = ox + tt * d[..., 0]
            py = oy + tt * d[..., 1]
            hit = (tt > NEAR_CLIP_M) & (tt < best) & (px * px + py * py <= r * r)
            if hit.any():
                best[hit] = tt[hit]
                d_blk[hit] = tt[hit]
                surface[v0:v1, u0:u1][hit] = side_id + 1
                s[v0:v1, u0:u1][hit] = (px[hit] + r) * cap.s_per_m
                t[v0:v1, u0:u1][hit] = (py[hit] + r) * cap.t_per_m
                cos_inc[v0:v1, u0:u1][hit] = np.abs(d[..., 2][hit]) / ray_norm[v0:v1, u0:u1][hit]
                cos_light = _LIGHT_DIR[2] if up else 0.0
                shade[v0:v1, u0:u1][hit] = _AMBIENT + (1 - _AMBIENT) * cos_light


def _cylinder_distance(cyl: Cylinder, p: NDArray) -> NDArray[np.float64]:
    cx, cy, z0 = cyl.base
    z1 = z0 + cyl.height
    rho = np.hypot(p[:, 0] - cx, p[:, 1] - cy)
    z = p[:, 2]
    side = np.hypot(rho - cyl.radius, z - np.clip(z, z0, z1))
    out_r = np.maximum(rho - cyl.radius, 0.0)
    top = np.hypot(out_r, z - z1)
    bottom = np.hypot(out_r, z - z0)
    return np.minimum(side, np.minimum(top, bottom))
