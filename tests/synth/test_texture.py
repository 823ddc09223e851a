"""Photo textures: mirrored tiling, mip levels, and corners on rendered frames."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from mavcore.camera import PinholeCamera
from mavcore.features import CornerOptions, detect_corners
from mavcore.synth import get_preset, render_rgbd
from mavcore.synth.textures import photo_texture


def test_mirrored_tiling_is_seamless_and_exact_at_texel_centres() -> None:
    tex = photo_texture("brick")
    h, w = tex.shape
    img = tex.levels[0]
    cols = (np.arange(w) + 0.5) / w
    row = np.full(w, (10 + 0.5) / h)
    np.testing.assert_allclose(tex.sample(cols, row, np.ones(w)), img[10], atol=1e-4)
    # The next copy is the mirror image: s = 1 + x shows column w - 1 - x.
    np.testing.assert_allclose(tex.sample(1.0 + cols, row, np.ones(w)), img[10, ::-1], atol=1e-4)
    np.testing.assert_allclose(tex.sample(-cols, row, np.ones(w)), img[10], atol=1e-4)
    with pytest.raises(ValueError, match="unknown texture"):
        photo_texture("nope")


def test_far_pixels_sample_a_coarser_level() -> None:
    tex = photo_texture("gravel")
    s = np.random.default_rng(0).random(2000)
    t = np.random.default_rng(1).random(2000)
    near = tex.sample(s, t, np.ones_like(s))
    far = tex.sample(s, t, np.full_like(s, 8.0))  # a pixel covering 8 texels: level 3
    assert far.std() < 0.8 * near.std()  # pre-filtered: less aliasing energy
    assert abs(far.mean() - near.mean()) < 0.02


@pytest.mark.parametrize("name", ["xyz", "mav"])
def test_rendered_frames_have_corners_everywhere(name: str) -> None:
    """Photographs, not flat colours: AGAST finds corners spread over the whole view."""
    camera = PinholeCamera.preset("ros_default")
    preset = get_preset(name)
    T = preset.make_trajectories()[0].camera_poses([8.0])[0]
    rgb, _ = render_rgbd(preset.make_scene(), camera, T, optics_blur_px=0.5)
    gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    corners = detect_corners(gray, CornerOptions(num_levels=1, cell_size=80, max_per_cell=0))
    assert len(corners) > 500
    cells = {(int(x) // 80, int(y) // 80) for x, y in corners[:, :2]}
    assert len(cells) >= 0.9 * (640 // 80) * (480 // 80)


def test_detail_fades_continuously_across_mip_levels() -> None:
    """Trilinear filtering: no jump where the pixel footprint crosses a power of two."""
    tex = photo_texture("gravel")
    rng = np.random.default_rng(2)
    s, t = rng.random(5000), rng.random(5000)
    for footprint in (2.0, 4.0, 8.0):
        below = tex.sample(s, t, np.full_like(s, footprint * 0.999))
        above = tex.sample(s, t, np.full_like(s, footprint * 1.001))
        assert np.abs(below - above).max() < 0.01
    half_way = tex.sample(s, t, np.full_like(s, 2**1.5))
    ends = tex.sample(s, t, np.full_like(s, 2.0)), tex.sample(s, t, np.full_like(s, 4.0))
    np.testing.assert_allclose(half_way, 0.5 * (ends[0] + ends[1]), atol=1e-5)
