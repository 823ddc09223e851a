"""TUM folders and trajectories: round trips, association, and every malformed-input error."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from mavcore.camera import PinholeCamera
from mavcore.errors import DataFormatError
from mavcore.geometry import euler_zyx_to_rotation, make_pose
from mavcore.io.association import associate
from mavcore.io.trajectory import Trajectory, read_tum_trajectory, write_tum_trajectory
from mavcore.io.tum import TumSequence, read_file_list


def _trajectory(n: int = 50) -> Trajectory:
    t = 1000.0 + np.arange(n) * 0.033
    poses = np.stack(
        [
            make_pose(
                euler_zyx_to_rotation(0.1 * k, -0.05 * k, 0.02 * k), [0.1 * k, np.sin(k), 2.0]
            )
            for k in range(n)
        ]
    )
    return Trajectory(t, poses)


def _write_sequence(folder: Path, n: int = 5, depth_offset: float = 0.004) -> None:
    (folder / "rgb").mkdir(parents=True)
    (folder / "depth").mkdir()
    rgb_lines, depth_lines = (
        ["# color images", "# timestamp filename"],
        ["# depth maps", "# timestamp filename"],
    )
    for k in range(n):
        t = 100.0 + k / 30.0
        td = t + depth_offset
        cv2.imwrite(str(folder / "rgb" / f"{t:.6f}.png"), np.full((48, 64, 3), 10 * k, np.uint8))
        cv2.imwrite(str(folder / "depth" / f"{td:.6f}.png"), np.full((48, 64), 5000 + k, np.uint16))
        rgb_lines.append(f"{t:.6f} rgb/{t:.6f}.png")
        depth_lines.append(f"{td:.6f} depth/{td:.6f}.png")
    (folder / "rgb.txt").write_text("\n".join(rgb_lines) + "\n")
    (folder / "depth.txt").write_text("\n".join(depth_lines) + "\n")


def test_trajectory_round_trip(tmp_path: Path) -> None:
    traj = _trajectory()
    write_tum_trajectory(tmp_path / "t.txt", traj, header="test")
    back = read_tum_trajectory(tmp_path / "t.txt")
    np.testing.assert_allclose(back.timestamps, traj.timestamps, atol=1e-6)
    np.testing.assert_allclose(back.poses, traj.poses, atol=1e-8)


def test_trajectory_interpolation_is_exact_at_samples_and_between() -> None:
    traj = _trajectory()
    np.testing.assert_allclose(traj.interpolate(traj.timestamps[3]), traj.poses[3:4], atol=1e-12)
    mid = traj.interpolate(0.5 * (traj.timestamps[3] + traj.timestamps[4]))[0]
    np.testing.assert_allclose(
        mid[:3, 3], 0.5 * (traj.positions[3] + traj.positions[4]), atol=1e-12
    )
    with pytest.raises(ValueError, match="outside"):
        traj.interpolate(traj.timestamps[-1] + 1.0)


def test_association_on_jittered_timestamps() -> None:
    rng = np.random.default_rng(1)
    rgb = np.arange(200) / 30.0
    depth = np.sort(rgb + 0.005 + rng.uniform(-0.004, 0.004, rgb.size))
    pairs = associate(rgb, depth, max_dt=0.02)
    assert pairs == [(i, i) for i in range(200)]
    # An offset that cancels the shift gives the same pairs; one frame of offset pairs
    # each depth image with the next RGB image; a tight max_dt rejects everything.
    assert associate(rgb, depth, 0.02, offset=-0.005) == pairs
    assert associate(rgb, depth, 0.02, offset=1.0 / 30.0) == [(i + 1, i) for i in range(199)]
    assert associate(rgb, depth, 0.0005) == []
    # Each depth image is used once: two RGB stamps close to one depth stamp.
    assert associate(np.array([0.0, 0.004]), np.array([0.003]), 0.02) == [(1, 0)]


def test_association_matches_associate_py_on_a_denser_second_stream() -> None:
    # TUM's associate.py: every pair within max_dt, greedy on the smallest difference.
    def reference(a: np.ndarray, b: np.ndarray, max_dt: float) -> list[tuple[int, int]]:
        pot = sorted(
            (abs(x - y), i, j)
            for i, x in enumerate(a)
            for j, y in enumerate(b)
            if abs(x - y) < max_dt
        )
        used_a: set[int] = set()
        used_b: set[int] = set()
        out = []
        for _, i, j in pot:
            if i not in used_a and j not in used_b:
                used_a.add(i)
                used_b.add(j)
                out.append((i, j))
        return sorted(out)

    rng = np.random.default_rng(3)
    for _ in range(30):
        a = np.sort(rng.uniform(0.0, 2.0, 60))
        b = np.sort(rng.uniform(0.0, 2.0, int(rng.integers(100, 300))))
        assert associate(a, b, 0.02) == reference(a, b, 0.02)


def test_sequence_reads_and_scales_depth(tmp_path: Path) -> None:
    _write_sequence(tmp_path / "seq")
    seq = TumSequence(tmp_path / "seq")
    assert len(seq) == 5 and seq.unpaired_rgb == 0
    assert seq.camera.name == "ros_default"
    assert seq.load_rgb(2).shape == (48, 64, 3)
    np.testing.assert_allclose(seq.load_depth(3), (5000 + 3) / 5000.0, rtol=1e-6)
    PinholeCamera.preset("freiburg3").to_yaml(tmp_path / "seq" / "camera.yaml")
    assert TumSequence(tmp_path / "seq").camera.fx == pytest.approx(535.4)


def test_real_tum_excerpt(tum_fr1_xyz_excerpt: Path) -> None:
    seq = TumSequence(tum_fr1_xyz_excerpt)
    assert seq.camera.name == "freiburg1"
    assert len(seq) == 1 and seq.unpaired_rgb == 2
    assert seq.frames[0].t_depth - seq.frames[0].t_rgb == pytest.approx(0.015524, abs=1e-6)
    depth = seq.load_depth(0)
    valid = depth[depth > 0]
    assert 0.5 < np.median(valid) < 3.0  # a desk scene seen by a Kinect
    assert seq.groundtruth is not None and seq.groundtruth_coverage() == 1.0
    seq.groundtruth.interpolate(seq.frames[0].t_rgb)


@pytest.mark.parametrize(
    ("content", "message", "line"),
    [
        ("1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 1\n", "expected 8 values", 2),
        ("1.0 0 0 0 0 0 0 1\n2.0 0 0 x 0 0 0 1\n", "non-numeric", 2),
        ("2.0 0 0 0 0 0 0 1\n1.0 0 0 0 0 0 0 1\n", "not strictly increasing", 2),
        ("1305031102211214000 0 0 0 0 0 0 1\n", "nanoseconds", 1),
        ("1.0 0 0 0 0 0 0 2\n", "quaternion norm", 1),
        ("# only a comment\n", "no poses", None),
    ],
)
def test_malformed_trajectory_errors_name_file_and_line(
    tmp_path: Path, content: str, message: str, line: int | None
) -> None:
    path = tmp_path / "gt.txt"
    path.write_text(content)
    with pytest.raises(DataFormatError, match=message) as info:
        read_tum_trajectory(path)
    assert info.value.path == path and info.value.line == line
    assert str(info.value).startswith(f"{path}:{line}" if line else f"{path}")


def test_missing_image_and_bad_depth_png(tmp_path: Path) -> None:
    _write_sequence(tmp_path / "seq")
    lines = (tmp_path / "seq" / "rgb.txt").read_text().splitlines()
    lines.append("200.000000 rgb/missing.png")
    (tmp_path / "seq" / "rgb.txt").write_text("\n".join(lines) + "\n")
    with pytest.raises(DataFormatError, match="missing.png does not exist") as info:
        read_file_list(tmp_path / "seq" / "rgb.txt")
    assert info.value.line == len(lines)

    _write_sequence(tmp_path / "seq2")
    seq = TumSequence(tmp_path / "seq2")
    cv2.imwrite(str(seq.frames[0].depth_path), np.zeros((48, 64), np.uint8))
    with pytest.raises(DataFormatError, match="16-bit") as info:
        seq.load_depth(0)
    # Named at the depth.txt line listing it (after the two comment lines).
    assert info.value.path == tmp_path / "seq2" / "depth.txt" and info.value.line == 3
    assert seq.frames[0].depth_path.name in str(info.value)
    seq.frames[1].rgb_path.write_bytes(b"not a png")
    with pytest.raises(DataFormatError, match="not a readable image") as info:
        seq.load_rgb(1)
    assert info.value.path.name == "rgb.txt" and info.value.line == 4


def test_missing_folder_and_lists(tmp_path: Path) -> None:
    with pytest.raises(DataFormatError, match="not found"):
        TumSequence(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DataFormatError, match="rgb.txt: file not found"):
        TumSequence(tmp_path / "empty")
