"""Photographic textures for the synthetic scenes.

Surfaces are covered with real photographs bundled with scikit-image, so corner
detectors and descriptors meet the gradients of real images instead of flat colours.
Each texture carries a mip pyramid: a pixel that covers several texels samples a
coarser level, which avoids the aliasing (and the spurious corners) a plain bilinear
lookup produces on far or oblique surfaces.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache

import cv2
import numpy as np
from numpy.typing import NDArray

# scikit-image images shipped inside the wheel (no download needed). Grey ones are
# tinted so that neighbouring surfaces differ in colour as well as in pattern.
PHOTO_NAMES: tuple[str, ...] = (
    "astronaut",
    "brick",
    "camera",
    "chelsea",
    "coffee",
    "coins",
    "grass",
    "gravel",
    "hubble_deep_field",
    "immunohistochemistry",
    "moon",
    "page",
    "retina",
    "rocket",
    "text",
)

_TINTS: dict[str, tuple[float, float, float]] = {
    "brick": (1.0, 0.72, 0.55),
    "camera": (0.85, 0.9, 1.0),
    "coins": (1.0, 0.9, 0.6),
    "grass": (0.7, 1.0, 0.6),
    "gravel": (0.95, 0.9, 0.8),
    "moon": (0.8, 0.85, 1.0),
    "page": (1.0, 0.97, 0.88),
    "text": (0.9, 1.0, 0.95),
}

_MAX_SIDE = 1024  # photographs larger than this are downsized once (memory, cache)


@dataclass(frozen=True)
class Texture:
    """A photograph as a mip pyramid of float32 RGB images in [0, 1].

    ``levels[0]`` is the full resolution; each further level halves both sides.
    """

    name: str
    levels: tuple[NDArray[np.float32], ...] = field(repr=False)

    @property
    def shape(self) -> tuple[int, int]:
        """(height, width) of the full-resolution image, texels."""
        h, w = self.levels[0].shape[:2]
        return h, w

    @property
    def mean_colour(self) -> NDArray[np.float32]:
        """(3,) mean RGB of the photograph (from its coarsest mip level)."""
        return self.levels[-1].reshape(-1, 3).mean(axis=0).astype(np.float32)

    def sample(self, s: NDArray, t: NDArray, texel_footprint: NDArray) -> NDArray[np.float32]:
        """Colours at texture coordinates ``s, t`` (in units of the full image: 1.0 is one
        image width / height; values outside [0, 1) repeat the image mirrored, so tiles join
        without seams). ``texel_footprint`` is the size of the pixel on the surface in
        full-resolution texels and selects the mip levels. Returns (N, 3) float32."""
        s = np.asarray(s, dtype=np.float32).ravel()
        t = np.asarray(t, dtype=np.float32).ravel()
        # Trilinear filtering: blend the two mip levels around log2(footprint), so detail
        # fades smoothly with distance instead of jumping where the level changes (which
        # would make corners flicker from frame to frame).
        top = len(self.levels) - 1
        level = np.log2(np.maximum(np.asarray(texel_footprint, dtype=np.float32).ravel(), 1.0))
        level = np.minimum(level, np.float32(top))
        base = np.minimum(level.astype(np.int32), max(top - 1, 0))
        frac = (level - base)[:, None]
        out = np.empty((s.size, 3), np.float32)
        for lv in np.unique(base):
            sel = np.flatnonzero(base == lv)
            fine = _bilinear_mirrored(self.levels[lv], s[sel], t[sel])
            if top == 0:
                out[sel] = fine
                continue
            coarse = _bilinear_mirrored(self.levels[lv + 1], s[sel], t[sel])
            out[sel] = fine + frac[sel] * (coarse - fine)
        return out


def _bilinear_mirrored(image: NDArray[np.float32], s: NDArray, t: NDArray) -> NDArray[np.float32]:
    """Bilinear lookup (OpenCV remap) in the mirrored repetition of ``image``."""
    h, w = image.shape[:2]
    # Texel centres sit at (k + 0.5) / size. The mirrored image has period 2 size and is
    # symmetric about -0.5, so fold every coordinate into [-1, size - 1]; OpenCV's
    # reflecting border (texel -1 = texel 0) completes the interpolation there.
    x = np.mod(s * w - 0.5, 2 * w)
    x = np.where(x >= w, 2 * w - 1 - x, x)
    y = np.mod(t * h - 0.5, 2 * h)
    y = np.where(y >= h, 2 * h - 1 - y, y)
    # remap wants 2-D maps with fewer than 32767 rows: lay the samples out in rows.
    n = len(x)
    cols = 1024
    rows = max(-(-n // cols), 1)
    pad = rows * cols - n
    map_x = np.pad(x.astype(np.float32), (0, pad)).reshape(rows, cols)
    map_y = np.pad(y.astype(np.float32), (0, pad)).reshape(rows, cols)
    out = cv2.remap(image, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    return np.asarray(out, np.float32).reshape(-1, 3)[:n]


@cache
def photo_texture(name: str) -> Texture:
    """The named scikit-image photograph (see :data:`PHOTO_NAMES`) as a :class:`Texture`."""
    if name not in PHOTO_NAMES:
        raise ValueError(f"unknown texture {name!r}; choose one of {', '.join(PHOTO_NAMES)}")
    import skimage.data

    image = np.asarray(getattr(skimage.data, name)())
    if image.ndim == 2:
        image = np.repeat(image[:, :, None], 3, axis=2)
    image = image[:, :, :3]
    if image.dtype != np.uint8:  # e.g. boolean or float images
        image = (255 * (image.astype(np.float64) / max(float(image.max()), 1e-9))).astype(np.uint8)
    rgb = image.astype(np.float32) / 255.0
    rgb = rgb * np.asarray(_TINTS.get(name, (1.0, 1.0, 1.0)), np.float32)
    scale = _MAX_SIDE / max(rgb.shape[:2])
    if scale < 1.0:
        rgb = np.asarray(
            cv2.resize(rgb, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA), np.float32
        )
    levels = [np.ascontiguousarray(rgb)]
    while min(levels[-1].shape[:2]) >= 16:
        levels.append(cv2.pyrDown(levels[-1]))
    return Texture(name, tuple(levels))
