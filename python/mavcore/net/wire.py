"""The wire format of the distributed map (mavcore.net): versioned, self-describing
messages of a small JSON header and named numpy buffers.

Layout (little-endian)::

    magic "MAVN" | format version u16 | message type u16 | meta length u32 | arrays u32
    meta: UTF-8 JSON object (scalars, strings, small lists)
    per array: name length u16 | name UTF-8 | dtype code u8 | ndim u8 | shape u32 * ndim
               | data (prod(shape) * itemsize bytes, C order)

:func:`decode` refuses anything else (wrong magic or version, unknown type or dtype,
sizes that disagree, trailing bytes, a message over the size limit) with a
:class:`WireError` naming the reason; receivers log it and keep running.
"""

from __future__ import annotations

import enum
import json
import struct
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

MAGIC = b"MAVN"
VERSION = 1
#: Messages larger than this are refused before anything is parsed (a 640x480 keyframe
#: with float depth is ~1.5 MB; a full map snapshot of a few hundred keyframes fits).
MAX_MESSAGE_BYTES = 512 * 1024 * 1024
MAX_META_BYTES = 1024 * 1024
MAX_ARRAYS = 100_000
MAX_NDIM = 4

_HEADER = struct.Struct("<4sHHII")
_DTYPES: dict[int, np.dtype] = {
    1: np.dtype("<u1"),
    2: np.dtype("<i4"),
    3: np.dtype("<i8"),
    4: np.dtype("<f4"),
    5: np.dtype("<f8"),
}
_CODES = {dt: code for code, dt in _DTYPES.items()}


class MessageType(enum.IntEnum):
    KEYFRAME = 1  # vehicle -> server: a keyframe candidate
    MAP_UPDATE = 2  # server -> vehicles: the map, images of new keyframes, acks
    SNAPSHOT = 3  # server -> a vehicle: the whole map with every image (query reply)
    INIT = 4  # vehicle -> server: the first frame, to start the map (query)
    POSE = 5  # vehicle -> anyone: a tracked pose
    PLANNER_MAPS = 6  # server -> a planner: occupancy, cube map, clouds (query reply)
    PLANNER_NOTICE = 7  # server -> planners: the planner maps changed (version, size)


class WireError(ValueError):
    """A message that is not a valid mavcore.net message (the reason says why)."""


@dataclass
class Message:
    type: MessageType
    meta: dict[str, Any] = field(default_factory=dict)
    arrays: dict[str, NDArray[Any]] = field(default_factory=dict)


def encode(message: Message) -> bytes:
    """The bytes of ``message`` (arrays are converted to little-endian C order)."""
    meta = json.dumps(message.meta, separators=(",", ":")).encode()
    parts = [_HEADER.pack(MAGIC, VERSION, int(message.type), len(meta), len(message.arrays)), meta]
    for name, value in message.arrays.items():
        a = np.asarray(value)
        dt = a.dtype.newbyteorder("<") if a.dtype.byteorder not in "<=|" else a.dtype
        dt = np.dtype(dt.str.replace("=", "<"))
        if dt not in _CODES:
            raise ValueError(f"array {name!r}: dtype {a.dtype} is not sendable")
        if a.ndim > MAX_NDIM:
            raise ValueError(f"array {name!r}: {a.ndim} dimensions (at most {MAX_NDIM})")
        raw = name.encode()
        parts.append(struct.pack(f"<H{len(raw)}sBB", len(raw), raw, _CODES[dt], a.ndim))
        parts.append(struct.pack(f"<{a.ndim}I", *a.shape))
        parts.append(np.ascontiguousarray(a, dtype=dt).tobytes())
    return b"".join(parts)


def decode(data: bytes | bytearray | memoryview, max_bytes: int = MAX_MESSAGE_BYTES) -> Message:
    """Parse one message; :class:`WireError` for anything malformed. The arrays are
    read-only views into ``data``."""
    buf = memoryview(data).cast("B")
    if len(buf) > max_bytes:
        raise WireError(f"message of {len(buf)} bytes exceeds the limit of {max_bytes}")
    if len(buf) < _HEADER.size:
        raise WireError(f"message of {len(buf)} bytes is shorter than the header")
    magic, version, mtype, meta_len, n_arrays = _HEADER.unpack_from(buf, 0)
    if magic != MAGIC:
        raise WireError(f"bad magic {bytes(magic)!r}")
    if version != VERSION:
        raise WireError(f"format version {version} is not supported (this build reads {VERSION})")
    try:
        kind = MessageType(mtype)
    except ValueError:
        raise WireError(f"unknown message type {mtype}") from None
    if meta_len > MAX_META_BYTES:
        raise WireError(f"meta of {meta_len} bytes exceeds {MAX_META_BYTES}")
    if n_arrays > MAX_ARRAYS:
        raise WireError(f"{n_arrays} arrays exceed {MAX_ARRAYS}")
    pos = _HEADER.size
    if pos + meta_len > len(buf):
        raise WireError("truncated meta")
    try:
        meta = json.loads(bytes(buf[pos : pos + meta_len]).decode())
    except (UnicodeDecodeError, ValueError) as exc:
        raise WireError(f"meta is not JSON: {exc}") from None
    if not isinstance(meta, dict):
        raise WireError("meta is not a JSON object")
    pos += meta_len
    arrays: dict[str, NDArray[Any]] = {}
    for _ in range(n_arrays):
        if pos + 2 > len(buf):
            raise WireError("truncated array header")
        (name_len,) = struct.unpack_from("<H", buf, pos)
        pos += 2
        if pos + name_len + 2 > len(buf):
            raise WireError("truncated array header")
        try:
            name = bytes(buf[pos : pos + name_len]).decode()
        except UnicodeDecodeError:
            raise WireError("array name is not UTF-8") from None
        pos += name_len
        code, ndim = struct.unpack_from("<BB", buf, pos)
        pos += 2
        if code not in _DTYPES:
            raise WireError(f"array {name!r}: unknown dtype code {code}")
        if ndim > MAX_NDIM:
            raise WireError(f"array {name!r}: {ndim} dimensions")
        if pos + 4 * ndim > len(buf):
            raise WireError(f"array {name!r}: truncated shape")
        shape = struct.unpack_from(f"<{ndim}I", buf, pos)
        pos += 4 * ndim
        dt = _DTYPES[code]
        count = 1
        for s in shape:
            count *= s
        nbytes = count * dt.itemsize
        if nbytes > len(buf) - pos:
            raise WireError(f"array {name!r}: {nbytes} bytes of data, {len(buf) - pos} left")
        if name in arrays:
            raise WireError(f"array {name!r} twice")
        arrays[name] = np.frombuffer(buf, dt, count, pos).reshape(shape)
        pos += nbytes
    if pos != len(buf):
        raise WireError(f"{len(buf) - pos} trailing bytes")
    return Message(kind, meta, arrays)


def require(message: Message, kind: MessageType, *keys: str) -> None:
    """:class:`WireError` unless ``message`` is of ``kind`` with meta ``keys``."""
    if message.type != kind:
        raise WireError(f"expected a {kind.name} message, got {message.type.name}")
    missing = [k for k in keys if k not in message.meta]
    if missing:
        raise WireError(f"{kind.name} message without {', '.join(missing)}")
