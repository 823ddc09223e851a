"""The colour camera: auto exposure, motion blur from the true motion, sensor noise, JPEG."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mavcore.camera import PinholeCamera
from mavcore.geometry import make_pose
from mavcore.io.tum import TumSequence
from mavcore.synth import AutoExposureModel, Material, Scene, TexturedPlane, generate_sequence
from mavcore.synth.colour import (
    AutoExposure,
    blur_samples,
    encode_rgb,
    exposure_flow,
    sensor_noise,
    shutter_image,
)
from mavcore.synth.render import render_hits, render_rgb_motion_blur

from .conftest import SMALL_CAMERA

LOOK_X = make_pose([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]], [0.0, 0.0, 1.0])


def test_auto_exposure_follows_a_brightness_change_with_its_time_constant() -> None:
    """The view darkens 4x at frame 10: the gain's log error decays as exp(-t / tau)
    (sampled at the frame rate) and the exposed brightness returns to the target."""
    model = AutoExposureModel(time_constant_s=0.3, step_ev=0.0, min_gain=0.1, max_gain=10.0)
    fps = 30.0
    ae = AutoExposure(model, fps)
    scene_mean = [0.5] * 10 + [0.125] * 60
    gains = []
    for mean in scene_mean:
        gains.append(ae.gain(mean))
        ae.update(mean)
    gains = np.array(gains)
    brightness = gains * np.array(scene_mean)
    assert brightness[:10] == pytest.approx(model.target_mean)  # converged on the first view
    assert brightness[10] == pytest.approx(model.target_mean / 4)  # the step, uncorrected
    error = np.log2(model.target_mean / brightness[10:])
    k = np.arange(len(error))
    np.testing.assert_allclose(error, 2.0 * np.exp(-k / (fps * 0.3)), rtol=1e-9)
    assert brightness[-1] == pytest.approx(model.target_mean, rel=0.01)


def test_auto_exposure_steps_the_applied_gain() -> None:
    """The sensor applies the gain in 1/6-stop steps: a slow drift of the view makes the
    brightness hold, then jump, never change by less than a step."""
    model = AutoExposureModel(time_constant_s=0.2)
    ae = AutoExposure(model, 30.0)
    gains = []
    for mean in np.linspace(0.5, 0.2, 90):
        gains.append(ae.gain(mean))
        ae.update(mean)
    stops = np.log2(gains) / model.step_ev
    np.testing.assert_allclose(stops, np.round(stops), atol=1e-9)
    changes = np.flatnonzero(np.diff(stops))
    assert 3 <= len(changes) < 30  # steps, not a change every frame
    assert AutoExposure(AutoExposureModel(enabled=False), 30.0).gain(0.01) == 1.0


def _edge_scene() -> Scene:
    """A plain bright wall with a black vertical band: sharp edges 1 m ahead."""
    white = TexturedPlane(
        (1.0, 0.0, 1.0),
        (0.0, 1.0, 0.0),
        (0.0, 0.0, -1.0),
        (8.0, 8.0),
        "page",
        material=Material(contrast=0.0),
    )
    band = TexturedPlane(
        (0.999, -0.6, 1.0),
        (0.0, 1.0, 0.0),
        (0.0, 0.0, -1.0),
        (1.0, 8.0),
        "page",
        material=Material(albedo=0.0),
    )
    return Scene([white, band])


def test_blur_streak_is_as_long_as_the_true_image_motion() -> None:
    """Moving sideways at 1 m/s for a 20 ms exposure in front of a wall 1 m away: the
    image moves f v T / z = 4 px; each edge becomes a linear ramp over those 4 px, and the
    flow-based blur matches the average of sub-frame renders."""
    camera = PinholeCamera(200.0, 200.0, 79.5, 59.5, 160, 120)
    scene = _edge_scene()
    speed, exposure = 1.0, 0.02
    poses = []
    for t in (-exposure / 2, exposure / 2):
        T = LOOK_X.copy()
        T[1, 3] -= speed * t  # world -y is image right
        poses.append(T)
    rgb, hits = render_hits(scene, camera, LOOK_X)
    start, end = exposure_flow(hits.depth, camera, LOOK_X, poses)
    path = end - start
    # The black band is 1 mm nearer than the wall (4.004 px).
    np.testing.assert_allclose(path[..., 0], -camera.fx * speed * exposure / 1.0, rtol=2e-3)
    np.testing.assert_allclose(path[..., 1], 0.0, atol=1e-3)
    n = blur_samples(4.0, 5)
    blurred = shutter_image(rgb, start, end, exposure, 0.0, n)
    row = blurred[60, :, 1]
    sharp = rgb[60, :, 1]
    edge = int(np.flatnonzero(np.abs(np.diff(sharp)) > 0.3)[0])  # first sharp edge
    profile = row[edge - 6 : edge + 7]
    lo, hi = profile.min(), profile.max()
    ramp = np.flatnonzero((profile > lo + 0.05 * (hi - lo)) & (profile < hi - 0.05 * (hi - lo)))
    assert abs(len(ramp) - 4) <= 1
    sub = [LOOK_X.copy() for _ in range(n)]
    for T, t in zip(sub, np.linspace(-exposure / 2, exposure / 2, n)):
        T[1, 3] -= speed * t
    reference = render_rgb_motion_blur(scene, camera, sub)
    assert np.abs(blurred - reference)[:, 10:-10].mean() < 0.01


def test_rolling_shutter_slants_vertical_edges_by_the_motion_during_readout() -> None:
    """Moving sideways at 1 m/s with a 25 ms readout: the bottom row is exposed 25 ms after
    the top one, so a vertical edge 1 m away shifts by f v t_r / z = 5 px from top to
    bottom, and the middle row (the frame's time) stays where a global shutter puts it."""
    camera = PinholeCamera(200.0, 200.0, 79.5, 59.5, 160, 120)
    speed, readout = 1.0, 0.025
    poses = []
    for t in (-readout / 2, readout / 2):
        T = LOOK_X.copy()
        T[1, 3] -= speed * t
        poses.append(T)
    rgb, hits = render_hits(_edge_scene(), camera, LOOK_X)
    first, last = exposure_flow(hits.depth, camera, LOOK_X, poses)
    image = shutter_image(rgb, first, last, 0.0, readout, 1)

    def edge_column(img: np.ndarray, row: int) -> float:
        # Sub-pixel: where the profile first falls through half the white level.
        profile = img[row, :, 1]
        half = 0.5 * profile.max()
        k = int(np.flatnonzero((profile[:-1] >= half) & (profile[1:] < half))[0])
        return k + (profile[k] - half) / (profile[k] - profile[k + 1])

    top, middle, bottom = (edge_column(image, r) for r in (0, 60, 119))
    expected = camera.fx * speed * readout / 1.0
    assert top - bottom == pytest.approx(expected, abs=0.2)  # later rows: content moved left
    assert middle == pytest.approx(edge_column(rgb, 60), abs=0.1)


def test_sensor_noise_grows_with_gain_and_signal() -> None:
    flat = np.full((200, 200, 3), 0.25, np.float32)
    bright = np.full((200, 200, 3), 1.0, np.float32)
    rng = np.random.default_rng(0)
    std = {
        (name, gain): (sensor_noise(img, gain, 2.0, 3.0, rng) - gain * img).std() * 255
        for name, img in (("flat", flat), ("bright", bright))
        for gain in (1.0, 2.0)
    }
    assert std[("flat", 1.0)] == pytest.approx(np.hypot(2.0, 3.0 * 0.5), rel=0.03)
    assert std[("bright", 1.0)] == pytest.approx(np.hypot(2.0, 3.0), rel=0.03)
    assert std[("flat", 2.0)] == pytest.approx(2 * std[("flat", 1.0)], rel=0.03)


def test_jpeg_colour_files_decode_and_the_tum_reader_reads_them(tmp_path: Path) -> None:
    out = generate_sequence("xyz", tmp_path / "jpg", seed=2, n_frames=2, camera=SMALL_CAMERA)
    png = generate_sequence(
        "xyz", tmp_path / "png", seed=2, n_frames=2, camera=SMALL_CAMERA, jpeg_quality=0
    )
    seq, ref = TumSequence(out), TumSequence(png)
    assert all(f.rgb_path.suffix == ".jpg" for f in seq.frames)
    assert all(f.rgb_path.suffix == ".png" for f in ref.frames)
    a, b = seq.load_rgb(1).astype(float), ref.load_rgb(1).astype(float)
    assert a.shape == (SMALL_CAMERA.height, SMALL_CAMERA.width, 3)
    psnr = 10 * np.log10(255**2 / np.mean((a - b) ** 2))
    assert 25 < psnr < 50  # lossy (quality 85), but the same picture
    data, ext = encode_rgb(np.zeros((8, 8, 3), np.uint8), 0)
    assert ext == ".png" and data[:4] == b"\x89PNG"
