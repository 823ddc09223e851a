"""RGB-D rendering of a :class:`~mavcore.synth.scene.Scene` and the realism options:
Kinect-like depth noise (thesis 3.2, (3.1)-(3.3)), image noise, optics and motion blur."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import Field

from mavcore.camera import PinholeCamera
from mavcore.config import ConfigModel
from mavcore.synth.scene import RayHits, Scene


class KinectModel(ConfigModel):
    """Structured-light depth sensor model (Kinect / Xtion).

    Depth comes from the disparity between the projected speckle pattern and the IR
    camera: Z = Z_f / (1 + Z_f d / (f b)) (3.3), so a disparity error sigma_d gives a
    depth error of about Z^2 sigma_d / (f b), growing with Z^2. Defaults: IR focal
    length and projector baseline of the Kinect (about 580 px and 7.5 cm), disparity
    measured in 1/8 px steps."""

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
        0.07, ge=0, description="std of the disparity matching error, px"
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
    dropout: float = Field(0.002, ge=0, le=1, description="fraction of pixels missing at random")


def render_hits(
    scene: Scene, camera: PinholeCamera, T_world_cam: ArrayLike
) -> tuple[NDArray[np.float32], RayHits]:
    """Float RGB (H, W, 3) in [0, 1] and the ray hits of one frame, without any noise."""
    hits = scene.raycast(camera, T_world_cam)
    h, w = camera.height, camera.width
    rgb = np.zeros((h * w, 3), np.float32)
    surface = hits.surface.ravel()
    order = np.argsort(surface, kind="stable")
    ids, starts = np.unique(surface[order], return_index=True)
    bounds = np.append(starts, len(order))
    depth = hits.depth.ravel()
    cos_inc = np.maximum(hits.cos_incidence.ravel(), 0.05)
    s, t = hits.s.ravel(), hits.t.ravel()
    focal = 0.5 * (camera.fx + camera.fy)
    for k, sid in enumerate(ids):
        if sid < 0:
            continue
        idx = order[bounds[k] : bounds[k + 1]]
        surf = scene.surfaces[sid]
        th, tw = surf.texture.shape
        # Pixel footprint on the surface (metres), stretched by the obliquity, in texels:
        # it picks the mip level so far and slanted surfaces do not alias.
        footprint_m = depth[idx] / (focal * np.sqrt(cos_inc[idx]))
        texels = footprint_m * max(surf.s_per_m * tw, surf.t_per_m * th)
        rgb[idx] = surf.texture.sample(s[idx], t[idx], texels)
    rgb *= hits.shade.reshape(-1, 1)
    return rgb.reshape(h, w, 3), hits


def render_rgbd(
    scene: Scene, camera: PinholeCamera, T_world_cam: ArrayLike, optics_blur_px: float = 0.0
) -> tuple[NDArray[np.uint8], NDArray[np.float32]]:
    """Noise-free RGB-D frame of ``scene`` seen by ``camera`` at ``T_world_cam``.

    Returns ``rgb`` (H, W, 3) uint8 in RGB order and ``depth`` (H, W) float32: the exact
    z of the first surface hit in the camera frame, metres, 0 where no surface is hit.
    ``optics_blur_px`` is the sigma of a mild Gaussian lens blur of the RGB image."""
    rgb, hits = render_hits(scene, camera, T_world_cam)
    return to_uint8(blur(rgb, optics_blur_px)), depth_or_zero(hits.depth)


def render_depth(
    scene: Scene, camera: PinholeCamera, T_world_cam: ArrayLike
) -> tuple[NDArray[np.float32], RayHits]:
    """Exact depth (0 = no surface) and the hits, without texturing (cheaper)."""
    hits = scene.raycast(camera, T_world_cam)
    return depth_or_zero(hits.depth), hits


def render_rgb_motion_blur(
    scene: Scene, camera: PinholeCamera, poses_T_world_cam: Sequence[ArrayLike] | NDArray
) -> NDArray[np.float32]:
    """Float RGB averaged over the poses spanning the exposure (motion blur)."""
    if len(poses_T_world_cam) == 0:
        raise ValueError("motion blur needs at least one pose")
    acc = np.zeros((camera.height, camera.width, 3), np.float32)
    for T in poses_T_world_cam:
        acc += render_hits(scene, camera, T)[0]
    return acc / np.float32(len(poses_T_world_cam))


def depth_or_zero(depth: NDArray) -> NDArray[np.float32]:
    return np.where(np.isfinite(depth), depth, 0.0).astype(np.float32)


def blur(rgb: NDArray[np.float32], sigma_px: float) -> NDArray[np.float32]:
    if sigma_px <= 0:
        return rgb
    return np.asarray(
        cv2.GaussianBlur(rgb, (0, 0), sigma_px, borderType=cv2.BORDER_REPLICATE), np.float32
    )


def to_uint8(rgb: NDArray[np.float32]) -> NDArray[np.uint8]:
    return np.clip(np.rint(rgb * 255.0), 0, 255).astype(np.uint8)


def add_image_noise(
    rgb: NDArray[np.float32], sigma_levels: float, rng: np.random.Generator
) -> NDArray[np.float32]:
    """Additive Gaussian sensor noise of ``sigma_levels`` grey levels (of 255)."""
    if sigma_levels <= 0:
        return rgb
    return rgb + rng.standard_normal(rgb.shape, dtype=np.float32) * np.float32(sigma_levels / 255.0)


def kinect_depth(
    depth: NDArray[np.float32],
    cos_incidence: NDArray[np.float32],
    model: KinectModel,
    rng: np.random.Generator,
    fx_rgb: float,
) -> NDArray[np.float32]:
    """Apply the structured-light sensor model to an exact depth image (0 = no surface).

    Disparity d = f b (1/Z - 1/Z_f) (inverse of (3.3)) gets Gaussian matching noise and
    is quantized; depth is recovered with (3.3). Pixels out of range, too oblique, in the
    projector's shadow, or dropped at random read 0 (no reading)."""
    z = depth.astype(np.float64)
    valid = z > 0
    fb = model.focal_px * model.baseline_m
    zf = model.reference_depth_m
    with np.errstate(divide="ignore"):
        disparity = fb * (1.0 / z - 1.0 / zf)  # (3.3) solved for d
    if model.disparity_sigma_px > 0:
        disparity = disparity + rng.normal(0.0, model.disparity_sigma_px, z.shape)
    if model.disparity_step_px > 0:
        disparity = np.rint(disparity / model.disparity_step_px) * model.disparity_step_px
    with np.errstate(divide="ignore", invalid="ignore"):
        measured = zf / (1.0 + zf * disparity / fb)  # (3.3)
    valid &= np.isfinite(measured) & (measured > 0)
    valid &= (z >= model.min_range_m) & (z <= model.max_range_m)
    valid &= cos_incidence >= np.cos(np.deg2rad(model.max_incidence_deg))
    if model.projector_shadows:
        valid &= ~projector_shadow(depth, fx_rgb * model.baseline_m)
    if model.dropout > 0:
        valid &= rng.random(z.shape) >= model.dropout
    return np.where(valid, measured, 0.0).astype(np.float32)


def projector_shadow(depth: NDArray[np.float32], fb_px_m: float) -> NDArray[np.bool_]:
    """Pixels whose surface the projector (``b`` to the camera's left) cannot light.

    The projector ray to a pixel of depth Z crosses, k pixels to its left, the depth Z_k
    with f b (1/Z_k - 1/Z) = k (same relation as (3.2)); the pixel is shadowed when the
    surface seen there is closer than Z_k."""
    with np.errstate(divide="ignore"):
        inv = np.where(depth > 0, 1.0 / depth.astype(np.float64), 0.0)
    disp = fb_px_m * inv  # disparity against infinity, pixels
    if not np.any(depth > 0):
        return np.zeros(depth.shape, bool)
    max_shift = int(np.ceil(disp.max() - disp[depth > 0].min()))
    shadow = np.zeros(depth.shape, bool)
    for k in range(1, min(max_shift, depth.shape[1] - 1) + 1):
        shadow[:, k:] |= (disp[:, :-k] - disp[:, k:] > k) & (depth[:, k:] > 0)
    return shadow
