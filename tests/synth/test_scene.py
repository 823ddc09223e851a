"""Exact ray casting and distances on hand-made scenes."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.camera import PinholeCamera
from mavcore.geometry import make_pose
from mavcore.synth import Box, Cylinder, Scene, TexturedPlane, render_rgbd

CAM = PinholeCamera(100.0, 100.0, 39.5, 29.5, 80, 60)
LOOK_X = make_pose([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]], [0.0, 0.0, 1.0])


def test_fronto_parallel_plane_has_constant_exact_depth() -> None:
    wall = TexturedPlane((2.5, 0.0, 1.0), (0.0, 1.0, 0.0), (0.0, 0.0, -1.0), (20.0, 20.0), "brick")
    rgb, depth = render_rgbd(Scene([wall]), CAM, LOOK_X)
    assert rgb.shape == (60, 80, 3) and rgb.dtype == np.uint8
    assert depth.dtype == np.float32
    np.testing.assert_allclose(depth, 2.5, atol=1e-6)
    assert rgb.std() > 5  # a photograph, not a flat colour


def test_nothing_in_view_reads_zero_and_plane_edges_are_exact() -> None:
    # A 1 m wide panel 2 m ahead covers |x| <= 0.5 m: columns with |u - cx| <= 25 px.
    panel = TexturedPlane(
        (2.0, 0.0, 1.0), (0.0, 1.0, 0.0), (0.0, 0.0, -1.0), (1.0, 10.0), "coffee", None
    )
    _, depth = render_rgbd(Scene([panel]), CAM, LOOK_X)
    cols = np.abs(np.arange(80) - CAM.cx) * 2.0 / CAM.fx
    assert np.all(depth[:, cols < 0.5 - 1e-9] == np.float32(2.0))
    assert np.all(depth[:, cols > 0.5 + 1e-9] == 0.0)


def test_box_and_cylinder_depths() -> None:
    box = Box((3.0, 0.0, 1.0), (1.0, 4.0, 4.0), texture="coins")
    _, depth = render_rgbd(Scene([box]), CAM, LOOK_X)
    np.testing.assert_allclose(depth, 2.5, atol=1e-6)  # its near face at x = 2.5
    cyl = Cylinder((3.0, 0.0, -1.0), 0.4, 4.0, "rocket")
    _, depth = render_rgbd(Scene([cyl]), CAM, LOOK_X)
    # Exact check on all hit pixels: the hit lies on the cylinder (radius 0.4 about x=3, y=0).
    v, u = np.nonzero(depth > 0)
    assert len(u) > 0.3 * depth.size  # the cylinder fills a band in the middle of the view
    assert depth[:, 0].max() == 0.0 and depth[:, -1].max() == 0.0
    z = depth[v, u]
    side = -(u - CAM.cx) / CAM.fx * z  # world y of the hit
    np.testing.assert_allclose((z - 3.0) ** 2 + side**2, 0.16, atol=1e-5)


def test_distance_to_surface_of_primitives() -> None:
    scene = Scene(
        [
            TexturedPlane((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (2.0, 2.0), "gravel"),
            Cylinder((5.0, 0.0, 0.0), 1.0, 2.0, "rocket"),
            Box((-5.0, 0.0, 1.0), (2.0, 2.0, 2.0), 0.0, "coins"),
        ]
    )
    points = np.array(
        [
            [0.2, -0.3, 0.7],  # above the plane
            [2.0, 0.0, 0.0],  # beyond the plane's edge (1 m) and 2 m from the cylinder's side
            [5.0, 0.0, 1.0],  # cylinder axis: 1 m from the side
            [5.0, 0.0, 2.5],  # above the cylinder's top cap
            [-5.0, 0.0, 1.0],  # box centre: 1 m from every face
            [-5.0, 3.0, 3.0],  # beyond the box's edge: sqrt(2^2 + 1^2)
        ]
    )
    np.testing.assert_allclose(
        scene.distance_to_surface(points), [0.7, 1.0, 1.0, 0.5, 1.0, np.sqrt(5.0)], atol=1e-12
    )
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        scene.distance_to_surface(np.zeros((4, 2)))


def test_bad_primitives_are_rejected() -> None:
    with pytest.raises(ValueError, match="orthogonal"):
        TexturedPlane((0, 0, 0), (1, 0, 0), (1, 1, 0), (1, 1))
    with pytest.raises(ValueError, match="positive"):
        Box((0, 0, 0), (1, 0, 1))
    with pytest.raises(ValueError, match="unknown texture"):
        Scene([TexturedPlane((0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1), "no_such_photo")])
    with pytest.raises(ValueError, match="4x4"):
        Scene([Box((0, 0, 0), (1, 1, 1))]).raycast(CAM, np.eye(3))


def test_motion_blur_and_image_noise() -> None:
    from mavcore.synth.render import add_image_noise, render_hits, render_rgb_motion_blur

    scene = Scene(
        [TexturedPlane((2.0, 0.0, 1.0), (0.0, 1.0, 0.0), (0.0, 0.0, -1.0), (9, 9), "gravel")]
    )
    sharp, _ = render_hits(scene, CAM, LOOK_X)
    still = render_rgb_motion_blur(scene, CAM, [LOOK_X] * 3)
    np.testing.assert_allclose(still, sharp, atol=1e-6)
    # Sideways motion of 4 cm during the exposure: 2 px at 2 m, smearing along image x.
    moving = []
    for dy in np.linspace(-0.02, 0.02, 5):
        T = LOOK_X.copy()
        T[1, 3] = dy
        moving.append(T)
    blurred = render_rgb_motion_blur(scene, CAM, moving)

    def grad_x(img):
        return float(np.abs(np.diff(img, axis=1)).mean())

    def grad_y(img):
        return float(np.abs(np.diff(img, axis=0)).mean())

    loss_x = grad_x(blurred) / grad_x(sharp)
    loss_y = grad_y(blurred) / grad_y(sharp)
    assert loss_x < 0.7 and loss_x < 0.8 * loss_y  # smeared mostly along the motion
    noisy = add_image_noise(sharp, 3.0, np.random.default_rng(0))
    assert (noisy - sharp).std() * 255 == pytest.approx(3.0, rel=0.05)
    assert add_image_noise(sharp, 0.0, np.random.default_rng(0)) is sharp


def test_lab_posters_and_rugs_lie_flat_on_a_supporting_surface() -> None:
    """No poster or rug overhangs its wall, floor or desk top (no floating sheets)."""
    from mavcore.synth import lab_scene

    prims = lab_scene().primitives
    sheets = [i for i, p in enumerate(prims) if isinstance(p, TexturedPlane) and max(p.size) < 2.0]
    assert len(sheets) >= 10
    for i in sheets:
        others = Scene([p for j, p in enumerate(prims) if j != i])
        assert others.distance_to_surface(prims[i].corners()).max() < 3e-3, prims[i]
