"""The ViSP cylinder tracker on images rendered by mavcore.synth (textured cylinder in front of
a textured background, with image noise), and in the closed loop."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.servo import (
    CylinderGeometry,
    CylinderTracker,
    PlanarQuadrotor,
    ServoGains,
    SimulationConfig,
    simulate,
)
from mavcore.servo.camera_sim import CylinderCamera, default_camera, tracker_measure
from mavcore.servo.minsnap import min_snap
from mavcore.servo.simulation import filter_for_noise

GEOM = CylinderGeometry()


@pytest.fixture(scope="module")
def camera_sim() -> CylinderCamera:
    return CylinderCamera(GEOM, noise_levels=2.0, seed=1)


def test_rendered_cylinder_edges_found_within_one_pixel(camera_sim):
    rng = np.random.default_rng(0)
    errors = []
    for _ in range(12):
        r = np.array([rng.uniform(-0.3, 0.3), rng.uniform(0.5, 1.8)])
        theta = rng.uniform(-0.2, 0.2)
        tracker = CylinderTracker(camera_sim.camera)  # fresh: detection + moving edges
        e = tracker.track(camera_sim.render(r, theta))
        assert e.ok and e.redetected
        truth = camera_sim.true_edges_px(r, theta)
        errors.append(np.abs(e.u - truth))
        np.testing.assert_allclose(e.x, (e.u - camera_sim.camera.cx) / camera_sim.camera.fx)
    assert np.max(errors) < 1.0


def test_tracking_along_a_descent_stays_within_one_pixel(camera_sim):
    tracker = CylinderTracker(camera_sim.camera)
    worst = 0.0
    for k, z in enumerate(np.linspace(1.6, 0.7, 15)):
        r, theta = np.array([0.1 - 0.01 * k, z]), 0.1 * np.sin(0.5 * k)
        e = tracker.track(camera_sim.render(r, theta))
        assert e.ok, f"lost at frame {k}"
        worst = max(worst, float(np.max(np.abs(e.u - camera_sim.true_edges_px(r, theta)))))
    assert worst < 1.0
    assert tracker.tracking


def test_tracker_rejects_bad_images():
    tracker = CylinderTracker(default_camera())
    with pytest.raises(ValueError, match="uint8"):
        tracker.track(np.zeros((240, 320), np.float32))
    with pytest.raises(ValueError, match="320x240"):
        tracker.track(np.zeros((100, 100), np.uint8))
    assert not tracker.track(
        np.full((240, 320), 80, np.uint8)
    ).ok  # no cylinder: not found, no guess


def test_closed_loop_with_tracker_in_the_loop_converges(camera_sim):
    geom, veh = GEOM, PlanarQuadrotor()
    v_goal = geom.gamma([0.0, 1.0])
    traj = min_snap(np.array([v_goal, v_goal]), [0.0, 2.5])
    cfg = filter_for_noise(SimulationConfig(noise=0.3 / 300.0)).model_copy(update={"noise": 0.0})
    log: list = []
    res = simulate(
        geom,
        veh,
        ServoGains(),
        traj,
        cfg,
        initial_image_error=0.1,
        measure=tracker_measure(camera_sim, log=log),
    )
    assert res.converged, res.failed
    err = np.linalg.norm(res.v - res.v_d, axis=1)
    assert err[-10:].mean() < 0.1 * err[0]
    assert len(log) == len(res.t) and all(entry[2] is not None for entry in log)


def test_cylinder_out_of_view_is_reported_lost_not_guessed(camera_sim):
    # Edges beyond the 320 px image: no band, whether detecting afresh or while tracking.
    tracker = CylinderTracker(camera_sim.camera)
    assert tracker.track(camera_sim.render(np.array([0.40, 1.0]), 0.0)).ok  # in view, near the edge
    for x in (0.6, 0.8, 1.2):
        r = np.array([x, 1.0 + 0.5 * (x > 1)])
        assert camera_sim.true_edges_px(r, 0.0).min() > camera_sim.camera.width
        assert not CylinderTracker(camera_sim.camera).track(camera_sim.render(r, 0.0)).ok
        assert not tracker.track(camera_sim.render(r, 0.0)).ok
