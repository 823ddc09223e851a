import cv2
import numpy as np
import pytest
from mavcore.features import CornerOptions, detect_corners


def _squares(size: int = 40) -> np.ndarray:
    img = np.full((480, 640), 30, np.uint8)
    for r in range(0, 480, size):
        for c in range(0, 640, size):
            img[r : r + size // 2, c : c + size // 2] = 220
    return cv2.GaussianBlur(img, (0, 0), 1.0)


@pytest.mark.parametrize("detector", ["agast", "fast"])
def test_corners_lie_on_square_corners(detector: str) -> None:
    corners = detect_corners(
        _squares(), CornerOptions(detector=detector, num_levels=1, max_per_cell=0)
    )
    assert corners.shape[1] == 4 and len(corners) > 100
    edge = corners[:, :2] + 0.5
    dist = np.abs(edge - 20 * np.round(edge / 20))
    assert np.all(dist <= 2.0)


def test_pyramid_levels_and_bucketing() -> None:
    rng = np.random.default_rng(3)
    img = cv2.GaussianBlur((rng.random((480, 640)) * 255).astype(np.uint8), (0, 0), 1.5)
    corners = detect_corners(img, CornerOptions(max_per_cell=2))
    levels = set(corners[:, 2].astype(int))
    assert levels == {0, 1, 2, 3}
    lvl0 = corners[corners[:, 2] == 0]
    cells = (lvl0[:, 1] // 32).astype(int) * 100 + (lvl0[:, 0] // 32).astype(int)
    assert np.bincount(cells).max() <= 2


def test_rejects_colour_and_bad_options() -> None:
    with pytest.raises(ValueError, match="2-D uint8"):
        detect_corners(np.zeros((10, 10, 3), np.uint8))
    with pytest.raises(ValueError, match="threshold"):
        detect_corners(np.zeros((64, 64), np.uint8), CornerOptions(threshold=0))
    with pytest.raises(ValueError, match="detector"):
        detect_corners(np.zeros((64, 64), np.uint8), CornerOptions(detector="orb"))  # type: ignore[arg-type]
