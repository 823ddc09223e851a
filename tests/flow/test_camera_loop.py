"""Camera in the loop: corridor walls rendered by mavcore.synth, features from LK."""

from __future__ import annotations

import numpy as np
from mavcore.flow.camera_loop import CameraSensor, corridor_scene, side_camera_rotation, wide_camera
from mavcore.flow.corridor import CORRIDORS, CorridorConfig, run_corridor
from mavcore.synth import render_rgbd


def test_side_cameras_see_the_walls_at_the_right_depth():
    """A camera yawed 90 deg right, 0.5 m from the right wall of the 1 m wide part, sees
    the wall at 0.5 m depth across the image centre (frames: corridor z down, synth z up)."""
    corridor = CORRIDORS["thesis"]
    sensor = CameraSensor(corridor, np.random.default_rng(0), camera_yaw_deg=90.0, image_noise=0)
    x = 7.0
    p = np.array([x, float(corridor.centre_at(x)), 0.0])
    cam = sensor.cams[1]  # +yaw: right
    T_ned_cam = np.eye(4)
    T_ned_cam[:3, :3] = cam.R_body_cam
    T_ned_cam[:3, 3] = p
    from mavcore.flow.camera_loop import T_SYNTH_NED

    _, depth = render_rgbd(sensor.scene, cam.camera, T_SYNTH_NED @ T_ned_cam)
    h, w = depth.shape
    assert abs(depth[h // 2, w // 2] - 0.5) < 1e-3
    R = side_camera_rotation(np.pi / 2)
    np.testing.assert_allclose(R @ [0, 0, 1], [0, 1, 0], atol=1e-12)  # optical axis to the right
    assert len(corridor_scene(corridor).planes) == 2 * (len(corridor.x) - 1) + 2  # + floor, ceiling


def test_short_camera_in_the_loop_flight():
    """Three seconds of the corridor with rendered images and real LK tracking: features
    are tracked on both walls, the velocity estimate follows the truth, no collision."""
    cfg = CorridorConfig(sensing="camera", max_time=3.0, seed=0)
    run = run_corridor(cfg)
    # Camera mode solves with RANSAC among the tracks: LK loses the fastest ones.
    assert run.config.robust_features == cfg.camera_robust_features == 8
    assert run.metrics["collisions"] == 0
    assert np.mean(run.n_features[5:]) > 40
    err = np.linalg.norm(run.v_est - run.v_true, axis=1)
    assert np.sqrt(np.mean(err**2)) < 0.3
    assert np.linalg.norm(run.v[-1, :2]) > 0.5  # it is flying, not hovering
    cam = wide_camera(110.0, 640, 400)
    assert abs(2 * np.degrees(np.arctan(0.5 * cam.width / cam.fx)) - 110.0) < 1e-9
