"""EuRoC/ASL reading on the real V1_01_easy excerpt, and its malformed-input errors."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from mavcore.errors import DataFormatError
from mavcore.io.euroc import EurocSequence, StereoRectifier, read_asl_groundtruth


def test_real_euroc_streams(euroc_v101: Path) -> None:
    seq = EurocSequence(euroc_v101)
    assert len(seq.cam0) == 95 and seq.cam1 is not None and len(seq.cam1) == 95
    assert seq.cam0.camera.width == 752 and seq.cam0.camera.fx == pytest.approx(458.654)
    assert len(seq.cam0.camera.distortion) == 4
    assert np.allclose(np.diff(seq.cam0.timestamps), 0.05, atol=1e-3)  # 20 Hz, in seconds
    assert seq.imu is not None and len(seq.imu) == 29120
    assert np.allclose(np.median(np.diff(seq.imu.timestamps)), 0.005, atol=1e-5)
    # Specific force at rest: |a| ~ g.
    assert np.linalg.norm(seq.imu.acc[:100].mean(axis=0)) == pytest.approx(9.81, abs=0.2)
    assert seq.groundtruth is not None and seq.groundtruth_velocity is not None
    assert seq.groundtruth.timestamps[0] == pytest.approx(seq.cam0.timestamps[0], abs=1e-3)
    # The vehicle is at rest during the 95 frames.
    assert np.linalg.norm(seq.groundtruth_velocity[:90], axis=1).max() < 0.02
    assert len(seq.stereo_pairs()) == 95
    assert seq.cam0.load(0).shape == (480, 752)


def test_real_euroc_stereo_depth(euroc_v101: Path) -> None:
    seq = EurocSequence(euroc_v101)
    rect = StereoRectifier.from_streams(seq.cam0, seq.cam1)
    assert rect.baseline == pytest.approx(0.110, abs=0.002)  # VI-Sensor baseline
    left, right = rect.rectify(seq.cam0.load(0), seq.cam1.load(0))
    depth = rect.depth(left, right)
    valid = depth[depth > 0]
    assert valid.size > 0.5 * depth.size
    assert 1.0 < np.median(valid) < 5.0  # the Vicon room seen from the start position


def _copy_cam0(euroc_v101: Path, tmp_path: Path) -> Path:
    mav0 = tmp_path / "seq" / "mav0"
    shutil.copytree(euroc_v101 / "mav0" / "cam0", mav0 / "cam0")
    for p in mav0.rglob("*"):
        p.chmod(0o644 if p.is_file() else 0o755)
    return mav0


def test_euroc_seconds_instead_of_nanoseconds(euroc_v101: Path, tmp_path: Path) -> None:
    mav0 = _copy_cam0(euroc_v101, tmp_path)
    csv = mav0 / "cam0" / "data.csv"
    lines = csv.read_text().splitlines()
    first = lines[1].split(",")
    lines[1] = f"{int(first[0]) // 1_000_000_000},{first[1]}"
    csv.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataFormatError, match="ns/s confusion") as info:
        EurocSequence(tmp_path / "seq")
    assert info.value.line == 2


def test_euroc_nanoseconds_of_a_clock_started_at_zero(euroc_v101: Path, tmp_path: Path) -> None:
    # ASL files recorded against a boot or start-at-zero clock: small, but nanoseconds.
    mav0 = _copy_cam0(euroc_v101, tmp_path)
    csv = mav0 / "cam0" / "data.csv"
    lines = csv.read_text().splitlines()
    t0 = int(lines[1].split(",")[0])
    rows = [f"{int(r.split(',')[0]) - t0},{r.split(',')[1]}" for r in lines[1:]]
    csv.write_text("\n".join([lines[0], *rows]) + "\n")
    seq = EurocSequence(tmp_path / "seq")
    assert seq.cam0.timestamps[0] == 0.0
    assert np.allclose(np.diff(seq.cam0.timestamps), 0.05, atol=1e-3)
    # The whole file in seconds is still an ns/s confusion.
    seconds = [
        f"{int(r.split(',')[0]) // 1_000_000_000 + k},{r.split(',')[1]}"
        for k, r in enumerate(lines[1:])
    ]
    csv.write_text("\n".join([lines[0], *seconds]) + "\n")
    with pytest.raises(DataFormatError, match="ns/s confusion") as info:
        EurocSequence(tmp_path / "seq")
    assert info.value.line == 2


def test_euroc_missing_image(euroc_v101: Path, tmp_path: Path) -> None:
    mav0 = _copy_cam0(euroc_v101, tmp_path)
    victim = sorted((mav0 / "cam0" / "data").iterdir())[10]
    victim.unlink()
    with pytest.raises(DataFormatError, match="does not exist") as info:
        EurocSequence(tmp_path / "seq")
    assert info.value.line == 12


def test_not_an_asl_folder(tmp_path: Path) -> None:
    with pytest.raises(DataFormatError, match="no mav0/cam0"):
        EurocSequence(tmp_path)


def test_asl_groundtruth_quaternions_are_checked(tmp_path: Path) -> None:
    csv = tmp_path / "data.csv"
    header = "#timestamp,p_x,p_y,p_z,q_w,q_x,q_y,q_z,v_x,v_y,v_z\n"
    good = "1403636579763555584,1,2,3,0.7071068,0,0.7071068,0,0,0,0\n"
    csv.write_text(header + good + "1403636579813555584,1,2,3,2,0,0,0,0,0,0\n")
    with pytest.raises(DataFormatError, match="quaternion norm 2.0000 is not 1") as info:
        read_asl_groundtruth(csv)
    assert info.value.line == 3
    csv.write_text(header + good + "1403636579813555584,1,2,3,0,0,0,0,0,0,0\n")  # a zero quaternion
    with pytest.raises(DataFormatError, match="quaternion norm 0.0000") as info:
        read_asl_groundtruth(csv)
    assert info.value.line == 3
    csv.write_text(header + good + "1403636579813555584,1,nan,3,1,0,0,0,0,0,0\n")
    with pytest.raises(DataFormatError, match="non-finite") as info:
        read_asl_groundtruth(csv)
    assert info.value.line == 3
    csv.write_text(header + good)
    trajectory, velocity = read_asl_groundtruth(csv)
    # q_wxyz (0.707, 0, 0.707, 0): 90 deg about y, x goes to -z.
    assert np.allclose(trajectory.poses[0][:3, 0], [0, 0, -1], atol=1e-6)
    assert np.allclose(trajectory.poses[0][:3, 3], [1, 2, 3]) and velocity.shape == (1, 3)
