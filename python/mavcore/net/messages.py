"""The distributed map's messages (:mod:`mavcore.net.wire` payloads) and key
expressions. Keyframe images and depths travel losslessly compressed (the server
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
PLANNER_MAPS_KEY = f"{PREFIX}/planner/maps"  # queryable: the maps for planners
PLANNER_CHANGED_KEY = f"{PREFIX}/planner/changed"  # PLANNER_NOTICE on each rebuild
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
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _png(a: NDArray[Any]) -> NDArray[np.uint8]:
    import cv2

    ok, blob = cv2.imencode(".png", a, [cv2.IMWRITE_PNG_COMPRESSION, 3])
    if not ok:
        raise ValueError("PNG encoding failed")
    return np.asarray(blob, np.uint8).reshape(-1)


def _depth_units(depth: NDArray[Any], depth_factor: float | None) -> NDArray[np.uint16] | None:
    """``depth`` (m) as 16-bit units of 1/``depth_factor`` m when that is exact: the
    receiver's ``units / factor`` in float32 gives back every value bit for bit (as
    read from a TUM depth PNG); None otherwise (then it travels as float32)."""
    if depth_factor is None or depth.dtype != np.float32:
        return None
    with np.errstate(invalid="ignore"):
        units = np.round(depth.astype(np.float64) * depth_factor)
    if not np.all((units >= 0) & (units <= 65535)):  # False for NaN too
        return None
    u16 = units.astype(np.uint16)
    same = np.array_equal(u16.astype(np.float32) / np.float32(depth_factor), depth)
    return u16 if same else None


def _pack_images(
    arrays: dict[str, Any], names: list[str], depth_factor: float | None = None
) -> dict[str, Any]:
    """Replaces each image array by a lossless stream; shape, dtype, codec and depth
    factor go to meta. Grey images go as PNG (its row filters compress them ~2x better
    than zlib), depths as 16-bit PNG of the sequence's depth units when exact, anything
    else zlib-compressed."""
    out = dict(arrays)
    shapes = {}
    for name in names:
        a = np.ascontiguousarray(out.pop(name))
        spec: list[Any] = [list(a.shape), str(a.dtype), "zlib", None]
        units = _depth_units(a, depth_factor) if a.ndim == 2 else None
        if a.dtype == np.uint8 and a.ndim == 2:
            spec[2], blob = "png", _png(a)
        elif units is not None:
            spec[2:], blob = ["png", float(depth_factor)], _png(units)  # type: ignore[arg-type]
        else:
            blob = np.frombuffer(zlib.compress(a.tobytes(), 1), np.uint8)
        shapes[name] = spec
        out[name + ".z"] = blob
    out["__images__"] = shapes
    return out


def _inflate(name: str, blob: bytes, size: int) -> bytes:
    inflater = zlib.decompressobj()
    try:
        raw = inflater.decompress(blob, size + 1)  # bounded: no zip bomb
    except zlib.error as exc:
        raise WireError(f"image {name!r}: {exc}") from None
    if len(raw) != size or not inflater.eof:
        raise WireError(f"image {name!r}: {len(raw)} bytes inflated, {size} expected")
    return raw


def _unpng(name: str, blob: bytes, rows: int, cols: int, dtype: Any) -> NDArray[Any]:
    import cv2

    # The header's size is checked before decoding: no decompression bomb.
    if blob[:8] != _PNG_SIGNATURE or len(blob) < 24:
        raise WireError(f"image {name!r}: not a PNG stream")
    width, height = int.from_bytes(blob[16:20], "big"), int.from_bytes(blob[20:24], "big")
    if (height, width) != (rows, cols):
        raise WireError(f"image {name!r}: PNG of {height}x{width}, {rows}x{cols} expected")
    image = cv2.imdecode(np.frombuffer(blob, np.uint8), cv2.IMREAD_UNCHANGED)
    if image is None or image.shape != (rows, cols) or image.dtype != dtype:
        raise WireError(f"image {name!r}: bad PNG stream")
    return np.asarray(image)


def _unpack_images(message: Message) -> dict[str, Any]:
    shapes = message.meta.get("images", {})
    if not isinstance(shapes, dict):
        raise WireError("images is not a mapping")
    arrays: dict[str, Any] = {k: v for k, v in message.arrays.items() if not k.endswith(".z")}
    for name, spec in shapes.items():
        try:
            (rows, cols), dtype_name, codec, factor = spec
            dtype = np.dtype(_IMAGE_DTYPES[dtype_name])
            rows, cols = int(rows), int(cols)
            if codec not in ("zlib", "png") or not (
                factor is None or (isinstance(factor, float) and 0 < factor < np.inf)
            ):
                raise ValueError(codec)
        except (TypeError, ValueError, KeyError):
            raise WireError(f"image {name!r}: bad shape, dtype or codec {spec!r}") from None
        if not (0 <= rows and 0 <= cols and rows * cols <= MAX_IMAGE_PIXELS):
            raise WireError(f"image {name!r}: {rows}x{cols} out of range")
        blob = message.arrays.get(name + ".z")
        if blob is None or blob.dtype != np.uint8 or blob.ndim != 1:
            raise WireError(f"image {name!r}: missing compressed data")
        if codec == "zlib":
            raw = _inflate(name, blob.tobytes(), rows * cols * dtype.itemsize)
            arrays[name] = np.frombuffer(raw, dtype).reshape(rows, cols)
        elif factor is None:
            if dtype != np.uint8:
                raise WireError(f"image {name!r}: a PNG of {dtype_name} needs a depth factor")
            arrays[name] = _unpng(name, blob.tobytes(), rows, cols, np.uint8)
        else:
            if dtype != np.float32:
                raise WireError(f"image {name!r}: depth units decode to float32 only")
            units = _unpng(name, blob.tobytes(), rows, cols, np.uint16)
            arrays[name] = units.astype(np.float32) / np.float32(factor)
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


def encode_keyframe(
    vehicle: str,
    seq: int,
    candidate: dict[str, Any],
    depth_factor: float | None = None,
    epoch: int = 0,
) -> bytes:
    """A KEYFRAME message (``seq`` counts the vehicle's keyframes from 1, 0 for the map
    start, within its ``epoch``: the vehicle process's random id) with the send time
    for the delivery latency; the depth goes in units of 1/``depth_factor`` m (the
    camera's) when that is exact."""
    packed = _pack_images(candidate, ["image", "depth"], depth_factor)
    meta = {"vehicle": vehicle, "seq": seq, "epoch": epoch, "sent": time.time()}
    return _message(MessageType.KEYFRAME, meta, packed)


def decode_keyframe(payload: bytes) -> tuple[dict[str, Any], dict[str, Any]]:
    """(meta, candidate fields) of a KEYFRAME message; :class:`WireError` when invalid."""
    m = decode(payload)
    require(m, MessageType.KEYFRAME, "vehicle", "seq")
    if not isinstance(m.meta["vehicle"], str) or not valid_vehicle_name(m.meta["vehicle"]):
        raise WireError(f"bad vehicle name {m.meta['vehicle']!r}")
    if not isinstance(m.meta["seq"], int) or m.meta["seq"] < 0:
        raise WireError(f"bad keyframe sequence number {m.meta['seq']!r}")
    m.meta.setdefault("epoch", 0)
    if not _is_int(m.meta["epoch"]) or m.meta["epoch"] < 0:
        raise WireError(f"bad vehicle epoch {m.meta['epoch']!r}")
    return m.meta, _fields(m)


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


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
    m.meta.setdefault("epochs", {})
    for name in ("acks", "epochs"):
        if not isinstance(m.meta[name], dict) or not all(_is_int(v) for v in m.meta[name].values()):
            raise WireError(f"{name} is not a mapping of integers")
    return m.meta, _fields(m)


def array_bytes(fields: dict[str, NDArray[Any]]) -> int:
    return sum(a.nbytes for a in fields.values() if isinstance(a, np.ndarray))
