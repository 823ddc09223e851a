"""Errors surface instead of killing the process or hiding: a failing mapper thread
raises at the caller; depth that cannot start the map says why on the first frame."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from mavcore.io.sequence import open_sequence
from mavcore.slam import ImplausibleDepthError, MapperError, Slam, SlamConfig, SlamWarning


@pytest.fixture(scope="module")
def frames(xyz_clean: Path):
    seq = open_sequence(xyz_clean)
    return seq.camera, [seq.load(i) for i in range(len(seq))]


def test_mapper_thread_failure_is_a_python_exception_naming_the_cause(frames, tmp_path) -> None:
    camera, fr = frames
    config = SlamConfig(mode="rgbd")
    config.mapper.debug_fail_at_keyframe = 0  # the mapper fails on its first queued keyframe
    config.mapper.keyframe_distance_ratio = 0.01  # keyframes within the first second
    slam = Slam(camera, config)
    for i, (t, rgb, depth) in enumerate(fr):
        est = slam.track(rgb, depth, t)
        if i > 0 and est.keyframe_added:
            break
    else:
        pytest.fail("no keyframe queued")
    with pytest.raises(MapperError, match="mapper failed.*debug_fail_at_keyframe=0"):
        slam.wait_for_mapper()
    # Failed for good, and says so on every call; the map is still readable.
    t, rgb, depth = fr[i + 1]
    with pytest.raises(MapperError):
        slam.track(rgb, depth, t)
    with pytest.raises(MapperError):
        slam.save(tmp_path / "map.mavmap")
    assert not (tmp_path / "map.mavmap").exists()
    assert len(slam.keyframes()) >= 1
    assert issubclass(MapperError, RuntimeError)


def test_depth_in_millimetres_is_an_error_on_the_first_frame(frames) -> None:
    camera, fr = frames
    t, rgb, depth = fr[0]
    slam = Slam(camera, SlamConfig(mode="rgbd"))
    with pytest.raises(ImplausibleDepthError, match="millimetres"):
        slam.track(rgb, depth * 1000.0, t)


def test_depth_scaled_far_too_small_is_an_error_on_the_first_frame(frames) -> None:
    camera, fr = frames
    t, rgb, depth = fr[0]
    with pytest.raises(ImplausibleDepthError, match="median depth"):
        Slam(camera, SlamConfig(mode="rgbd")).track(rgb, depth / 5000.0, t)


def test_depth_with_scattered_holes_warns_once_with_the_cause(frames) -> None:
    camera, fr = frames
    rng = np.random.default_rng(0)
    slam = Slam(camera, SlamConfig(mode="rgbd"))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for t, rgb, depth in fr[:3]:
            holed = np.where(rng.random(depth.shape) < 0.95, 0.0, depth).astype(np.float32)
            assert slam.track(rgb, holed, t).state == "not_initialized"
    reports = [w for w in caught if issubclass(w.category, SlamWarning)]
    assert len(reports) == 1, [str(w.message) for w in caught]
    assert "mostly holes" in str(reports[0].message)
    assert "5% of the pixels have depth" in str(reports[0].message)
    # Good depth afterwards starts the map as usual.
    t, rgb, depth = fr[3]
    assert slam.track(rgb, depth, t).state == "ok"


def test_good_depth_raises_and_warns_nothing(frames) -> None:
    camera, fr = frames
    slam = Slam(camera, SlamConfig(mode="rgbd"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for t, rgb, depth in fr[:5]:
            assert slam.track(rgb, depth, t).state == "ok"
