"""Optical flow and the instant depth map (thesis 2.1.1, (2.1)-(2.4)).

Sparse flow: Shi-Tomasi corners tracked by pyramidal Lucas-Kanade (OpenCV), kept only
when tracking back lands on the start point (forward-backward check). Rotation
compensation with the IMU attitude (2.3), translational flow rate (2.4) and distances
(2.1) work on unit feature vectors (2.2), so they serve pinhole and omnidirectional
cameras alike.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore.camera import PinholeCamera
from mavcore.config import ConfigModel

FloatArray = NDArray[np.float64]


class FlowConfig(ConfigModel):
    """Shi-Tomasi + pyramidal LK parameters (OpenCV names)."""

    max_corners: int = 300
    quality_level: float = 0.01
    min_distance: float = 8.0
    block_size: int = 7
    win_size: int = 21
    max_level: int = 3
    max_iterations: int = 30
    epsilon: float = 0.01
    fb_threshold_px: float = 0.5
    min_eigen_threshold: float = 1e-4


@dataclass
class FlowTracks:
    """Matched pixels of a frame pair; ``fb_error`` is the forward-backward distance and
    ``index`` the row of each kept track among the input (or detected) points."""

    pts0: NDArray[np.float32]
    pts1: NDArray[np.float32]
    fb_error: NDArray[np.float32]
    detected: int
    index: NDArray[np.int64]

    def __len__(self) -> int:
        return len(self.pts0)


def _as_gray(image: NDArray) -> NDArray[np.uint8]:
    if image.ndim == 3:
        return np.asarray(cv2.cvtColor(image, cv2.COLOR_RGB2GRAY), dtype=np.uint8)
    if image.dtype != np.uint8:
        raise ValueError(f"expected a uint8 image, got {image.dtype}")
    return image


def detect_shi_tomasi(
    gray: NDArray, config: FlowConfig | None = None, mask: NDArray | None = None
) -> NDArray[np.float32]:
    """Shi-Tomasi (good-features-to-track) corners, (n, 2) float32 pixels."""
    cfg = config or FlowConfig()
    corners = cv2.goodFeaturesToTrack(
        _as_gray(gray),
        maxCorners=cfg.max_corners,
        qualityLevel=cfg.quality_level,
        minDistance=cfg.min_distance,
        blockSize=cfg.block_size,
        mask=mask,
    )
    if corners is None:
        return np.zeros((0, 2), np.float32)
    return np.asarray(corners, dtype=np.float32).reshape(-1, 2)


def track_lk(
    gray0: NDArray,
    gray1: NDArray,
    pts0: NDArray | None = None,
    config: FlowConfig | None = None,
    mask: NDArray | None = None,
    guess: NDArray | None = None,
) -> FlowTracks:
    """Track ``pts0`` (detected with Shi-Tomasi when None) from ``gray0`` to ``gray1``
    with pyramidal LK, then back; keep tracks whose round trip ends within
    ``fb_threshold_px`` of the start. ``guess`` (same shape as ``pts0``) starts the
    search at predicted positions, for motions larger than the pyramid can catch."""
    cfg = config or FlowConfig()
    g0, g1 = _as_gray(gray0), _as_gray(gray1)
    if g0.shape != g1.shape:
        raise ValueError(f"image sizes differ: {g0.shape} vs {g1.shape}")
    p0 = (
        detect_shi_tomasi(g0, cfg, mask)
        if pts0 is None
        else np.asarray(pts0, np.float32).reshape(-1, 2)
    )
    empty = np.zeros((0, 2), np.float32)
    if len(p0) == 0:
        return FlowTracks(empty, empty, np.zeros(0, np.float32), 0, np.zeros(0, np.int64))
    params: dict[str, Any] = dict(
        winSize=(cfg.win_size, cfg.win_size),
        maxLevel=cfg.max_level,
        criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, cfg.max_iterations, cfg.epsilon),
        minEigThreshold=cfg.min_eigen_threshold,
    )
    if guess is not None:  # start the search at the predicted positions
        p1_init = np.asarray(guess, np.float32).reshape(-1, 1, 2).copy()
        p1, st1, _ = cv2.calcOpticalFlowPyrLK(
            g0, g1, p0.reshape(-1, 1, 2), p1_init, flags=cv2.OPTFLOW_USE_INITIAL_FLOW, **params
        )
    else:
        p1, st1, _ = cv2.calcOpticalFlowPyrLK(g0, g1, p0.reshape(-1, 1, 2), None, **params)
    if guess is not None:  # the way back starts at the predicted reverse motion
        p0_init = (p1 - (p1_init - p0.reshape(-1, 1, 2))).astype(np.float32)
        p0b, st0, _ = cv2.calcOpticalFlowPyrLK(
            g1, g0, p1, p0_init, flags=cv2.OPTFLOW_USE_INITIAL_FLOW, **params
        )
    else:
        p0b, st0, _ = cv2.calcOpticalFlowPyrLK(g1, g0, p1, None, **params)
    p1 = p1.reshape(-1, 2)
    fb = np.linalg.norm(p0b.reshape(-1, 2) - p0, axis=1)
    h, w = g0.shape
    inside = (p1[:, 0] >= 0) & (p1[:, 0] <= w - 1) & (p1[:, 1] >= 0) & (p1[:, 1] <= h - 1)
    keep = (st1.ravel() == 1) & (st0.ravel() == 1) & (fb < cfg.fb_threshold_px) & inside
    return FlowTracks(
        p0[keep], p1[keep], fb[keep].astype(np.float32), len(p0), np.flatnonzero(keep)
    )


def pixels_to_bearings(camera: PinholeCamera, pixels: ArrayLike) -> FloatArray:
    """Unit feature vectors (2.2) in the camera frame from pixels (1.3), undistorting
    with the camera's OpenCV distortion coefficients when it has any."""
    uv = np.atleast_2d(np.asarray(pixels, dtype=float))
    if camera.distortion:
        # The default 5 iterations leave ~1e-3 errors near the image corners.
        xy = cv2.undistortPoints(
            uv.reshape(-1, 1, 2),
            camera.K,
            np.asarray(camera.distortion, float),
            None,
            None,
            None,
            (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12),
        ).reshape(-1, 2)
    else:
        xy = np.stack(
            [(uv[:, 0] - camera.cx) / camera.fx, (uv[:, 1] - camera.cy) / camera.fy], axis=1
        )
    f = np.column_stack([xy, np.ones(len(xy))])
    return f / np.linalg.norm(f, axis=1, keepdims=True)


def compensate_rotation(bearings_prev: ArrayLike, R_cur_prev: ArrayLike) -> FloatArray:
    """(2.3): previous-frame unit vectors expressed in the current frame,
    ``f_prev^cur = R_prev^cur f_prev^prev`` with ``R_prev^cur = R_cur^T R_prev`` built from
    the IMU attitudes (e.g. :func:`mavcore.geometry.euler_zyx_to_rotation`, the standard
    yaw-pitch-roll matrix; the matrix printed with (2.3) has typos). After this, the
    remaining angle between matched vectors is due to translation only."""
    f = np.atleast_2d(np.asarray(bearings_prev, dtype=float))
    return f @ np.asarray(R_cur_prev, dtype=float).T


def translational_flow(
    bearings_prev_in_cur: ArrayLike, bearings_cur: ArrayLike, dt: float
) -> FloatArray:
    """(2.4): angular rate (rad/s) of each rotation-compensated feature vector."""
    if dt <= 0:
        raise ValueError(f"time between frames must be positive, got {dt}")
    a = np.atleast_2d(np.asarray(bearings_prev_in_cur, dtype=float))
    b = np.atleast_2d(np.asarray(bearings_cur, dtype=float))
    # atan2 of |a x b| and a.b is accurate for tiny angles where arccos(a.b) is not.
    angle = np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.einsum("ij,ij->i", a, b))
    return angle / dt


def depth_from_flow(
    velocity: ArrayLike, bearings_prev_in_cur: ArrayLike, omega_T: ArrayLike, min_flow: float = 1e-6
) -> FloatArray:
    """(2.1): distance ``d = |v| sin(alpha) / omega_T`` of each feature at the current frame.

    ``alpha`` is taken between the velocity (current frame) and the feature's
    rotation-compensated direction at the *previous* frame: by the law of sines this
    gives the current distance exactly up to ``sin(omega_T dt) ~ omega_T dt`` for a
    constant velocity. Features with ``omega_T < min_flow`` (no parallax, e.g. along the
    direction of motion) get NaN instead of a huge number.
    """
    v = np.asarray(velocity, dtype=float).reshape(3)
    f = np.atleast_2d(np.asarray(bearings_prev_in_cur, dtype=float))
    w = np.asarray(omega_T, dtype=float).reshape(-1)
    speed = float(np.linalg.norm(v))
    if speed == 0:
        return np.full(len(f), np.nan)
    sin_alpha = np.linalg.norm(np.cross(f, v / speed), axis=1)
    d = np.full(len(f), np.nan)
    ok = w >= min_flow
    d[ok] = speed * sin_alpha[ok] / w[ok]
    return d


def depth_map(
    velocity: ArrayLike,
    bearings_prev: ArrayLike,
    bearings_cur: ArrayLike,
    R_cur_prev: ArrayLike,
    dt: float,
) -> tuple[FloatArray, FloatArray]:
    """The instant depth map: (2.3) then (2.4) then (2.1) and (2.2).

    Returns ``(points (n, 3) f = d f_hat in the current frame, distances (n,))`` with
    NaN rows for features without parallax.
    """
    f_prev = compensate_rotation(bearings_prev, R_cur_prev)
    f_cur = np.atleast_2d(np.asarray(bearings_cur, dtype=float))
    d = depth_from_flow(velocity, f_prev, translational_flow(f_prev, f_cur, dt))
    return f_cur * d[:, None], d
