"""The distributed map's messages (:mod:`mavcore.net.wire` payloads) and key
expressions. A keyframe travels in one of two codecs (:data:`KEYFRAME_CODECS`):

* ``compact`` (the default): the grey image as lossy WebP (:data:`COMPACT_IMAGE_QUALITY`)
  and a *sparse* depth, exact (16-bit PNG of the camera's units) at the pixels the
  server reads and 0 elsewhere: the 3x3 neighbourhood of every corner of the decoded
  image (``Frame::DepthAt`` of new points; the server and every replica detect the
  same corners on the same decoded pixels) and the pixels the (3.12) multi-resolution
  subsampling takes for the planner maps. The server forwards the vehicle's streams
  unchanged to the replicas (no second loss).
* ``lossless``: PNG image and full 16-bit PNG depth (the server rebuilds the
  vehicle's pyramid and corners bit for bit).

Every decoded field is checked against the limits here before it reaches the C++ core."""

from __future__ import annotations

import time
import zlib
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mavcore.net.wire import (
    MAX_MESSAGE_BYTES,
    Message,
    MessageType,
    WireError,
    decode,
    encode,
    require,
)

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
KEYFRAME_CODECS = ("compact", "lossless")
#: WebP quality of compact keyframe images. Measured on the distributed benchmark's
#: sequence (benchmarks/keyframe_size.py): 50 kB a keyframe (PNG: 177 kB), mean grey
#: error 1.25, median 8x8 patch ZMSSD 3.5 per pixel (the tracker accepts < 400), 77 %
#: of the corners found again (quality 75: 25 kB, 2.3, 13.4, 59 %); distributed ATE
#: 0.00500 m against 0.00506 m in process (distributed_bench.py, 600 frames).
COMPACT_IMAGE_QUALITY = 90
#: Packed image parts: name -> ([rows, cols], dtype, codec, depth factor) and the stream.
Packed = dict[str, tuple[list[Any], NDArray[np.uint8]]]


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


def _webp(a: NDArray[np.uint8], quality: int) -> NDArray[np.uint8]:
    import cv2

    ok, blob = cv2.imencode(".webp", a, [cv2.IMWRITE_WEBP_QUALITY, int(quality)])
    if not ok:
        raise ValueError("WebP encoding failed")
    return np.asarray(blob, np.uint8).reshape(-1)


def _pack_images(
    arrays: dict[str, Any],
    names: list[str],
    depth_factor: float | None = None,
    packed: Packed | None = None,
    sparse: tuple[str, ...] = (),
) -> dict[str, Any]:
    """Replaces each image array by a stream; shape, dtype, codec and depth factor go
    to meta. Grey images go as PNG (its row filters compress them ~2x better than
    zlib), depths as 16-bit PNG of the sequence's depth units when exact (the
    ``sparse`` ones, mostly 0, as zlib of the units: PNG's row filters cost ~60 %
    there), anything else zlib-compressed. Images in ``packed`` (encoded already, or
    streams received earlier) are sent as they are."""
    out = dict(arrays)
    shapes = {}
    packed = packed or {}
    for name in names:
        a = np.ascontiguousarray(out.pop(name))
        if name in packed:
            shapes[name], out[name + ".z"] = packed[name]
            continue
        spec: list[Any] = [list(a.shape), str(a.dtype), "zlib", None]
        units = _depth_units(a, depth_factor) if a.ndim == 2 else None
        if a.dtype == np.uint8 and a.ndim == 2:
            spec[2], blob = "png", _png(a)
        elif units is not None and name in sparse:
            spec[3] = float(depth_factor)  # type: ignore[arg-type]
            blob = np.frombuffer(zlib.compress(units.tobytes(), 6), np.uint8)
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


def _unwebp(name: str, blob: bytes, rows: int, cols: int) -> NDArray[np.uint8]:
    """A lossy WebP grey image; its VP8 frame header's size is checked before decoding
    (no decompression bomb); only the simple lossy layout (RIFF, WEBP, 'VP8 ', the
    key frame start code) that the encoder writes is read."""
    import cv2

    if (
        len(blob) < 30
        or blob[:4] != b"RIFF"
        or blob[8:16] != b"WEBPVP8 "
        or blob[23:26] != b"\x9d\x01\x2a"
    ):
        raise WireError(f"image {name!r}: not a lossy WebP stream")
    width = int.from_bytes(blob[26:28], "little") & 0x3FFF
    height = int.from_bytes(blob[28:30], "little") & 0x3FFF
    if (height, width) != (rows, cols):
        raise WireError(f"image {name!r}: WebP of {height}x{width}, {rows}x{cols} expected")
    image = cv2.imdecode(np.frombuffer(blob, np.uint8), cv2.IMREAD_GRAYSCALE)
    if image is None or image.shape != (rows, cols):
        raise WireError(f"image {name!r}: bad WebP stream")
    return np.asarray(image)


def _image_specs(message: Message) -> dict[str, Any]:
    shapes = message.meta.get("images", {})
    if not isinstance(shapes, dict):
        raise WireError("images is not a mapping")
    return shapes


def packed_images(message: Message) -> Packed:
    """The image streams of a decoded message as they came (to forward unchanged)."""
    out: Packed = {}
    for name, spec in _image_specs(message).items():
        blob = message.arrays.get(name + ".z")
        if blob is not None:
            out[name] = (list(spec), np.array(blob, np.uint8))
    return out


def _unpack_images(message: Message) -> dict[str, Any]:
    shapes = _image_specs(message)
    arrays: dict[str, Any] = {
        k: v for k, v in message.arrays.items() if not k.endswith((".z", ".zip"))
    }
    for name, spec in shapes.items():
        try:
            (rows, cols), dtype_name, codec, factor = spec
            dtype = np.dtype(_IMAGE_DTYPES[dtype_name])
            rows, cols = int(rows), int(cols)
            if codec not in ("zlib", "png", "webp") or not (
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
        if codec == "zlib" and factor is not None:  # depth units
            if dtype != np.float32:
                raise WireError(f"image {name!r}: depth units decode to float32 only")
            raw = _inflate(name, blob.tobytes(), rows * cols * 2)
            units = np.frombuffer(raw, "<u2").reshape(rows, cols)
            arrays[name] = units.astype(np.float32) / np.float32(factor)
        elif codec == "zlib":
            raw = _inflate(name, blob.tobytes(), rows * cols * dtype.itemsize)
            arrays[name] = np.frombuffer(raw, dtype).reshape(rows, cols)
        elif codec == "webp":
            if dtype != np.uint8 or factor is not None:
                raise WireError(f"image {name!r}: WebP carries 8-bit grey images only")
            arrays[name] = _unwebp(name, blob.tobytes(), rows, cols)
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


_ZIP_DTYPES: dict[str, np.dtype[Any]] = {
    name: np.dtype(name).newbyteorder("<") for name in ("int32", "int64", "float32", "float64")
}


def _zip(a: NDArray[Any], level: int) -> tuple[list[Any], NDArray[np.uint8]]:
    """([shape, dtype], stream) of a numeric array, losslessly: the columns of a 2-D
    array one after the other, each element's bytes split into byte planes (the
    high bytes of small counts and ids, and of coordinates' exponents, are runs),
    zlib at ``level``. A keyframe's search counts: 36 -> 7 kB (level 6); a map of 40
    keyframes and 10k points: 1.35 -> 0.55 MB in 19 ms (level 1)."""
    dt = np.dtype(a.dtype.str.replace(">", "<"))
    cols = np.ascontiguousarray((a.T if a.ndim == 2 else a), dtype=dt)
    planes = cols.reshape(-1).view(np.uint8).reshape(-1, dt.itemsize).T
    blob = zlib.compress(np.ascontiguousarray(planes).tobytes(), level)
    return [list(a.shape), dt.name], np.frombuffer(blob, np.uint8)


def _unzip(name: str, spec: Any, blob: NDArray[Any] | None) -> NDArray[Any]:
    try:
        shape, dtype_name = spec
        dt = _ZIP_DTYPES[dtype_name]
        shape = [int(s) for s in shape]
        if not 1 <= len(shape) <= 2 or min(shape) < 0 or any(int(s) != s for s in spec[0]):
            raise ValueError(shape)
    except (TypeError, ValueError, KeyError):
        raise WireError(f"array {name!r}: bad zipped shape or dtype {spec!r}") from None
    count = int(np.prod(shape, dtype=np.int64))
    if count * dt.itemsize > MAX_MESSAGE_BYTES:
        raise WireError(f"array {name!r}: {shape} too large")
    if blob is None or blob.dtype != np.uint8 or blob.ndim != 1:
        raise WireError(f"array {name!r}: missing zipped data")
    raw = _inflate(name, blob.tobytes(), count * dt.itemsize)
    planes = np.frombuffer(raw, np.uint8).reshape(dt.itemsize, count)
    cols = np.ascontiguousarray(planes.T).view(dt).reshape(-1)
    if len(shape) == 2:
        return np.ascontiguousarray(cols.reshape(shape[1], shape[0]).T)
    return cols.reshape(shape)


def _message(
    kind: MessageType, meta: dict[str, Any], fields: dict[str, Any], zipped: int = 0
) -> bytes:
    """Scalars of ``fields`` go to meta, arrays to the buffers (``zipped``: a zlib
    level, the numeric ones of at least 64 bytes as :func:`_zip` streams, listed in
    meta; 0: raw)."""
    meta = dict(meta)
    arrays = {}
    for k, v in fields.items():
        if k == "__images__":
            meta["images"] = v
        elif isinstance(v, np.ndarray):
            if zipped and v.nbytes >= 64 and v.ndim in (1, 2) and v.dtype.name in _ZIP_DTYPES:
                meta.setdefault("zipped", {})[k], arrays[k + ".zip"] = _zip(v, zipped)
            else:
                arrays[k] = v
        else:
            meta.setdefault("fields", {})[k] = v.item() if hasattr(v, "item") else v
    return encode(Message(kind, meta, arrays))


def _fields(message: Message) -> dict[str, Any]:
    fields = message.meta.get("fields", {})
    if not isinstance(fields, dict):
        raise WireError("fields is not a mapping")
    out = _unpack_images(message)
    zipped = message.meta.get("zipped", {})
    if not isinstance(zipped, dict):
        raise WireError("zipped is not a mapping")
    for name, spec in zipped.items():
        if name in out:
            raise WireError(f"array {name!r} twice")
        out[name] = _unzip(name, spec, message.arrays.get(name + ".zip"))
    for k, v in fields.items():
        if not isinstance(v, (int, float, bool)):
            raise WireError(f"field {k!r} is not a number")
        out[k] = v
    return out


def sparse_depth(
    depth: NDArray[np.float32],
    image: NDArray[np.uint8],
    camera: NDArray[np.float64],
    corner_options: Any,
    subsampling: Any = None,
) -> NDArray[np.float32]:
    """``depth`` where the map server reads it, 0 elsewhere: the 3x3 neighbourhood of
    each corner that ``Frame::Create`` detects on ``image`` (the decoded image the
    server gets; ``Frame::DepthAt`` reads that neighbourhood at the rounded level-0
    corner, and both roundings of a half-pixel corner are kept), and the pixels the
    (3.12) subsampling (``subsampling``: a :class:`~mavcore.mapping.config.SubsamplingConfig`,
    default the planner maps') takes of ``depth``. ``camera``: fx, fy, cx, cy, ..."""
    import cv2

    from mavcore import _core
    from mavcore.mapping.config import SubsamplingConfig

    rows, cols = depth.shape
    keep = np.zeros((rows, cols), np.uint8)
    corners = np.asarray(_core.detect_corners(np.ascontiguousarray(image), corner_options))
    x, y = corners[:, 0].astype(np.float64), corners[:, 1].astype(np.float64)
    for u in (np.floor(x), np.ceil(x)):
        for v in (np.floor(y), np.ceil(y)):
            keep[np.clip(v, 0, rows - 1).astype(int), np.clip(u, 0, cols - 1).astype(int)] = 1
    keep = np.asarray(cv2.dilate(keep, np.ones((3, 3), np.uint8)), np.uint8)
    fx, fy, cx, cy = (float(c) for c in camera[:4])
    config = subsampling if subsampling is not None else SubsamplingConfig()
    xyz, _ = _core.subsample_depth(
        np.ascontiguousarray(depth, np.float32), None, fx, fy, cx, cy, np.eye(4), config.to_core()
    )
    cloud = np.asarray(xyz, np.float64).reshape(-1, 3)
    if len(cloud):  # back to the sampled pixels (exact integers after rounding)
        c = np.rint(cloud[:, 0] * fx / cloud[:, 2] + cx).astype(int)
        r = np.rint(cloud[:, 1] * fy / cloud[:, 2] + cy).astype(int)
        keep[np.clip(r, 0, rows - 1), np.clip(c, 0, cols - 1)] = 1
    with np.errstate(invalid="ignore"):
        kept = (keep > 0) & np.isfinite(depth)
    return np.where(kept, depth, np.float32(0)).astype(np.float32)


def encode_keyframe(
    vehicle: str,
    seq: int,
    candidate: dict[str, Any],
    depth_factor: float | None = None,
    epoch: int = 0,
    codec: str = "lossless",
    corner_options: Any = None,
) -> bytes:
    """A KEYFRAME message (``seq`` counts the vehicle's keyframes from 1, 0 for the map
    start, within its ``epoch``: the vehicle process's random id) with the send time
    for the delivery latency; the depth goes in units of 1/``depth_factor`` m (the
    camera's) when that is exact. ``codec``: one of :data:`KEYFRAME_CODECS` (the
    module docstring); ``compact`` needs the tracker's ``corner_options``
    (``CornerOptions``: the corners the server will detect)."""
    if codec not in KEYFRAME_CODECS:
        raise ValueError(f"keyframe codec {codec!r}: choose {' or '.join(KEYFRAME_CODECS)}")
    encoded: Packed = {}
    if codec == "compact":
        if corner_options is None:
            raise ValueError("the compact keyframe codec needs the tracker's corner options")
        image = np.ascontiguousarray(candidate["image"])
        if image.dtype != np.uint8 or image.ndim != 2:
            raise ValueError("the compact keyframe codec takes 8-bit grey images")
        blob = _webp(image, COMPACT_IMAGE_QUALITY)
        encoded["image"] = ([list(image.shape), "uint8", "webp", None], blob)
        seen = _unwebp("image", blob.tobytes(), *image.shape)  # what the server decodes
        candidate = dict(candidate)
        if candidate["depth"].size:
            candidate["depth"] = sparse_depth(
                candidate["depth"], seen, candidate["camera"], corner_options
            )
    packed = _pack_images(
        candidate,
        ["image", "depth"],
        depth_factor,
        packed=encoded,
        sparse=("depth",) if codec == "compact" else (),
    )
    meta = {"vehicle": vehicle, "seq": seq, "epoch": epoch, "sent": time.time(), "codec": codec}
    return _message(MessageType.KEYFRAME, meta, packed, zipped=6 if codec == "compact" else 0)


def decode_keyframe(payload: bytes) -> tuple[dict[str, Any], dict[str, Any]]:
    """(meta, candidate fields) of a KEYFRAME message; :class:`WireError` when invalid.
    ``meta["packed"]``: the image streams as received (:func:`packed_images`)."""
    m = decode(payload)
    require(m, MessageType.KEYFRAME, "vehicle", "seq")
    if not isinstance(m.meta["vehicle"], str) or not valid_vehicle_name(m.meta["vehicle"]):
        raise WireError(f"bad vehicle name {m.meta['vehicle']!r}")
    if not isinstance(m.meta["seq"], int) or m.meta["seq"] < 0:
        raise WireError(f"bad keyframe sequence number {m.meta['seq']!r}")
    m.meta.setdefault("epoch", 0)
    if not _is_int(m.meta["epoch"]) or m.meta["epoch"] < 0:
        raise WireError(f"bad vehicle epoch {m.meta['epoch']!r}")
    fields = _fields(m)
    m.meta["packed"] = packed_images(m)
    return m.meta, fields


def keyframe_parts(payload: bytes) -> dict[str, int]:
    """Bytes of a KEYFRAME message by part: its image and depth streams, the rest
    (header, matches, search counts, pose)."""
    m = decode(payload)
    parts = {name: int(m.arrays[name + ".z"].size) for name in ("image", "depth")
             if name + ".z" in m.arrays}  # fmt: skip
    parts["other"] = len(payload) - sum(parts.values())
    return parts


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def encode_map(
    kind: MessageType,
    meta: dict[str, Any],
    state: dict[str, Any],
    received: dict[int, Packed] | None = None,
) -> bytes:
    """A MAP_UPDATE or SNAPSHOT message of an exported map state, its arrays zipped
    (zlib level 1: the server sends one after each batch). The image and depth of a
    keyframe in ``received`` (keyframe id: the streams its KEYFRAME message brought)
    are forwarded as they came; the others are compressed losslessly."""
    images = [k for k in state if k.startswith(("image_", "depth_"))]
    packed: Packed = {}
    for kf, parts in (received or {}).items():
        for part, stream in parts.items():
            if f"{part}_{kf}" in state:
                packed[f"{part}_{kf}"] = stream
    return _message(kind, meta, _pack_images(state, images, packed=packed), zipped=1)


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
