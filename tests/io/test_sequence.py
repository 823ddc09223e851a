"""The format-neutral sequence (mavcore.io.sequence) over TUM, EuRoC and 7-Scenes folders."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mavcore.errors import DataFormatError
from mavcore.io.euroc import EurocSequence
from mavcore.io.formats import detect_format, read_dataset
from mavcore.io.sequence import RgbdSequence, open_sequence, prefetch
from mavcore.io.tum import TumSequence
from mavcore.synth import generate_sequence


@pytest.fixture(scope="module")
def tiny_tum(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from mavcore.camera import PinholeCamera

    camera = PinholeCamera(131.25, 131.25, 79.5, 59.5, 160, 120)
    out = tmp_path_factory.mktemp("seq") / "xyz"
    return generate_sequence("xyz", out, seed=0, n_frames=8, noise=False, camera=camera)


def test_tum_sequence_is_the_tum_reader_frame_for_frame(tiny_tum: Path) -> None:
    tum = TumSequence(tiny_tum)
    seq = open_sequence(tiny_tum)
    assert isinstance(seq, RgbdSequence) and seq.kind == "tum" and seq.source is not None
    assert len(seq) == len(tum) == 8
    np.testing.assert_array_equal(seq.timestamps, tum.timestamps)
    np.testing.assert_array_equal(seq.depth_timestamps, [f.t_depth for f in tum.frames])
    assert seq.camera == tum.camera and seq.groundtruth is seq.source.groundtruth
    np.testing.assert_array_equal(seq.groundtruth.poses, tum.groundtruth.poses)
    t, rgb, depth = seq.load(3)
    assert t == tum.frames[3].t_rgb
    np.testing.assert_array_equal(rgb, tum.load_rgb(3))
    np.testing.assert_array_equal(depth, tum.load_depth(3))
    color, depth2 = seq.load_rgbd(3)
    np.testing.assert_array_equal(color, rgb)
    np.testing.assert_array_equal(depth2, depth)
    frames = list(prefetch(seq))
    assert [f[0] for f in frames] == list(seq.timestamps)
    # The reader already opened, and the first frames only.
    head = open_sequence(tum, max_frames=3)
    assert len(head) == 3 and len(head.depth_timestamps) == 3
    assert open_sequence(seq) is seq
    with pytest.raises(IndexError):
        head.load(3)
    with pytest.raises(ValueError, match=">= 1"):
        seq.head(0)


def test_formats_are_told_apart_in_one_place(tiny_tum: Path, tmp_path: Path) -> None:
    assert detect_format(tiny_tum) == "tum"
    assert isinstance(read_dataset(tiny_tum), TumSequence)
    with pytest.raises(DataFormatError, match="not found"):
        detect_format(tmp_path / "nowhere")
    with pytest.raises(DataFormatError, match="neither a TUM folder"):
        open_sequence(tmp_path)
    (tmp_path / "mav0" / "cam0").mkdir(parents=True)
    assert detect_format(tmp_path) == "euroc"
    assert detect_format(tmp_path / "mav0") == "euroc"


def test_deprecated_slam_open_sequence_still_works(tiny_tum: Path) -> None:
    from mavcore.slam.run import SlamInput
    from mavcore.slam.run import open_sequence as old_open_sequence

    with pytest.warns(DeprecationWarning, match="mavcore.io.sequence"):
        seq = old_open_sequence(tiny_tum, max_frames=2)
    assert isinstance(seq, SlamInput) and len(seq) == 2


@pytest.mark.realdata
def test_euroc_sequence_is_the_rectified_left_camera(euroc_v101: Path) -> None:
    seq = open_sequence(euroc_v101)
    euroc = seq.source
    assert seq.kind == "euroc" and isinstance(euroc, EurocSequence)
    assert len(seq) == 95
    np.testing.assert_array_equal(seq.timestamps, seq.depth_timestamps)
    assert seq.camera.distortion == () or not any(seq.camera.distortion)
    color, depth = seq.load_rgbd(0)
    assert color.shape == (480, 752, 3) and depth.shape == (480, 752)
    assert np.all(color[..., 0] == color[..., 2])  # a grey camera on three channels
    # Ground truth of the camera: the body pose times T_body_cam0 T_cam0_rect.
    assert seq.groundtruth is not None and euroc.groundtruth is not None
    assert not np.allclose(seq.groundtruth.poses[0], euroc.groundtruth.poses[0])


@pytest.mark.realdata
def test_seven_scenes_folder_is_a_tum_sequence(seven_scenes_redkitchen: Path) -> None:
    seq = open_sequence(seven_scenes_redkitchen, max_frames=2)
    assert seq.kind == "tum" and len(seq) == 2
    assert seq.camera.fx == pytest.approx(525.7)  # camera.yaml, not a freiburg preset
    _, rgb, depth = seq.load(0)
    assert rgb.shape == (480, 640, 3) and depth.dtype == np.float32 and depth.max() > 0
