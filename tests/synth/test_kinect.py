"""The structured-light depth model (thesis (3.1)-(3.3)) on exact synthetic depth."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.camera import PinholeCamera
from mavcore.geometry import make_pose
from mavcore.synth import Box, KinectModel, Scene, TexturedPlane, kinect_depth, render_depth

CAM = PinholeCamera(200.0, 200.0, 79.5, 59.5, 160, 120)
LOOK_X = make_pose([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]], [0.0, 0.0, 1.0])


def _wall_at(x: float) -> Scene:
    return Scene(
        [TexturedPlane((x, 0.0, 1.0), (0.0, 1.0, 0.0), (0.0, 0.0, -1.0), (40.0, 40.0), "brick")]
    )


def test_depth_error_grows_with_the_square_of_depth() -> None:
    model = KinectModel(dropout=0.0)
    fb = model.focal_px * model.baseline_m
    # Matching noise plus the uniform quantization error of the disparity step.
    sigma_d = np.sqrt(model.disparity_sigma_px**2 + model.disparity_step_px**2 / 12)
    rng = np.random.default_rng(0)
    stds = []
    for z in (1.0, 2.0, 3.0, 4.0):
        depth, hits = render_depth(_wall_at(z), CAM, LOOK_X)
        noisy = kinect_depth(depth, hits.cos_incidence, model, rng, CAM.fx)
        err = noisy[noisy > 0] - depth[noisy > 0]
        assert noisy.mean() > 0 and (noisy > 0).mean() > 0.99
        assert abs(err.mean()) < 0.1 * err.std() + 1e-4  # unbiased
        predicted = z**2 * sigma_d / fb  # first-order error of (3.3)
        assert err.std() == pytest.approx(predicted, rel=0.25)
        stds.append(err.std())
    assert np.all(np.diff(stds) > 0)


def test_quantized_depths_take_only_the_levels_of_3_3() -> None:
    model = KinectModel(disparity_sigma_px=0.0, dropout=0.0)
    depth, hits = render_depth(_wall_at(3.0), CAM, LOOK_X)
    noisy = kinect_depth(depth, hits.cos_incidence, model, np.random.default_rng(1), CAM.fx)
    fb, zf = model.focal_px * model.baseline_m, model.reference_depth_m
    d = fb * (1 / 3.0 - 1 / zf)
    level = zf / (1 + zf * np.round(d / 0.125) * 0.125 / fb)
    np.testing.assert_allclose(np.unique(noisy), [level], rtol=1e-6)


def test_no_reading_beyond_range_or_at_grazing_incidence() -> None:
    model = KinectModel(dropout=0.0)
    rng = np.random.default_rng(2)
    for x in (0.3, 5.0):  # closer than 0.5 m, beyond 4.5 m
        depth, hits = render_depth(_wall_at(x), CAM, LOOK_X)
        assert np.all(kinect_depth(depth, hits.cos_incidence, model, rng, CAM.fx) == 0)
    # A floor seen from 1 m height, looking horizontally: far rows meet it at grazing angles.
    floor = Scene(
        [TexturedPlane((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (40.0, 40.0), "gravel")]
    )
    depth, hits = render_depth(floor, CAM, LOOK_X)
    noisy = kinect_depth(depth, hits.cos_incidence, model, rng, CAM.fx)
    oblique = (depth > 0) & (hits.cos_incidence < np.cos(np.deg2rad(model.max_incidence_deg)))
    assert oblique.any() and np.all(noisy[oblique] == 0)


def test_projector_shadow_beside_an_occluding_edge() -> None:
    """A box 1.5 m away in front of a wall 3 m away: the projector, b to the camera's left,
    leaves a shadow strip of f b (1/1.5 - 1/3) pixels on the wall right of the box."""
    # World +y is image left: the box covers the left half of the view, its face at x = 1.5.
    box = Box((1.5 + 0.25, 0.5, 1.0), (0.5, 1.0, 3.0), 0.0, "coins")
    scene = Scene([box, _wall_at(3.0).primitives[0]])
    depth, hits = render_depth(scene, CAM, LOOK_X)
    model = KinectModel(disparity_sigma_px=0.0, disparity_step_px=0.0, dropout=0.0)
    noisy = kinect_depth(depth, hits.cos_incidence, model, np.random.default_rng(3), CAM.fx)
    row = CAM.height // 2
    edge = int(np.nonzero(depth[row] > 2.0)[0][0])  # first wall column right of the box
    assert depth[row, edge - 1] == pytest.approx(1.5)
    width = np.argmax(noisy[row, edge:] > 0)
    expected = CAM.fx * model.baseline_m * (1 / 1.5 - 1 / 3.0)
    assert abs(width - expected) <= 1.0
    assert np.all(noisy[row, : edge - 1] > 0)  # the box itself is lit
