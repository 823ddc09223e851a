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
