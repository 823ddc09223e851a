"""Optical flow, rotation compensation (2.3), translational flow (2.4) and depth (2.1)."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.camera import PinholeCamera
from mavcore.flow.optical_flow import (
    compensate_rotation,
    depth_from_flow,
    depth_map,
    pixels_to_bearings,
    track_lk,
    translational_flow,
)
from mavcore.geometry import euler_zyx_to_rotation

RNG = np.random.default_rng(0)
POINTS = RNG.uniform([-3, -2, 2], [3, 2, 8], (50, 3))  # camera-frame points, in front


def unit(p):
    return p / np.linalg.norm(p, axis=1, keepdims=True)


def test_rotation_compensation_removes_purely_rotational_flow():
    """A camera that only rotates (roll, pitch, yaw from the IMU) sees flow, but none of
    it is left after (2.3): omega_T is zero and no depth is produced."""
    R_w_1 = euler_zyx_to_rotation(0.02, -0.05, 0.3)
    R_w_2 = euler_zyx_to_rotation(0.07, 0.01, 0.45)
    f1 = unit(POINTS)
    f2 = unit(POINTS @ (R_w_2.T @ R_w_1).T)  # same points seen from the rotated camera
    raw = translational_flow(f1, f2, 0.1)
    assert raw.min() > 0.1  # clearly non-zero before compensation
    f1_in_2 = compensate_rotation(f1, R_w_2.T @ R_w_1)
    np.testing.assert_allclose(translational_flow(f1_in_2, f2, 0.1), 0.0, atol=1e-12)
    assert np.all(
        np.isnan(depth_from_flow([1.0, 0, 0], f1_in_2, translational_flow(f1_in_2, f2, 0.1)))
    )


def test_depth_from_translational_flow_matches_geometry():
    """Rotation plus translation: the depth map (2.1)-(2.4) recovers the distances; the
    residual error is the small-angle approximation sin(w dt) ~ w dt, bounded here."""
    v = np.array([0.8, -0.2, 1.5])  # current-frame velocity, m/s
    dt = 0.02
    R_2_1 = euler_zyx_to_rotation(0.01, 0.02, -0.03)  # orientation of frame 1 in frame 2
    P2 = POINTS  # points in frame 2
    # Frame 1 was at -v dt (in frame-2 coordinates), rotated by R_2_1.
    P1 = (P2 + v * dt) @ R_2_1  # R_1_2 (P2 - c1) with c1 = -v dt
    pts, d = depth_map(v, unit(P1), unit(P2), R_2_1, dt)
    true = np.linalg.norm(P2, axis=1)
    rel = np.abs(d - true) / true
    assert np.nanmax(rel) < 2e-3
    np.testing.assert_allclose(pts, P2, atol=0.05)


def test_pixels_to_bearings_inverts_projection():
    cam = PinholeCamera(400, 410, 320, 240, 640, 480)
    uv = cam.project(POINTS)
    np.testing.assert_allclose(pixels_to_bearings(cam, uv), unit(POINTS), atol=1e-12)
    dist = PinholeCamera(400, 410, 320, 240, 640, 480, distortion=(0.1, -0.05, 0.001, 0.0005))
    import cv2

    uv_d, _ = cv2.projectPoints(POINTS, np.zeros(3), np.zeros(3), dist.K, np.array(dist.distortion))
    np.testing.assert_allclose(
        pixels_to_bearings(dist, uv_d.reshape(-1, 2)), unit(POINTS), atol=1e-6
    )


def test_lk_tracks_a_known_shift_and_rejects_inconsistent_tracks():
    from skimage import data

    img = data.camera()
    shifted = np.roll(np.roll(img, 3, axis=1), -2, axis=0)
    tracks = track_lk(img[50:450, 50:450], shifted[50:450, 50:450])
    assert len(tracks) > 100
    np.testing.assert_allclose(np.median(tracks.pts1 - tracks.pts0, axis=0), [3.0, -2.0], atol=0.05)
    # Noise-only second image: nothing survives the forward-backward check as a good track.
    noise = RNG.integers(0, 255, img.shape, dtype=np.uint8)
    assert len(track_lk(img, noise)) < 0.1 * track_lk(img, noise).detected


def test_bad_input_raises():
    with pytest.raises(ValueError, match="positive"):
        translational_flow(unit(POINTS), unit(POINTS), 0.0)
    with pytest.raises(ValueError, match="sizes differ"):
        track_lk(np.zeros((10, 10), np.uint8), np.zeros((12, 10), np.uint8))


def test_lk_with_predicted_start_tracks_large_motion():
    """A 90 px shift is beyond what the pyramid catches from a zero start; started at the
    predicted position LK tracks it."""
    from skimage import data

    img = data.camera()
    shifted = np.roll(img, 90, axis=1)
    g0, g1 = img[50:450, 100:400], shifted[50:450, 100:400]
    from mavcore.flow.optical_flow import FlowConfig, detect_shi_tomasi

    cfg = FlowConfig(max_level=1)
    pts = detect_shi_tomasi(g0, cfg)
    pts = pts[pts[:, 0] < 200]  # still inside after the shift
    plain = track_lk(g0, g1, pts, cfg)
    guided = track_lk(g0, g1, pts, cfg, guess=pts + [88.0, 1.0])
    good = lambda tr: np.sum(np.linalg.norm(tr.pts1 - tr.pts0 - [90, 0], axis=1) < 0.1)  # noqa: E731
    assert good(guided) > 0.8 * len(pts)
    assert good(plain) < 0.2 * len(pts)


def test_flow_predictor_is_exact_for_known_depth():
    from mavcore.flow.corridor import FlowPredictor

    R_cur_prev = euler_zyx_to_rotation(0.02, -0.01, 0.05)
    r = np.array([-0.1, 0.02, 0.01])  # previous frame origin seen from the current one
    P_prev = POINTS[:10]
    P_cur = P_prev @ R_cur_prev.T + r
    pred = FlowPredictor(R_cur_prev, r, np.arange(0, 20, 2), np.linalg.norm(P_prev, axis=1))
    ids = np.arange(0, 20, 2)
    np.testing.assert_allclose(pred(ids, unit(P_prev)), unit(P_cur), atol=1e-12)
    # Unknown distance: rotation only.
    np.testing.assert_allclose(
        pred(np.array([1]), unit(P_prev[:1])), unit(P_prev[:1] @ R_cur_prev.T)
    )
