"""Binary PLY point clouds (little endian; Open3D, MeshLab and CloudCompare read them).

Written with a numpy structured array: a short ASCII header, then one record per point."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore.atomic import atomic_write
from mavcore.errors import DataFormatError

_PLY_TYPES = {
    "char": "i1",
    "int8": "i1",
    "uchar": "u1",
    "uint8": "u1",
    "short": "i2",
    "int16": "i2",
    "ushort": "u2",
    "uint16": "u2",
    "int": "i4",
    "int32": "i4",
    "uint": "u4",
    "uint32": "u4",
    "float": "f4",
    "float32": "f4",
    "double": "f8",
    "float64": "f8",
}


def split_points(
    points: ArrayLike, colors: ArrayLike | None = None
) -> tuple[NDArray[np.float32], NDArray[np.uint8] | None]:
    """(N, 3) float32 positions and (N, 3) uint8 colours (or None) from an (N, 3) array
    plus optional colours, or an (N, 6) array x y z r g b (colours 0-255, or 0-1 floats)."""
    p = np.asarray(points)
    if p.ndim != 2 or p.shape[1] not in (3, 6):
        raise ValueError(f"points must be an (N, 3) or (N, 6) array, got shape {p.shape}")
    if p.shape[1] == 6:
        if colors is not None:
            raise ValueError("colours given twice: (N, 6) points and a colours array")
        colors = p[:, 3:]
        p = p[:, :3]
    xyz = np.ascontiguousarray(p, dtype=np.float32)
    if not np.all(np.isfinite(xyz)):
        raise ValueError(f"{int(np.sum(~np.isfinite(xyz).all(axis=1)))} points are not finite")
    if colors is None:
        return xyz, None
    c = np.asarray(colors)
    if c.shape != xyz.shape:
        raise ValueError(f"colours must have shape {xyz.shape}, got {c.shape}")
    if c.dtype != np.uint8:
        c = np.asarray(c, dtype=float)
        if c.size and c.max() <= 1.0:
            c = c * 255.0
        c = np.clip(np.rint(c), 0, 255).astype(np.uint8)
    return xyz, c


def write_ply(path: str | Path, points: ArrayLike, colors: ArrayLike | None = None) -> Path:
    """Write a binary little-endian PLY of float x, y, z and (when colours are given)
    uchar red, green, blue. ``points`` is (N, 3), or (N, 6) with the colours."""
    xyz, rgb = split_points(points, colors)
    fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
    if rgb is not None:
        fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
    records = np.empty(len(xyz), dtype=fields)
    records["x"], records["y"], records["z"] = xyz.T
    if rgb is not None:
        records["red"], records["green"], records["blue"] = rgb.T
    props = "".join(
        f"property {'float' if kind == '<f4' else 'uchar'} {name}\n" for name, kind in fields
    )
    header = (
        "ply\nformat binary_little_endian 1.0\ncomment written by mavcore\n"
        f"element vertex {len(xyz)}\n{props}end_header\n"
    )
    path = Path(path)
    with atomic_write(path, "wb") as f:  # old file or complete new one, never torn
        f.write(header.encode("ascii"))
        f.write(records.tobytes())
    return path


def read_ply(path: str | Path) -> NDArray:
    """The vertex records of a binary little-endian PLY whose only element is ``vertex``
    (as :func:`write_ply` writes), as a numpy structured array."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise DataFormatError(path, f"cannot read: {exc.strerror}") from exc
    end = data.find(b"end_header\n")
    if not data.startswith(b"ply") or end < 0:
        raise DataFormatError(path, "not a PLY file (no 'ply' magic or 'end_header')", 1)
    fields: list[tuple[str, str]] = []
    count = None
    for number, line in enumerate(data[:end].decode("ascii", "replace").splitlines(), start=1):
        words = line.split()
        if not words or words[0] in ("ply", "comment", "obj_info"):
            continue
        needed = {"format": 3, "element": 3, "property": 3}.get(words[0], 1)
        if len(words) < needed:
            raise DataFormatError(path, f"incomplete header line {line!r}", number)
        if words[0] == "format" and words[1:2] != ["binary_little_endian"]:
            raise DataFormatError(
                path, f"only binary_little_endian PLY is read, got {words[1]}", number
            )
        if words[0] == "element":
            if words[1] != "vertex" or count is not None:
                raise DataFormatError(
                    path, f"only a single 'vertex' element is read, got {words[1]}", number
                )
            try:
                count = int(words[2])
            except ValueError:
                count = -1
            if count < 0:
                raise DataFormatError(path, f"bad vertex count {words[2]!r}", number)
        if words[0] == "property":
            if words[1] == "list" or words[1] not in _PLY_TYPES:
                raise DataFormatError(path, f"unsupported property type {words[1]}", number)
            fields.append((words[2], "<" + _PLY_TYPES[words[1]]))
    if count is None:
        raise DataFormatError(path, "no 'element vertex' in the header")
    try:
        dtype = np.dtype(fields)
    except (ValueError, TypeError) as exc:  # e.g. a property named twice
        raise DataFormatError(path, f"bad vertex properties: {exc}") from None
    body = data[end + len(b"end_header\n") :]
    if len(body) != count * dtype.itemsize:
        raise DataFormatError(
            path,
            f"header announces {count} vertices ({count * dtype.itemsize} bytes), "
            f"body has {len(body)} bytes",
        )
    return np.frombuffer(body, dtype=dtype, count=count)
