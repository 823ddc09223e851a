"""The wire format of mavcore.net: exact round trips, and every malformed,
truncated or oversized message refused with a WireError (a bounded hypothesis run)."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mavcore.net.wire import MAGIC, Message, MessageType, WireError, decode, encode


def sample() -> Message:
    rng = np.random.default_rng(0)
    return Message(
        MessageType.KEYFRAME,
        {"vehicle": "uav1", "seq": 7, "note": "é"},
        {
            "image": rng.integers(0, 255, (12, 16), dtype=np.uint8),
            "depth": rng.random((12, 16), dtype=np.float32),
            "pose": np.eye(4),
            "ids": np.arange(5, dtype=np.int32),
            "empty": np.zeros((0, 2)),
        },
    )


def test_round_trip_is_exact() -> None:
    m = sample()
    back = decode(encode(m))
    assert back.type == m.type and back.meta == m.meta
    assert list(back.arrays) == list(m.arrays)
    for name, a in m.arrays.items():
        assert back.arrays[name].dtype == a.dtype and back.arrays[name].shape == a.shape
        np.testing.assert_array_equal(back.arrays[name], a)


def test_big_endian_and_strided_arrays_are_sent_as_values() -> None:
    a = np.arange(12, dtype=">f8").reshape(3, 4)[:, ::2]
    back = decode(encode(Message(MessageType.POSE, {}, {"a": a}))).arrays["a"]
    np.testing.assert_array_equal(back, a)


def test_unsendable_dtype_is_refused_on_encode() -> None:
    with pytest.raises(ValueError, match="not sendable"):
        encode(Message(MessageType.POSE, {}, {"a": np.zeros(3, dtype=np.complex64)}))


@pytest.mark.parametrize(
    ("mutate", "reason"),
    [
        (lambda b: b"XXXX" + b[4:], "bad magic"),
        (lambda b: b[:4] + struct.pack("<H", 9) + b[6:], "format version 9"),
        (lambda b: b[:6] + struct.pack("<H", 77) + b[8:], "unknown message type 77"),
        (lambda b: b[:-1], "truncated shape"),
        (lambda b: b[:-60], "bytes of data"),
        (lambda b: b + b"\0", "trailing bytes"),
        (lambda b: b[:10], "shorter than the header"),
        (lambda b: b[:8] + struct.pack("<I", 10**7) + b[12:], "meta of"),
        (lambda b: b[:12] + struct.pack("<I", 10**6) + b[16:], "arrays exceed"),
    ],
)
def test_malformed_messages_name_the_reason(mutate, reason: str) -> None:
    with pytest.raises(WireError, match=reason):
        decode(mutate(encode(sample())))


def test_oversized_message_is_refused_before_parsing() -> None:
    with pytest.raises(WireError, match="exceeds the limit"):
        decode(encode(sample()), max_bytes=100)


def test_meta_must_be_a_json_object() -> None:
    meta = b"[1, 2]"
    data = struct.pack("<4sHHII", MAGIC, 1, 1, len(meta), 0) + meta
    with pytest.raises(WireError, match="not a JSON object"):
        decode(data)


VALID = encode(sample())


@settings(max_examples=150, deadline=None)
@given(
    st.lists(st.tuples(st.integers(0, len(VALID) - 1), st.integers(0, 255)), max_size=8),
    st.integers(0, len(VALID)),
)
def test_fuzzed_messages_decode_or_raise_wire_error(flips, cut) -> None:
    data = bytearray(VALID[:cut] if cut else VALID)
    for pos, value in flips:
        if pos < len(data):
            data[pos] = value
    try:
        decode(bytes(data))
    except WireError:
        pass


@settings(max_examples=100, deadline=None)
@given(st.binary(max_size=256))
def test_random_bytes_decode_or_raise_wire_error(data: bytes) -> None:
    try:
        decode(MAGIC + struct.pack("<HH", 1, 1) + data)
    except WireError:
        pass


def test_keyframe_images_are_lossless_and_depth_units_only_when_exact() -> None:
    from mavcore.net.messages import decode_keyframe, encode_keyframe

    rng = np.random.default_rng(1)
    image = rng.integers(0, 255, (48, 64), dtype=np.uint8)
    exact = rng.integers(0, 65536, (48, 64)).astype(np.float32) / np.float32(5000.0)
    inexact = exact + np.float32(1e-5)  # between two 0.2 mm units
    for depth, codec in ((exact, "png"), (inexact, "zlib")):
        payload = encode_keyframe("uav1", 3, {"image": image, "depth": depth}, 5000.0)
        meta, fields = decode_keyframe(payload)
        assert meta["images"]["depth"][2] == codec and meta["images"]["image"][2] == "png"
        assert fields["depth"].dtype == np.float32
        np.testing.assert_array_equal(fields["depth"], depth)  # bit for bit
        np.testing.assert_array_equal(fields["image"], image)
    # A PNG whose header claims another size than the meta is refused before decoding.
    good = decode(encode_keyframe("uav1", 3, {"image": image, "depth": exact}, 5000.0))
    good.meta["images"]["image"][0] = [24, 64]
    from mavcore.net.messages import _fields

    with pytest.raises(WireError, match="PNG of 48x64, 24x64 expected"):
        _fields(good)


def planner_state() -> dict:
    """Two keyframes of a 64x48 camera looking at a wall 1.5 m ahead (z), the second
    0.2 m to the side; the exported-state fields the planner maps read."""
    from mavcore.net.server import _empty_state

    state = _empty_state()
    poses = np.stack([np.eye(4), np.eye(4)])
    poses[1, 0, 3] = 0.2
    state.update(
        kf_id=np.array([3, 5], np.int32),
        kf_tracker=np.array([0, 1], np.int32),
        kf_camera=np.tile([50.0, 50.0, 32.0, 24.0, 64, 48], (2, 1)),
        kf_pose=poses,
        kf_timestamp=np.array([2.0, 1.0]),
        pt_position=np.array([[0.0, 0.0, 1.5]]),
        depth_3=np.full((48, 64), 1.5, np.float32),
        depth_5=np.full((48, 64), 1.5, np.float32),
    )
    return state


def test_planner_maps_round_trip() -> None:
    from mavcore.mapping.occupancy import Occupancy
    from mavcore.net.planner import build_from_map_state, decode_planner_maps, encode_planner_maps

    state = planner_state()
    builder = build_from_map_state(state)
    # In timestamp order: keyframe 5 (t = 1) first, from x = 0.2.
    np.testing.assert_allclose(builder.camera_positions[0], [0.2, 0.0, 0.0])
    maps = decode_planner_maps(encode_planner_maps(builder, 9, 2, state["pt_position"]))
    assert (maps.seq, maps.keyframes) == (9, 2)
    np.testing.assert_array_equal(maps.dense, builder.dense.points)
    assert np.allclose(maps.dense[:, 2], 1.5, atol=1e-6)  # on the wall
    np.testing.assert_array_equal(maps.occupancy.cells(), builder.occupancy.cells())
    assert maps.occupancy.state_at([[0.0, 0.0, 1.5]])[0] == Occupancy.OCCUPIED
    assert maps.occupancy.state_at([[0.1, 0.0, 0.7]])[0] == Occupancy.FREE
    fetched, built = maps.cubes.cubes().sorted(), builder.cubes.cubes().sorted()
    np.testing.assert_allclose(fetched.centres, built.centres, atol=1e-6)
    np.testing.assert_array_equal(fetched.states, built.states)
    np.testing.assert_array_equal(fetched.inliers, built.inliers)
    np.testing.assert_array_equal(maps.camera_positions, [[0.2, 0, 0], [0, 0, 0]])


def test_planner_maps_refuse_bad_files() -> None:
    from mavcore.net.planner import build_from_map_state, decode_planner_maps, encode_planner_maps

    builder = build_from_map_state(planner_state())
    good = decode(encode_planner_maps(builder, 1, 2, np.zeros((0, 3))))
    for name, junk in (("occupancy_bt", b"not an octree"), ("cubes_txt", b"# garbage\n1 2\n")):
        arrays = dict(good.arrays, **{name: np.frombuffer(junk, np.uint8)})
        with pytest.raises(WireError, match="planner maps"):
            decode_planner_maps(encode(Message(MessageType.PLANNER_MAPS, good.meta, arrays)))
    arrays = dict(good.arrays, dense=np.zeros((4, 2), np.float32))
    with pytest.raises(WireError, match="dense"):
        decode_planner_maps(encode(Message(MessageType.PLANNER_MAPS, good.meta, arrays)))
    with pytest.raises(WireError):
        decode_planner_maps(encode(Message(MessageType.PLANNER_NOTICE, good.meta, {})))


def compact_candidate(rows: int = 120, cols: int = 160) -> dict:
    """A textured 160x120 keyframe candidate over a tilted plane (depth in exact
    0.2 mm units, 0 = no reading in one corner)."""
    import cv2

    rng = np.random.default_rng(4)
    noise = rng.integers(0, 255, (rows // 4, cols // 4), dtype=np.uint8)
    image = cv2.resize(noise, (cols, rows), interpolation=cv2.INTER_CUBIC)
    v, u = np.mgrid[0:rows, 0:cols]
    units = np.round((1.2 + 0.004 * u + 0.002 * v) * 5000.0)
    depth = (units.astype(np.float32) / np.float32(5000.0)).astype(np.float32)
    depth[:10, :10] = 0.0
    camera = np.array([120.0, 120.0, cols / 2 - 0.5, rows / 2 - 0.5, cols, rows])
    searches = np.column_stack([np.arange(40) * 3, rng.integers(0, 9, (40, 2))])
    matches = rng.random((40, 2)) * 100
    return {"image": image, "depth": depth, "camera": camera, "timestamp": 1.0,
            "match_uv": matches, "searches": searches.astype(np.int32)}  # fmt: skip


def corner_options():
    from mavcore.slam.config import SlamConfig

    return SlamConfig().to_core().tracker.corners


def test_compact_keyframe_keeps_exact_depth_where_the_server_reads_it() -> None:
    from mavcore import _core
    from mavcore.mapping.config import SubsamplingConfig
    from mavcore.net.messages import decode_keyframe, encode_keyframe

    c = compact_candidate()
    lossless = encode_keyframe("uav1", 1, c, 5000.0)
    payload = encode_keyframe(
        "uav1", 1, c, 5000.0, codec="compact", corner_options=corner_options()
    )
    meta, fields = decode_keyframe(payload)
    assert meta["codec"] == "compact" and meta["images"]["image"][2] == "webp"
    assert set(meta["zipped"]) == {"match_uv", "searches"}
    np.testing.assert_array_equal(fields["searches"], c["searches"])
    assert meta["images"]["depth"][2:] == ["zlib", 5000.0]
    assert len(payload) < 0.8 * len(lossless)  # a smooth image: PNG does well
    # Lossy image, bounded: measured mean 1.1, max 13 grey levels at quality 90.
    diff = np.abs(fields["image"].astype(int) - c["image"])
    assert diff.mean() < 2.0 and diff.max() < 32
    # Depth: bit for bit where kept, 0 elsewhere.
    depth = fields["depth"]
    kept = depth > 0
    np.testing.assert_array_equal(depth[kept], c["depth"][kept])
    assert 0.02 < kept.mean() < 0.5
    # Kept: the 3x3 neighbourhood of every corner of the decoded image (both roundings)
    # where the input has a reading ...
    corners = np.asarray(_core.detect_corners(fields["image"], corner_options()))
    assert len(corners) > 50
    rows, cols = depth.shape
    for x, y in corners[:, :2].astype(np.float64):
        for u in range(int(np.floor(x)) - 1, int(np.ceil(x)) + 2):
            for v in range(int(np.floor(y)) - 1, int(np.ceil(y)) + 2):
                if 0 <= u < cols and 0 <= v < rows and c["depth"][v, u] > 0:
                    assert kept[v, u], (x, y, u, v)
    # ... and the pixels of the (3.12) subsampling of the full depth.
    K = c["camera"]
    xyz, _ = _core.subsample_depth(
        c["depth"], None, *K[:4], np.eye(4), SubsamplingConfig().to_core()
    )
    xyz = np.asarray(xyz, np.float64).reshape(-1, 3)
    sampled_u = np.rint(xyz[:, 0] * K[0] / xyz[:, 2] + K[2]).astype(int)
    sampled_v = np.rint(xyz[:, 1] * K[1] / xyz[:, 2] + K[3]).astype(int)
    assert len(xyz) > 100 and kept[sampled_v, sampled_u].all()


def test_compact_codec_needs_grey_images_and_corner_options() -> None:
    from mavcore.net.messages import encode_keyframe

    c = compact_candidate()
    with pytest.raises(ValueError, match="corner options"):
        encode_keyframe("uav1", 1, c, 5000.0, codec="compact")
    with pytest.raises(ValueError, match="keyframe codec 'jpeg'"):
        encode_keyframe("uav1", 1, c, 5000.0, codec="jpeg")
    rgb = dict(c, image=np.dstack([c["image"]] * 3))
    with pytest.raises(ValueError, match="8-bit grey"):
        encode_keyframe("uav1", 1, rgb, 5000.0, codec="compact", corner_options=corner_options())


def test_malformed_compact_keyframes_are_refused_with_the_reason() -> None:
    from mavcore.net.messages import _fields, encode_keyframe

    payload = encode_keyframe(
        "uav1", 1, compact_candidate(), 5000.0, codec="compact", corner_options=corner_options()
    )

    def refused(change, reason: str) -> None:
        m = decode(payload)
        change(m)
        with pytest.raises(WireError, match=reason):
            _fields(m)

    def size(m: Message) -> None:  # header and meta disagree: refused before decoding
        m.meta["images"]["image"][0] = [60, 160]

    def png_as_webp(m: Message) -> None:
        m.arrays["image.z"] = np.frombuffer(b"\x89PNG\r\n\x1a\n" + bytes(40), np.uint8)

    def webp_of_floats(m: Message) -> None:
        m.meta["images"]["image"][1] = "float32"

    def short_units(m: Message) -> None:
        import zlib

        m.arrays["depth.z"] = np.frombuffer(zlib.compress(bytes(100)), np.uint8)

    def cut_webp(m: Message) -> None:
        m.arrays["image.z"] = m.arrays["image.z"][:200]

    refused(size, "WebP of 120x160, 60x160 expected")
    refused(png_as_webp, "not a lossy WebP stream")
    refused(webp_of_floats, "WebP carries 8-bit grey images only")
    refused(short_units, "100 bytes inflated, 38400 expected")
    refused(cut_webp, "bad WebP stream")


def test_map_messages_forward_received_streams_unchanged() -> None:
    from mavcore.net.messages import decode_keyframe, decode_map, encode_keyframe, encode_map
    from mavcore.net.server import _empty_state

    payload = encode_keyframe(
        "uav1", 1, compact_candidate(), 5000.0, codec="compact", corner_options=corner_options()
    )
    meta, fields = decode_keyframe(payload)
    state = _empty_state()
    state.update(image_4=fields["image"], depth_4=fields["depth"])
    forwarded = encode_map(
        MessageType.MAP_UPDATE, {"seq": 1, "acks": {}}, state, {4: meta["packed"]}
    )
    again = encode_map(MessageType.MAP_UPDATE, {"seq": 1, "acks": {}}, state)
    out_meta, out = decode_map(forwarded)
    assert out_meta["images"]["image_4"][2] == "webp"
    assert decode(forwarded).arrays["image_4.z"].tobytes() == meta["packed"]["image"][1].tobytes()
    np.testing.assert_array_equal(out["image_4"], fields["image"])  # no second loss
    np.testing.assert_array_equal(out["depth_4"], fields["depth"])
    # Without the received streams (a restarted server): lossless, the same pixels.
    assert decode_map(again)[0]["images"]["image_4"][2] == "png"
    np.testing.assert_array_equal(decode_map(again)[1]["image_4"], fields["image"])
    assert len(forwarded) < len(again)


@settings(max_examples=150, deadline=None)
@given(
    flips=st.lists(st.tuples(st.integers(0, 4095), st.integers(0, 255)), max_size=6),
    cut=st.one_of(st.none(), st.integers(0, 70_000)),
)
def test_fuzzed_compact_keyframes_decode_or_raise_wire_error(flips, cut) -> None:
    from mavcore.net.messages import decode_keyframe, encode_keyframe

    global _COMPACT
    if "_COMPACT" not in globals():
        _COMPACT = encode_keyframe(
            "uav1", 1, compact_candidate(), 5000.0, codec="compact", corner_options=corner_options()
        )
    data = bytearray(_COMPACT)
    for pos, value in flips:  # the header, meta and the streams' first bytes
        data[pos % len(data)] = value
    if cut is not None:
        data = data[:cut]
    try:
        decode_keyframe(bytes(data))
    except WireError:
        pass


def test_zipped_arrays_round_trip_exactly_and_bad_ones_are_refused() -> None:
    import zlib

    from mavcore.net.messages import _fields, _message

    rng = np.random.default_rng(5)
    fields = {
        "uv": rng.random((50, 2)) * 640,
        "ids": rng.permutation(3000)[:40].astype(np.int32),
        "searches": rng.integers(0, 9, (300, 3)).astype(np.int32),
        "big_endian": rng.random(20).astype(">f8"),
        "empty": np.zeros((0, 3), np.int32),
        "small": np.arange(3, dtype=np.int32),  # under 64 bytes: sent as it is
    }
    payload = _message(MessageType.KEYFRAME, {"vehicle": "a", "seq": 1}, fields, zipped=6)
    m = decode(payload)
    assert set(m.meta["zipped"]) == {"uv", "ids", "searches", "big_endian"}
    out = _fields(m)
    for name, a in fields.items():
        np.testing.assert_array_equal(out[name], a)
        assert out[name].dtype == a.dtype.newbyteorder("<") and out[name].shape == a.shape
    assert len(payload) < sum(a.nbytes for a in fields.values())

    def refused(change, reason: str) -> None:
        bad = decode(payload)
        change(bad)
        with pytest.raises(WireError, match=reason):
            _fields(bad)

    def dtype(m: Message) -> None:
        m.meta["zipped"]["uv"][1] = "object"

    def shape(m: Message) -> None:
        m.meta["zipped"]["uv"][0] = [50, -2]

    def huge(m: Message) -> None:
        m.meta["zipped"]["uv"][0] = [2**31, 2**20]

    def short(m: Message) -> None:
        m.arrays["uv.zip"] = np.frombuffer(zlib.compress(bytes(80)), np.uint8)

    def missing(m: Message) -> None:
        del m.arrays["ids.zip"]

    def twice(m: Message) -> None:
        m.arrays["ids"] = m.arrays["small"]

    def not_a_mapping(m: Message) -> None:
        m.meta["zipped"] = [1]

    refused(dtype, "bad zipped shape or dtype")
    refused(shape, "bad zipped shape or dtype")
    refused(huge, "too large")
    refused(short, "80 bytes inflated, 800 expected")
    refused(missing, "missing zipped data")
    refused(twice, "'ids' twice")
    refused(not_a_mapping, "zipped is not a mapping")
