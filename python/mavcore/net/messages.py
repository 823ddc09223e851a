"""The distributed map's messages (:mod:`mavcore.net.wire` payloads) and key
expressions. Keyframe images and depths travel zlib-compressed (lossless: the server
rebuilds the identical pyramid and corners); every decoded field is checked against
the limits here before it reaches the C++ core."""

from __future__ import annotations

import time
import zlib
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mavcore.net.wire import Message, MessageType, WireError, decode, encode, require

PREFIX = "mavcore/slam"
MAP_KEY = f"{PREFIX}/map"  # MAP_UPDATE, AdvancedPublisher with a cache of 1
SNAPSHOT_KEY = f"{PREFIX}/snapshot"  # queryable: the whole map (SNAPSHOT)
INIT_KEY = f"{PREFIX}/init"  # queryable: start the map from a vehicle's frame
SERVER_ALIVE_KEY = f"{PREFIX}/server/alive"
VEHICLE_ALIVE = f"{PREFIX}/vehicle/*/alive"
MAX_IMAGE_PIXELS = 4096 * 4096


def keyframe_key(vehicle: str) -> str:
    return f"{PREFIX}/vehicle/{vehicle}/keyframe"


def pose_key(vehicle: str) -> str:
    return f"{PREFIX}/vehicle/{vehicle}/pose"


def alive_key(vehicle: str) -> str:
    return f"{PREFIX}/vehicle/{vehicle}/alive"


def vehicle_of(key: str) -> str:
    """The vehicle name in a per-vehicle key."""
    parts = key.split("/")
    if len(parts) < 4 or parts[2] != "vehicle":
        raise WireError(f"key {key!r} names no vehicle")
    return parts[3]


def valid_vehicle_name(name: str) -> bool:
    return bool(name) and len(name) <= 64 and all(c.isalnum() or c in "-_." for c in name)


_IMAGE_DTYPES = {"uint8": np.uint8, "float32": np.float32}


def _pack_images(arrays: dict[str, Any], names: list[str]) -> dict[str, Any]:
    """Replaces each image array by its zlib stream; the shapes and dtypes go to meta."""
    out = dict(arrays)
    shapes = {}
    for name in names:
        a = np.ascontiguousarray(out.pop(name))
        shapes[name] = [list(a.shape), str(a.dtype)]
        out[name + ".z"] = np.frombuffer(zlib.compress(a.tobytes(), 1), np.uint8)
    out["__images__"] = shapes
    return out


def _unpack_images(message: Message) -> dict[str, Any]:
    shapes = message.meta.get("images", {})
    if not isinstance(shapes, dict):
        raise WireError("images is not a mapping")
    arrays: dict[str, Any] = {k: v for k, v in message.arrays.items() if not k.endswith(".z")}
    for name, spec in shapes.items():
        try:
            (rows, cols), dtype_name = spec
            dtype = np.dtype(_IMAGE_DTYPES[dtype_name])
            rows, cols = int(rows), int(cols)
        except (TypeError, ValueError, KeyError):
            raise WireError(f"image {name!r}: bad shape or dtype {spec!r}") from None
        if not (0 <= rows and 0 <= cols and rows * cols <= MAX_IMAGE_PIXELS):
            raise WireError(f"image {name!r}: {rows}x{cols} out of range")
        blob = message.arrays.get(name + ".z")
        if blob is None or blob.dtype != np.uint8 or blob.ndim != 1:
            raise WireError(f"image {name!r}: missing compressed data")
        size = rows * cols * dtype.itemsize
        inflater = zlib.decompressobj()
        try:
            raw = inflater.decompress(blob.tobytes(), size + 1)  # bounded: no zip bomb
        except zlib.error as exc:
            raise WireError(f"image {name!r}: {exc}") from None
        if len(raw) != size or not inflater.eof:
            raise WireError(f"image {name!r}: {len(raw)} bytes inflated, {size} expected")
        arrays[name] = np.frombuffer(raw, dtype).reshape(rows, cols)
    return arrays


def _message(kind: MessageType, meta: dict[str, Any], fields: dict[str, Any]) -> bytes:
    """Scalars of ``fields`` go to meta, arrays to the buffers."""
    meta = dict(meta)
    arrays = {}
    for k, v in fields.items():
        if k == "__images__":
            meta["images"] = v
        elif isinstance(v, np.ndarray):
            arrays[k] = v
        else:
            meta.setdefault("fields", {})[k] = v.item() if hasattr(v, "item") else v
    return encode(Message(kind, meta, arrays))


def _fields(message: Message) -> dict[str, Any]:
    fields = message.meta.get("fields", {})
    if not isinstance(fields, dict):
        raise WireError("fields is not a mapping")
    out = _unpack_images(message)
    for k, v in fields.items():
        if not isinstance(v, (int, float, bool)):
            raise WireError(f"field {k!r} is not a number")
        out[k] = v
    return out


def encode_keyframe(vehicle: str, seq: int, candidate: dict[str, Any]) -> bytes:
    """A KEYFRAME message (``seq`` counts the vehicle's keyframes from 1; 0 for the map
    start) with the send time for the delivery latency."""
    packed = _pack_images(candidate, ["image", "depth"])
    meta = {"vehicle": vehicle, "seq": seq, "sent": time.time()}
    return _message(MessageType.KEYFRAME, meta, packed)


def decode_keyframe(payload: bytes) -> tuple[dict[str, Any], dict[str, Any]]:
    """(meta, candidate fields) of a KEYFRAME message; :class:`WireError` when invalid."""
    m = decode(payload)
    require(m, MessageType.KEYFRAME, "vehicle", "seq")
    if not isinstance(m.meta["vehicle"], str) or not valid_vehicle_name(m.meta["vehicle"]):
        raise WireError(f"bad vehicle name {m.meta['vehicle']!r}")
    if not isinstance(m.meta["seq"], int) or m.meta["seq"] < 0:
        raise WireError(f"bad keyframe sequence number {m.meta['seq']!r}")
    return m.meta, _fields(m)


def encode_map(kind: MessageType, meta: dict[str, Any], state: dict[str, Any]) -> bytes:
    """A MAP_UPDATE or SNAPSHOT message of an exported map state (images compressed)."""
    images = [k for k in state if k.startswith(("image_", "depth_"))]
    return _message(kind, meta, _pack_images(state, images))


def decode_map(payload: bytes) -> tuple[dict[str, Any], dict[str, Any]]:
    """(meta, map state fields) of a MAP_UPDATE or SNAPSHOT message."""
    m = decode(payload)
    if m.type not in (MessageType.MAP_UPDATE, MessageType.SNAPSHOT):
        raise WireError(f"expected a map message, got {m.type.name}")
    require(m, m.type, "seq", "acks")
    if not isinstance(m.meta["acks"], dict) or not all(
        isinstance(v, int) for v in m.meta["acks"].values()
    ):
        raise WireError("acks is not a mapping of sequence numbers")
    return m.meta, _fields(m)


def array_bytes(fields: dict[str, NDArray[Any]]) -> int:
    return sum(a.nbytes for a in fields.values() if isinstance(a, np.ndarray))
