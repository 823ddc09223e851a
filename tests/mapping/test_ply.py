"""Binary PLY export and read-back."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.errors import DataFormatError
from mavcore.mapping import read_ply, write_ply


def test_coloured_cloud_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    points = rng.normal(size=(1234, 3)).astype(np.float32)
    colors = rng.integers(0, 256, (1234, 3), dtype=np.uint8)
    path = write_ply(tmp_path / "c.ply", points, colors)
    data = path.read_bytes()
    assert data.startswith(b"ply\nformat binary_little_endian 1.0\n")
    assert b"element vertex 1234\n" in data
    v = read_ply(path)
    assert len(v) == 1234
    np.testing.assert_array_equal(np.column_stack([v["x"], v["y"], v["z"]]), points)
    np.testing.assert_array_equal(np.column_stack([v["red"], v["green"], v["blue"]]), colors)
    assert path.stat().st_size == data.index(b"end_header\n") + 11 + 1234 * 15


def test_sparse_points_from_n3_and_n6_arrays(tmp_path):
    xyz = np.arange(30, dtype=float).reshape(10, 3)
    v = read_ply(write_ply(tmp_path / "a.ply", xyz))
    assert v.dtype.names == ("x", "y", "z") and len(v) == 10
    with_colour = np.column_stack([xyz, np.full((10, 3), 0.5)])  # colours as 0..1 floats
    v = read_ply(write_ply(tmp_path / "b.ply", with_colour))
    assert np.all(v["green"] == 128)


def test_bad_points_and_files(tmp_path):
    with pytest.raises(ValueError, match=r"\(N, 3\) or \(N, 6\)"):
        write_ply(tmp_path / "x.ply", np.zeros((4, 4)))
    with pytest.raises(ValueError, match="not finite"):
        write_ply(tmp_path / "x.ply", np.array([[0.0, np.nan, 1.0]]))
    bad = tmp_path / "bad.ply"
    bad.write_bytes(
        b"ply\nformat binary_little_endian 1.0\nelement vertex 5\nproperty float x\nend_header\n"
        + b"\0" * 8
    )
    with pytest.raises(DataFormatError, match="5 vertices"):
        read_ply(bad)
    ascii_ply = tmp_path / "ascii.ply"
    ascii_ply.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 0\nend_header\n")
    with pytest.raises(DataFormatError, match=r"ascii.ply:2"):
        read_ply(ascii_ply)
