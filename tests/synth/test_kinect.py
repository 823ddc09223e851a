"""The Kinect v1 depth model (thesis (3.1)-(3.3)) on exact synthetic depth: quantization,
correlated noise, holes at edges, dark and shiny surfaces, IR-to-colour registration."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.camera import PinholeCamera
from mavcore.geometry import make_pose
from mavcore.synth import (
    Box,
    KinectModel,
    Material,
    Scene,
    TexturedPlane,
    kinect_depth,
    register_depth,
    render_depth,
)
from mavcore.synth.kinect import correlated_noise
from scipy.spatial.transform import Rotation

CAM = PinholeCamera(200.0, 200.0, 79.5, 59.5, 160, 120)
LOOK_X = make_pose([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]], [0.0, 0.0, 1.0])
# Every error source off: exact depth unless a test turns one on.
EXACT = KinectModel(
    disparity_step_px=0.0,
    disparity_sigma_px=0.0,
    correlated_sigma_px=0.0,
    edge_hole_probability=0.0,
    edge_mixed_probability=0.0,
    ir_signal_sigma=0.0,
    shadow_fill_px=0.0,
    dropout=0.0,
)


def _wall_at(x: float, material: Material = Material()) -> Scene:
    return Scene(
        [
            TexturedPlane(
                (x, 0.0, 1.0),
                (0.0, 1.0, 0.0),
                (0.0, 0.0, -1.0),
                (40.0, 40.0),
                "brick",
                material=material,
            )
        ]
    )


def _sensor(scene: Scene, model: KinectModel, seed: int = 0, camera: PinholeCamera = CAM):
    depth, hits = render_depth(scene, camera, LOOK_X)
    noisy = kinect_depth(
        depth,
        hits.cos_incidence,
        model,
        np.random.default_rng(seed),
        camera.fx,
        **scene.material_maps(hits.surface),
    )
    return depth, noisy


def test_depth_error_grows_with_the_square_of_depth() -> None:
    model = KinectModel(dropout=0.0)
    fb = model.focal_px * model.baseline_m
    # Correlated and independent matching noise plus the uniform quantization error.
    sigma_d = np.sqrt(
        model.disparity_sigma_px**2 + model.correlated_sigma_px**2 + model.disparity_step_px**2 / 12
    )
    stds = []
    for z in (1.0, 2.0, 3.0, 4.0):
        depth, noisy = _sensor(_wall_at(z), model, seed=int(z))
        err = noisy[noisy > 0] - depth[noisy > 0]
        assert (noisy > 0).mean() > 0.98  # a white wall reads up to 4 m
        assert abs(err.mean()) < 0.1 * err.std() + 1e-4  # unbiased
        predicted = z**2 * sigma_d / fb  # first-order error of (3.3)
        assert err.std() == pytest.approx(predicted, rel=0.25)
        stds.append(err.std())
    assert np.all(np.diff(stds) > 0)


def test_quantized_depths_take_only_the_levels_of_3_3() -> None:
    model = EXACT.model_copy(update={"disparity_step_px": 0.125})
    _, noisy = _sensor(_wall_at(3.0), model)
    fb, zf = model.focal_px * model.baseline_m, model.reference_depth_m
    d = fb * (1 / 3.0 - 1 / zf)
    level = zf / (1 + zf * np.round(d / 0.125) * 0.125 / fb)
    np.testing.assert_allclose(np.unique(noisy), [level], rtol=1e-6)


def test_quantization_steps_follow_the_z_squared_law() -> None:
    """A floor seen obliquely (camera rolled, so depth varies along the rows too) spans
    0.8-2.5 m: neighbouring depth levels are Z^2 * step / (f b) apart (1.8 mm at 0.8 m,
    18 mm at 2.5 m)."""
    floor = Scene(
        [TexturedPlane((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (40.0, 40.0), "gravel")]
    )
    model = EXACT.model_copy(update={"disparity_step_px": 0.125, "max_incidence_deg": 89.0})
    camera = PinholeCamera(580.0, 580.0, 319.5, 239.5, 640, 480)
    look = Rotation.from_euler("ZYX", [0.0, 30.0, 25.0], degrees=True).as_matrix()
    T = make_pose(look @ LOOK_X[:3, :3], [0.0, 0.0, 0.6])  # pitched down 30, rolled 25 deg
    depth, hits = render_depth(floor, camera, T)
    noisy = kinect_depth(depth, hits.cos_incidence, model, np.random.default_rng(0), camera.fx)
    levels = np.unique(noisy[noisy > 0])
    gaps, mids = np.diff(levels), 0.5 * (levels[1:] + levels[:-1])
    fb = model.focal_px * model.baseline_m
    assert mids.min() < 1.0 and mids.max() > 2.4
    np.testing.assert_allclose(gaps, mids**2 * 0.125 / fb, rtol=0.02)


def test_matching_noise_is_spatially_correlated() -> None:
    """The correlated part is white noise under a Gaussian of length l: neighbours
    correlate by exp(-1 / (4 l^2)) and the field has unit std."""
    field = correlated_noise((400, 400), 1.5, np.random.default_rng(4))
    assert field.std() == pytest.approx(1.0, rel=0.03)
    lag1 = np.mean(field[:, 1:] * field[:, :-1]) / field.var()
    assert lag1 == pytest.approx(np.exp(-1 / (4 * 1.5**2)), abs=0.02)
    # In the sensor model: the depth error of neighbouring pixels correlates, the
    # independent part alone would not (CAM is 160 px wide: l = 1.5 * 160 / 640 px... so
    # use a full-resolution camera here).
    wide = PinholeCamera(580.0, 580.0, 319.5, 239.5, 640, 480)
    model = EXACT.model_copy(update={"correlated_sigma_px": 0.06})
    depth, noisy = _sensor(_wall_at(2.0), model, camera=wide)
    err = (noisy - depth)[100:380, 100:540]
    lag1 = np.mean(err[:, 1:] * err[:, :-1]) / err.var()
    assert lag1 == pytest.approx(np.exp(-1 / (4 * 1.5**2)), abs=0.03)


def test_no_reading_beyond_range_or_at_grazing_incidence() -> None:
    model = KinectModel(dropout=0.0)
    for x in (0.3, 5.0):  # closer than 0.5 m, beyond 4.5 m
        assert np.all(_sensor(_wall_at(x), model)[1] == 0)
    # A floor seen from 1 m height, looking horizontally: far rows meet it at grazing angles.
    floor = Scene(
        [TexturedPlane((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (40.0, 40.0), "gravel")]
    )
    depth, hits = render_depth(floor, CAM, LOOK_X)
    noisy = kinect_depth(depth, hits.cos_incidence, model, np.random.default_rng(2), CAM.fx)
    oblique = (depth > 0) & (hits.cos_incidence < np.cos(np.deg2rad(model.max_incidence_deg)))
    assert oblique.any() and np.all(noisy[oblique] == 0)


@pytest.mark.parametrize("projector_right", [False, True])
def test_projector_shadow_on_the_side_away_from_the_projector(projector_right: bool) -> None:
    """A box 1.5 m away in front of a wall 3 m away: the projector, b beside the camera,
    leaves a shadow strip of f b (1/1.5 - 1/3) pixels on the wall beside the box, on the
    side away from the projector, and none on the other side."""
    # World +y is image left: the box covers the middle columns, its face at x = 1.5.
    box = Box((1.5 + 0.25, 0.0, 1.0), (0.5, 0.6, 3.0), 0.0, "coins")
    scene = Scene([box, _wall_at(3.0).primitives[0]])
    model = EXACT.model_copy(update={"projector_right": projector_right})
    depth, noisy = _sensor(scene, model)
    row = CAM.height // 2
    on_box = np.flatnonzero(depth[row] < 2.0)
    left_edge, right_edge = on_box[0], on_box[-1]
    assert np.all(noisy[row, on_box] > 0)  # the box itself is lit
    expected = CAM.fx * model.baseline_m * (1 / 1.5 - 1 / 3.0)
    left_gap = left_edge - 1 - np.flatnonzero(noisy[row, :left_edge] > 0)[-1]
    right_gap = np.argmax(noisy[row, right_edge + 1 :] > 0)
    shadow, lit = (left_gap, right_gap) if projector_right else (right_gap, left_gap)
    assert abs(shadow - expected) <= 1.0
    assert lit == 0
    # The correlation window fills fill_px (here 4 x 200/580 = 1.4 px) of the shadow from
    # each rim with the lit neighbour's depth: the near box fattens, the wall advances.
    filled = _sensor(scene, model.model_copy(update={"shadow_fill_px": 4.0}))[1][row]
    fill = 4.0 * CAM.fx / model.focal_px
    gap = np.flatnonzero((filled == 0) & (depth[row] > 0))
    assert abs(len(gap) - (expected - 2 * np.floor(fill))) <= 1.0
    near_side, far_side = (
        (gap[-1] + 1, gap[0] - 1) if projector_right else (gap[0] - 1, gap[-1] + 1)
    )
    assert filled[near_side] == pytest.approx(1.5) and filled[far_side] == pytest.approx(3.0)


def test_edge_band_has_holes_and_mixed_depths_only_along_edges() -> None:
    box = Box((1.5 + 0.25, 0.0, 1.0), (0.5, 0.6, 3.0), 0.0, "coins")
    scene = Scene([box, _wall_at(3.0).primitives[0]])
    model = EXACT.model_copy(
        update={
            "projector_shadows": False,
            "edge_hole_probability": 0.5,
            "edge_mixed_probability": 0.5,
            "edge_band_px": 4.0,
        }
    )
    depth, noisy = _sensor(scene, model)
    band_px = 1  # 4 nominal pixels at CAM's 160 / 640 scale
    near_edge = np.zeros(depth.shape, bool)
    jump = np.abs(np.diff(depth, axis=1)) > 0.5
    for shift in range(-band_px, band_px + 2):
        near_edge |= np.roll(np.pad(jump, ((0, 0), (0, 1))), shift, axis=1)
    holes = (noisy == 0) & (depth > 0)
    changed = (noisy > 0) & (np.abs(noisy - depth) > 1e-4)
    assert holes.any() and changed.any()
    assert not np.any(holes & ~near_edge) and not np.any(changed & ~near_edge)
    # Mixed readings lie between the two sides of the edge.
    assert np.all((noisy[changed] > 1.5 - 1e-3) & (noisy[changed] < 3.0 + 1e-3))


def test_dark_surfaces_read_only_up_close_and_shiny_ones_not_along_their_normal() -> None:
    model = KinectModel(dropout=0.0)
    black = Material(albedo=0.2, ir_reflectance=0.04)
    near = _sensor(_wall_at(0.9, black), model)[1]
    far = _sensor(_wall_at(2.0, black), model)[1]
    white = _sensor(_wall_at(2.0), model)[1]
    assert (near > 0).mean() > 0.9 and (far > 0).mean() < 0.05 and (white > 0).mean() > 0.98
    # A glossy wall seen head on: the mirrored pattern saturates around the normal.
    gloss = Material(ir_reflectance=0.8, specular=0.4, gloss_deg=8.0)
    depth, hits = render_depth(_wall_at(1.5, gloss), CAM, LOOK_X)
    shiny = _sensor(_wall_at(1.5, gloss), model)[1]
    angle = np.rad2deg(np.arccos(np.clip(hits.cos_incidence, 0, 1)))
    assert (shiny[angle < 4.0] == 0).mean() > 0.95
    assert (shiny[angle > 14.0] > 0).mean() > 0.98


def test_registration_from_the_ir_camera_leaves_border_and_occlusion_holes() -> None:
    """IR camera 2.5 cm left of the colour camera, f 580 px against 525: the registered
    depth equals the colour camera's own away from edges, lacks a border (wider on the
    right) and has an occlusion strip of f b (1/z_near - 1/z_far) right of a near box."""
    rgb_cam = PinholeCamera.preset("ros_default").scaled(0.25)
    model = EXACT.model_copy(update={"projector_shadows": False})
    ir_cam = model.ir_camera(rgb_cam)
    box = Box((1.5 + 0.25, 0.0, 1.0), (0.5, 0.6, 3.0), 0.0, "coins")
    scene = Scene([box, _wall_at(3.0).primitives[0]])
    T_world_ir = LOOK_X @ model.T_rgb_ir()
    depth_ir, _ = render_depth(scene, ir_cam, T_world_ir)
    registered = register_depth(depth_ir, ir_cam, rgb_cam, model.T_rgb_ir())
    exact, _ = render_depth(scene, rgb_cam, LOOK_X)
    both = (registered > 0) & (exact > 0)
    close = np.abs(registered - exact) < 1e-4
    assert close[both].mean() > 0.97  # off only where a pixel rounds across the edge
    row = rgb_cam.height // 2
    cols = np.flatnonzero(registered[row] > 0)
    left_border, right_border = cols[0], rgb_cam.width - 1 - cols[-1]
    assert 0 < left_border < right_border
    on_box = np.flatnonzero(exact[row] < 2.0)
    gap = np.argmax(registered[row, on_box[-1] + 1 :] > 0)
    expected = rgb_cam.fx * 0.025 * (1 / 1.5 - 1 / 3.0)
    assert abs(gap - expected) <= 1.0
    assert registered[row, on_box[0] - 1] > 0  # nothing hidden left of the box


def test_registration_error_misaligns_by_the_calibration_rotation() -> None:
    rgb_cam = PinholeCamera.preset("ros_default").scaled(0.5)
    model = EXACT.model_copy(update={"projector_shadows": False})
    ir_cam = model.ir_camera(rgb_cam)
    box = Box((1.5 + 0.25, 0.0, 1.0), (0.5, 0.6, 3.0), 0.0, "coins")
    scene = Scene([box, _wall_at(3.0).primitives[0]])
    depth_ir, _ = render_depth(scene, ir_cam, LOOK_X @ model.T_rgb_ir())
    yaw = np.deg2rad(0.5)  # calibration off by 0.5 deg about the vertical (camera y)
    R = np.array([[np.cos(yaw), 0, np.sin(yaw)], [0, 1, 0], [-np.sin(yaw), 0, np.cos(yaw)]])
    wrong = model.T_rgb_ir() @ make_pose(R, [0.0, 0.0, 0.0])
    good = register_depth(depth_ir, ir_cam, rgb_cam, model.T_rgb_ir())
    bad = register_depth(depth_ir, ir_cam, rgb_cam, wrong)
    row = rgb_cam.height // 2
    edge_good = np.flatnonzero((good[row] > 0) & (good[row] < 2.0))[0]
    edge_bad = np.flatnonzero((bad[row] > 0) & (bad[row] < 2.0))[0]
    assert abs((edge_bad - edge_good) - rgb_cam.fx * np.tan(yaw)) <= 1.0
