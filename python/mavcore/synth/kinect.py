"""Kinect v1 depth: a structured-light sensor model (thesis 3.2, (3.1)-(3.3)) applied in
the IR camera's own image, and the OpenNI-style registration of that depth to the colour
camera.

The Kinect measures the disparity between the speckle pattern its projector casts and the
IR camera's view of it. What it gets wrong, modelled here from the sensor's geometry and
checked against real 7-Scenes frames (``benchmarks/kinect_depth_stats.py``):

- disparity in 1/8 px steps, so depth takes discrete levels Z^2 / (f b) / 8 apart (3.3);
- matching noise that is spatially correlated (the correlation window spans several
  pixels), not independent per pixel;
- no reading where the projector cannot light the surface (its shadow, on the side of an
  occluding edge away from the projector, narrowed by the correlation window, which still
  matches the lit neighbour's speckles near the rim), where the correlation window straddles a depth
  edge (holes, or a mixed disparity between both sides), where the returned pattern is too
  weak (dark surfaces, far or oblique ones) or saturated (a shiny surface seen along its
  normal), and outside 0.5-4.5 m;
- the depth is seen from the IR camera, 2.5 cm beside the colour camera: registering it
  to the colour image (z-buffered reprojection, as OpenNI does, with a slightly wrong
  factory calibration) leaves occlusion holes, a border without depth (the IR camera's
  narrower field of view) and a small misalignment.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import Field
from scipy.spatial.transform import Rotation

from mavcore.camera import PinholeCamera
from mavcore.config import ConfigModel
from mavcore.geometry import make_pose

# Image width the KinectModel's pixel quantities refer to (the sensor's 640x480 mode).
NOMINAL_WIDTH = 640


class KinectModel(ConfigModel):
    """Structured-light depth sensor model (Kinect v1 / Xtion).

    Depth comes from the disparity between the projected speckle pattern and the IR
    camera: Z = Z_f / (1 + Z_f d / (f b)) (3.3), so a disparity error sigma_d gives a
    depth error of about Z^2 sigma_d / (f b), growing with Z^2. Pixel quantities (focal
    length, disparity, correlation length) refer to the sensor's 640-pixel-wide mode and
    scale with the rendered resolution. Layout of the Kinect v1 as seen from behind it:
    IR camera on the left, colour camera 2.5 cm to its right, projector 7.5 cm right of
    the IR camera; so the projector's shadow lies left of occluding edges and the
    registration's occlusion holes right of them (both measured on 7-Scenes, whose
    registered depth also lacks a wider border on the right)."""

    focal_px: float = Field(580.0, gt=0, description="IR camera focal length f of (3.2), pixels")
    baseline_m: float = Field(
        0.075, gt=0, description="IR projector to IR camera base length b of (3.1), m"
    )
    reference_depth_m: float = Field(
        1.0, gt=0, description="reference plane distance Z_f of (3.1), m"
    )
    disparity_step_px: float = Field(
        0.125, ge=0, description="disparity quantization step (0 = none), px"
    )
    disparity_sigma_px: float = Field(
        0.015, ge=0, description="std of the per-pixel (independent) disparity error, px"
    )
    correlated_sigma_px: float = Field(
        0.05, ge=0, description="std of the spatially correlated disparity error, px"
    )
    correlation_px: float = Field(
        1.5, ge=0, description="Gaussian length of the correlated error (and hole blobs), px"
    )
    min_range_m: float = Field(0.5, ge=0, description="no reading closer than this, m")
    max_range_m: float = Field(4.5, gt=0, description="no reading beyond this, m")
    max_incidence_deg: float = Field(
        78.0,
        gt=0,
        le=90,
        description="no reading where the ray meets the surface more obliquely, deg",
    )
    projector_shadows: bool = Field(
        True, description="no reading where the projector's pattern is occluded"
    )
    projector_right: bool = Field(
        True, description="the projector is right (+x) of the IR camera (False: left)"
    )
    shadow_fill_px: float = Field(
        4.0,
        ge=0,
        description="shadowed pixels this close to a lit one along the row read its depth "
        "(half the correlation window), px",
    )
    edge_disparity_px: float = Field(
        1.0, gt=0, description="a disparity jump above this between neighbours is a depth edge, px"
    )
    edge_band_px: float = Field(
        2.0, ge=0, description="half-width of the unreliable band along depth edges, px"
    )
    edge_hole_probability: float = Field(
        0.5, ge=0, le=1, description="share of the edge band without a reading"
    )
    edge_mixed_probability: float = Field(
        0.2, ge=0, le=1, description="share of the edge band reading a mix of both sides"
    )
    min_ir_signal: float = Field(
        0.02,
        ge=0,
        description="weakest readable pattern return (reflectance cos(incidence) / Z^2, "
        "Z in m; a white wall at 1 m is 0.8)",
    )
    ir_signal_sigma: float = Field(
        0.4, ge=0, description="log-std of the (spatially correlated) pattern return"
    )
    dropout: float = Field(0.002, ge=0, le=1, description="fraction of pixels missing at random")
    register_to_rgb: bool = Field(
        True, description="render from the IR camera and register to the colour camera"
    )
    ir_offset_m: tuple[float, float, float] = Field(
        (-0.025, 0.0, 0.0), description="IR camera centre in the colour camera frame, m"
    )
    registration_error_m: float = Field(
        0.002, ge=0, description="std of the factory calibration's translation error, m"
    )
    registration_error_deg: float = Field(
        0.15, ge=0, description="std of the factory calibration's rotation error, deg"
    )

    def ir_camera(self, rgb_camera: PinholeCamera) -> PinholeCamera:
        """The IR camera at the colour camera's resolution (no lens distortion)."""
        scale = rgb_camera.width / NOMINAL_WIDTH
        f = self.focal_px * scale
        return PinholeCamera(
            f,
            f,
            (rgb_camera.width - 1) / 2.0,
            (rgb_camera.height - 1) / 2.0,
            rgb_camera.width,
            rgb_camera.height,
            depth_factor=rgb_camera.depth_factor,
            name="kinect_ir",
        )

    def T_rgb_ir(self) -> NDArray[np.float64]:
        """The true pose of the IR camera in the colour camera frame."""
        return make_pose(np.eye(3), self.ir_offset_m)

    def calibrated_T_rgb_ir(self, rng: np.random.Generator) -> NDArray[np.float64]:
        """The factory calibration the registration uses: the true pose with a small
        random error (one draw per sensor, i.e. per sequence)."""
        rotvec = rng.normal(0.0, np.deg2rad(self.registration_error_deg), 3)
        shift = rng.normal(0.0, self.registration_error_m, 3)
        error = make_pose(Rotation.from_rotvec(rotvec).as_matrix(), shift)
        return self.T_rgb_ir() @ error


def correlated_noise(
    shape: tuple[int, int], length_px: float, rng: np.random.Generator
) -> NDArray[np.float32]:
    """Zero-mean, unit-std Gaussian noise with a Gaussian autocorrelation of ``length_px``
    (white noise blurred, rescaled by the discrete kernel's exact gain)."""
    white = rng.standard_normal(shape, dtype=np.float32)
    if length_px <= 0.3:
        return white
    radius = int(np.ceil(3 * length_px))
    kernel = cv2.getGaussianKernel(2 * radius + 1, length_px)
    field = cv2.sepFilter2D(white, cv2.CV_32F, kernel, kernel, borderType=cv2.BORDER_REFLECT)
    return field / np.float32(np.sum(kernel**2))  # separable: gain^2 = (sum k^2)^2


def kinect_depth(
    depth: NDArray[np.float32],
    cos_incidence: NDArray[np.float32],
    model: KinectModel,
    rng: np.random.Generator,
    fx: float,
    *,
    ir_reflectance: ArrayLike | None = None,
    specular: ArrayLike | None = None,
    gloss_deg: ArrayLike | None = None,
) -> NDArray[np.float32]:
    """Apply the structured-light sensor model to an exact depth image (0 = no surface)
    seen by the IR camera of focal length ``fx`` (pixels of this image).

    Disparity d = f b (1/Z - 1/Z_f) (inverse of (3.3)) gets correlated and independent
    matching noise and is quantized; depth is recovered with (3.3). Pixels out of range,
    too oblique, in the projector's shadow, along depth edges, on too dark or saturating
    surfaces (from the per-pixel material maps, :meth:`Scene.material_maps`; default a
    white matte surface), or dropped at random read 0 (no reading)."""
    z = depth.astype(np.float64)
    valid = z > 0
    scale = fx / model.focal_px  # this image's pixels per nominal sensor pixel
    length = model.correlation_px * scale
    fb = model.focal_px * model.baseline_m
    zf = model.reference_depth_m
    with np.errstate(divide="ignore"):
        inv_z = np.where(valid, 1.0 / np.where(valid, z, 1.0), 0.0)
    disparity = fb * (inv_z - 1.0 / zf)  # (3.3) solved for d, nominal pixels
    # Mixed pixels: where the correlation window straddles a depth edge it may lock on a
    # blend of both sides' patterns (before noise: the blend is matched like any pixel).
    band, near_disp, far_disp = _edge_band(inv_z, valid, fb, model, scale)
    hole_draw = _uniform_field(z.shape, length, rng)
    mix_draw = rng.random(z.shape)
    weight = rng.random(z.shape)
    edge_hole = band & (hole_draw < model.edge_hole_probability)
    mixed = band & ~edge_hole & (mix_draw < model.edge_mixed_probability)
    disparity = np.where(mixed, weight * near_disp + (1.0 - weight) * far_disp, disparity)
    if model.correlated_sigma_px > 0:
        disparity = disparity + model.correlated_sigma_px * correlated_noise(z.shape, length, rng)
    if model.disparity_sigma_px > 0:
        disparity = disparity + rng.normal(0.0, model.disparity_sigma_px, z.shape)
    if model.disparity_step_px > 0:
        disparity = np.rint(disparity / model.disparity_step_px) * model.disparity_step_px
    with np.errstate(divide="ignore", invalid="ignore"):
        measured = zf / (1.0 + zf * disparity / fb)  # (3.3)
    valid &= np.isfinite(measured) & (measured > 0) & ~edge_hole
    valid &= (z >= model.min_range_m) & (z <= model.max_range_m)
    valid &= cos_incidence >= np.cos(np.deg2rad(model.max_incidence_deg))
    valid &= _pattern_readable(
        z, cos_incidence, model, rng, length, ir_reflectance, specular, gloss_deg
    )
    if model.projector_shadows:
        shadow = projector_shadow(depth, fx * model.baseline_m, model.projector_right)
        lit = valid & ~shadow
        # The correlation window of a shadowed pixel near the shadow's rim still holds the
        # lit neighbour's speckles: it matches them and reads that neighbour's depth.
        source = _nearest_along_rows(lit, model.shadow_fill_px * scale)
        filled = shadow & valid & (source >= 0)
        rows = np.nonzero(filled)[0]
        measured[filled] = measured[rows, source[filled]]
        valid = lit | filled
    if model.dropout > 0:
        valid &= rng.random(z.shape) >= model.dropout
    return np.where(valid, measured, 0.0).astype(np.float32)


def _nearest_along_rows(mask: NDArray[np.bool_], max_px: float) -> NDArray[np.int64]:
    """Per pixel, the column of the nearest ``mask`` pixel in its row (the left one on a
    tie) if it lies within ``max_px``, else -1."""
    h, w = mask.shape
    cols = np.arange(w)
    left = np.maximum.accumulate(np.where(mask, cols, -1), axis=1)
    right = np.minimum.accumulate(np.where(mask, cols, w)[:, ::-1], axis=1)[:, ::-1]
    d_left = np.where(left >= 0, cols - left, np.iinfo(np.int64).max)
    d_right = np.where(right < w, right - cols, np.iinfo(np.int64).max)
    nearest = np.where(d_left <= d_right, left, right)
    return np.where(np.minimum(d_left, d_right) <= max_px, nearest, -1)


def _uniform_field(
    shape: tuple[int, int], length_px: float, rng: np.random.Generator
) -> NDArray[np.float64]:
    """Spatially correlated draws, uniform in [0, 1] at each pixel (holes come in blobs)."""
    from scipy.special import ndtr

    return ndtr(correlated_noise(shape, length_px, rng))


def _edge_band(
    inv_z: NDArray[np.float64],
    valid: NDArray[np.bool_],
    fb: float,
    model: KinectModel,
    scale: float,
) -> tuple[NDArray[np.bool_], NDArray[np.float64], NDArray[np.float64]]:
    """Pixels within ``edge_band_px`` of a disparity jump, and the near / far disparity
    around each (the largest and smallest within the band)."""
    radius = max(int(round(model.edge_band_px * scale)), 1)
    size = 2 * radius + 1
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))
    disp = (fb * inv_z).astype(np.float32)  # disparity against infinity, nominal px
    near = cv2.dilate(disp, kernel, borderType=cv2.BORDER_REPLICATE)
    # No surface (0 disparity) never counts as the far side of an edge.
    unseen = np.where(valid, disp, np.float32(np.inf))
    far = cv2.erode(unseen, kernel, borderType=cv2.BORDER_REPLICATE)
    far = np.where(np.isfinite(far), far, disp)
    band = valid & (near - far > model.edge_disparity_px)
    offset = fb / model.reference_depth_m  # back to the disparity of (3.3)
    return band, near.astype(np.float64) - offset, far.astype(np.float64) - offset


def _pattern_readable(
    z: NDArray[np.float64],
    cos_incidence: NDArray,
    model: KinectModel,
    rng: np.random.Generator,
    length_px: float,
    ir_reflectance: ArrayLike | None,
    specular: ArrayLike | None,
    gloss_deg: ArrayLike | None,
) -> NDArray[np.bool_]:
    """Where the returned speckle pattern is strong enough and not saturated."""
    shape = z.shape
    refl = np.broadcast_to(
        np.asarray(0.8 if ir_reflectance is None else ir_reflectance, np.float64), shape
    )
    spec = np.broadcast_to(np.asarray(0.0 if specular is None else specular, np.float64), shape)
    gloss = np.broadcast_to(np.asarray(0.0 if gloss_deg is None else gloss_deg, np.float64), shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        signal = refl * (1.0 - spec) * np.maximum(cos_incidence, 0.0) / np.maximum(z, 1e-6) ** 2
    if model.ir_signal_sigma > 0:
        signal = signal * np.exp(model.ir_signal_sigma * correlated_noise(shape, length_px, rng))
    readable = signal >= model.min_ir_signal
    # Saturation: the mirrored pattern's Gaussian lobe, its rim made ragged by the
    # surface's unevenness (a correlated field four times coarser than the pattern's).
    angle = np.rad2deg(np.arccos(np.clip(cos_incidence, 0.0, 1.0)))
    with np.errstate(divide="ignore", invalid="ignore"):
        lobe = np.where(gloss > 0, np.exp(-0.5 * (angle / np.maximum(gloss, 1e-9)) ** 2), 0.0)
    rim = np.exp(0.25 * correlated_noise(shape, 4.0 * length_px, rng))
    saturated = (spec > 0) & (lobe * rim > 0.5)
    return readable & ~saturated


def projector_shadow(
    depth: NDArray[np.float32], fb_px_m: float, projector_right: bool = False
) -> NDArray[np.bool_]:
    """Pixels whose surface the projector (``b`` to the camera's left, or right) cannot
    light.

    For a projector on the left, the projector ray to a pixel of depth Z crosses, k pixels
    to its left, the depth Z_k with f b (1/Z_k - 1/Z) = k (same relation as (3.2)); the
    pixel is shadowed when the surface seen there is closer than Z_k. A projector on the
    right is the mirror image."""
    if projector_right:
        return projector_shadow(depth[:, ::-1], fb_px_m)[:, ::-1]
    # With h(j) = disp(j) + j along a row, "some k >= 1 has disp(u - k) - disp(u) > k"
    # reads max_{j < u} h(j) > h(u): one running maximum per row. Pixels without a
    # surface have disp 0, h(j) = j < u <= h(u), and never shadow anything.
    with np.errstate(divide="ignore"):
        inv = np.where(depth > 0, 1.0 / depth.astype(np.float64), 0.0)
    h = fb_px_m * inv + np.arange(depth.shape[1], dtype=np.float64)
    before = np.maximum.accumulate(h, axis=1)
    before = np.concatenate([np.full((h.shape[0], 1), -np.inf), before[:, :-1]], axis=1)
    return (before > h) & (depth > 0)


def register_depth(
    depth_ir: NDArray[np.float32],
    ir_camera: PinholeCamera,
    rgb_camera: PinholeCamera,
    T_rgb_ir: ArrayLike,
) -> NDArray[np.float32]:
    """Depth seen by the IR camera, reprojected into the colour camera as OpenNI's
    registration does: each reading moves to the colour pixel nearest its projection
    (through the colour lens' distortion) and keeps its measured value (so the depth
    levels of the disparity quantization survive), the nearest surface wins where several
    land on one pixel, and colour pixels that no reading reaches stay 0."""
    T = np.asarray(T_rgb_ir, dtype=np.float64)
    v, u = np.nonzero(depth_ir > 0)
    out = np.zeros((rgb_camera.height, rgb_camera.width), np.float32)
    if len(u) == 0:
        return out
    pts_ir = ir_camera.backproject(np.column_stack([u, v]), depth_ir[v, u])
    pts = pts_ir @ T[:3, :3].T + T[:3, 3]
    front = pts[:, 2] > 1e-6
    pts, measured = pts[front], pts_ir[front, 2]
    pix = project_points(rgb_camera, pts)
    col = np.rint(pix[:, 0]).astype(np.int64)
    row = np.rint(pix[:, 1]).astype(np.int64)
    inside = (col >= 0) & (col < rgb_camera.width) & (row >= 0) & (row < rgb_camera.height)
    target = row[inside] * rgb_camera.width + col[inside]
    z = measured[inside]
    # z-buffer: one sort by pixel, then depth (the fraction stays below 1), and each
    # pixel keeps its first, nearest, reading.
    key = target + z / (2.0 * z.max())
    order = np.argsort(key)
    first = np.ones(len(order), bool)
    first[1:] = target[order][1:] != target[order][:-1]
    keep = order[first]
    out.reshape(-1)[target[keep]] = z[keep]
    return out


def project_points(camera: PinholeCamera, points_cam: NDArray) -> NDArray[np.float64]:
    """(N, 3) camera-frame points to (N, 2) pixels through the lens distortion, if any."""
    if not any(d != 0.0 for d in camera.distortion):
        return camera.project(points_cam)
    pix, _ = cv2.projectPoints(
        np.ascontiguousarray(points_cam, dtype=np.float64).reshape(-1, 1, 3),
        np.zeros(3),
        np.zeros(3),
        camera.K,
        np.asarray(camera.distortion, dtype=np.float64),
    )
    return np.asarray(pix, dtype=np.float64).reshape(-1, 2)
