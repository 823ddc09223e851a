"""RGB-D rendering of a :class:`~mavcore.synth.scene.Scene`: exact colour (textures,
materials, lighting) and depth, optics and sub-frame motion blur. The Kinect's depth
errors are in :mod:`mavcore.synth.kinect`, the colour camera's in
:mod:`mavcore.synth.colour`."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore.camera import PinholeCamera
from mavcore.synth.scene import RayHits, Scene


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
        colour = surf.texture.sample(s[idx], t[idx], texels)
        material = surf.material
        if material.contrast != 1.0:
            mean = surf.texture.mean_colour
            colour = mean + np.float32(material.contrast) * (colour - mean)
        if material.albedo != 1.0:
            colour *= np.float32(material.albedo)
        rgb[idx] = colour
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
