"""The Kinect's colour camera: what it does to the exact rendered radiance.

In the order the camera applies them: motion blur over the exposure and the rolling
shutter's row-by-row timing (from the true camera motion: each pixel averaged along its
own image path over its row's exposure, :func:`shutter_image`),
an auto-exposure gain that follows the view's brightness with a time constant and in
discrete steps (:class:`AutoExposure`), shot and read noise amplified by that gain
(:func:`sensor_noise`), 8-bit clipping, and JPEG compression (:func:`encode_rgb`, as the
7-Scenes colour files are).
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import Field

from mavcore.camera import PinholeCamera
from mavcore.config import ConfigModel
from mavcore.synth.kinect import project_points
from mavcore.synth.scene import _camera_rays

# Rec. 601 luma weights (what the metering and OpenCV's grey conversion use).
_LUMA = np.array([0.299, 0.587, 0.114], np.float32)
# Rays without a hit (none in the closed room) are treated as this far away, m.
_FAR_M = 1e3


class AutoExposureModel(ConfigModel):
    """Auto exposure: a gain on the scene radiance that drives the mean brightness of
    the image towards ``target_mean``.

    The camera meters each frame and moves its (log) gain towards the one that would
    have hit the target, by the fraction 1 - exp(-dt / ``time_constant_s``) per frame:
    a brightness change is corrected exponentially with that time constant. The gain
    the sensor applies is the continuous one rounded to ``step_ev`` stops, so the
    brightness drifts, then jumps by a step."""

    enabled: bool = Field(True, description="apply auto exposure (False: gain 1)")
    target_mean: float = Field(0.45, gt=0, lt=1, description="aimed mean luma in [0, 1]")
    time_constant_s: float = Field(0.35, gt=0, description="time constant of the gain, s")
    step_ev: float = Field(1.0 / 6.0, ge=0, description="gain quantization, stops (0 = none)")
    min_gain: float = Field(0.5, gt=0, description="smallest gain")
    max_gain: float = Field(3.0, gt=0, description="largest gain")
    hold_during_blackout: bool = Field(
        True,
        description="keep the gain while the lens is covered (kidnap blackout), as the "
        "exposure lock of a recovering camera; False: the gain runs up to max_gain",
    )


class AutoExposure:
    """Running auto-exposure state over the frames of one sequence."""

    def __init__(self, model: AutoExposureModel, fps: float) -> None:
        self.model = model
        self.alpha = 1.0 - math.exp(-1.0 / (fps * model.time_constant_s))
        self.log_gain: float | None = None  # continuous, log2

    def _bounded(self, log_gain: float) -> float:
        return min(max(log_gain, math.log2(self.model.min_gain)), math.log2(self.model.max_gain))

    def gain(self, metered_mean: float) -> float:
        """The gain applied to the frame about to be exposed: the first frame starts
        converged on its own view, later ones use the state updated by :meth:`update`."""
        if not self.model.enabled:
            return 1.0
        if self.log_gain is None:
            self.log_gain = self._bounded(self._wanted(metered_mean))
        step = self.model.step_ev
        applied = round(self.log_gain / step) * step if step > 0 else self.log_gain
        return float(2.0 ** self._bounded(applied))

    def update(self, metered_mean: float) -> None:
        """Meter the frame just exposed (its radiance mean before gain) and move the gain
        one frame's share towards the gain that would reach the target."""
        if not self.model.enabled or self.log_gain is None:
            return
        wanted = self._bounded(self._wanted(metered_mean))
        self.log_gain += self.alpha * (wanted - self.log_gain)

    def _wanted(self, metered_mean: float) -> float:
        return math.log2(self.model.target_mean / max(metered_mean, 1e-4))


def luma_mean(rgb: NDArray[np.float32]) -> float:
    """Mean luma of a float RGB image."""
    return float(np.mean(rgb @ _LUMA))


def exposure_flow(
    depth: NDArray[np.float32],
    camera: PinholeCamera,
    T_world_cam_mid: ArrayLike,
    poses_T_world_cam: ArrayLike,
) -> NDArray[np.float32]:
    """(N, H, W, 2) image displacement of the surface point each pixel sees at
    mid-exposure: its projection at each of the N poses minus its pixel."""
    rays = _camera_rays(camera).rays
    z = np.where(np.isfinite(depth) & (depth > 0), depth, np.float32(_FAR_M))
    x, y = rays[..., 0] * z, rays[..., 1] * z
    T_mid = np.asarray(T_world_cam_mid, dtype=np.float64)
    h, w = depth.shape
    u, v = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    poses = np.asarray(poses_T_world_cam, dtype=np.float64)
    flow = np.empty((len(poses), h, w, 2), np.float32)
    for k, T in enumerate(poses):
        M = np.linalg.solve(T, T_mid).astype(np.float32)  # camera k <- mid-exposure camera
        # Component by component: a (H*W, 3) @ (3, 3) product is slower in numpy.
        local = [M[i, 0] * x + M[i, 1] * y + M[i, 2] * z + M[i, 3] for i in range(3)]
        if any(d != 0.0 for d in camera.distortion):
            pix = project_points(camera, np.stack(local, axis=-1).reshape(-1, 3)).reshape(h, w, 2)
            px, py = pix[..., 0], pix[..., 1]
        else:
            px = np.float32(camera.fx) * local[0] / local[2] + np.float32(camera.cx)
            py = np.float32(camera.fy) * local[1] / local[2] + np.float32(camera.cy)
        flow[k, ..., 0] = px - u
        flow[k, ..., 1] = py - v
    return flow


def shutter_image(
    rgb: NDArray[np.float32],
    flow_first: NDArray[np.float32],
    flow_last: NDArray[np.float32],
    exposure_s: float,
    readout_s: float,
    samples: int,
) -> NDArray[np.float32]:
    """What a rolling-shutter sensor records of the scene whose sharp image at the frame's
    time is ``rgb``: row v is exposed over ``exposure_s`` centred on its own time
    (v / (H - 1) - 1/2) ``readout_s`` (the top row first, the middle row at the frame's
    time; ``readout_s`` 0 is a global shutter). ``flow_first`` / ``flow_last`` are the
    (H, W, 2) displacements (:func:`exposure_flow`) of each pixel's surface point at the
    start and end of the whole span, (exposure_s + readout_s) / 2 either side.

    At a time the surface point seen at p moves to p + f(p); to first order the point
    that lands on p then is the one at p - f(p) in ``rgb``, so the recorded pixel is the
    mean of ``rgb`` sampled at p - f(p) over its row's exposure (motion blur), displaced
    row by row (rolling-shutter skew). Over a span of tens of ms the image path is
    straight at constant speed to well under a pixel, so f is interpolated linearly in
    time between the span's ends, at ``samples`` times per exposure."""
    h, w = rgb.shape[:2]
    span = exposure_s + readout_s
    u, v = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    row_time = ((np.arange(h, dtype=np.float32) / max(h - 1, 1) - 0.5) * readout_s)[:, None]
    offsets = np.linspace(-0.5, 0.5, samples) * exposure_s if exposure_s > 0 else [0.0]
    acc = np.zeros_like(rgb)
    for offset in offsets:
        frac = (row_time + np.float32(offset) + np.float32(0.5 * span)) / np.float32(span)
        f = flow_first + frac[..., None] * (flow_last - flow_first)
        acc += cv2.remap(
            rgb, u - f[..., 0], v - f[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
        )
    return acc / np.float32(len(offsets))


def blur_samples(path_px: float, minimum: int) -> int:
    """Samples over the exposure: at least ``minimum`` and one per half pixel of the
    longest image path, so a blur streak is a continuous smear, never separate copies."""
    return int(min(max(minimum, math.ceil(2.0 * path_px) + 1), 128))


def sensor_noise(
    rgb: NDArray[np.float32],
    gain: float,
    read_levels: float,
    shot_levels: float,
    rng: np.random.Generator,
) -> NDArray[np.float32]:
    """The exposed image ``gain * rgb`` with sensor noise: read noise of ``read_levels``
    and shot noise of ``shot_levels`` at full white (both grey levels of 255, std growing
    as the square root of the signal), amplified by the gain as on a real sensor."""
    exposed = rgb * np.float32(gain)
    if read_levels <= 0 and shot_levels <= 0:
        return exposed
    var = (read_levels / 255.0) ** 2 + (shot_levels / 255.0) ** 2 * np.maximum(rgb, 0.0)
    sigma = np.float32(gain) * np.sqrt(var).astype(np.float32)
    return exposed + rng.standard_normal(rgb.shape, dtype=np.float32) * sigma


def encode_rgb(rgb8: NDArray[np.uint8], jpeg_quality: int) -> tuple[bytes, str]:
    """File bytes and extension of an 8-bit RGB image: JPEG of ``jpeg_quality`` (1-100;
    OpenCV's baseline JPEG with 4:2:0 chroma), or lossless PNG for 0."""
    bgr = cv2.cvtColor(rgb8, cv2.COLOR_RGB2BGR)
    if jpeg_quality > 0:
        ok, data = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
        ext = ".jpg"
    else:
        ok, data = cv2.imencode(".png", bgr)
        ext = ".png"
    if not ok:
        raise RuntimeError("OpenCV could not encode the colour image")
    return data.tobytes(), ext
