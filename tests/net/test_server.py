"""The map server's bookkeeping without a network: keyframe messages put straight
into its inbox. A vehicle restarted under its name (a new epoch) numbers its
keyframes from 1 again, and those of its dead process still in flight are dropped,
also after the server itself restarted from disk. Epochs are random ids: the
restarted process's may be the smaller one."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from mavcore.camera import PinholeCamera
from mavcore.net import messages as msg
from mavcore.net.server import MapServer
from mavcore.net.transport import NetConfig
from mavcore.slam.config import SlamConfig

CAMERA = PinholeCamera.preset("ros_default").scaled(0.25)


def candidate(t: float, reference: int, rng: np.random.Generator) -> dict[str, Any]:
    """A keyframe candidate of a random texture 1.5 m ahead (no matches)."""
    c = CAMERA
    return {
        "tracker": 0, "use_depth": True, "reference_keyframe": reference, "timestamp": t,
        "camera": np.array([c.fx, c.fy, c.cx, c.cy, c.width, c.height], float),
        "T_world_cam": np.eye(4), "reference_T_world_kf": np.eye(4),
        "image": rng.integers(0, 255, (c.height, c.width), dtype=np.uint8),
        "depth": np.full((c.height, c.width), 1.5, np.float32),
        "match_points": np.zeros(0, np.int32), "match_levels": np.zeros(0, np.int32),
        "match_uv": np.zeros((0, 2)), "match_depth": np.zeros(0),
        "searches": np.zeros((0, 3), np.int32),
    }  # fmt: skip


def send(server: MapServer, seq: int, epoch: int, t: float, rng: np.random.Generator) -> None:
    payload = msg.encode_keyframe("uav1", seq, candidate(t, 0, rng), epoch=epoch)
    server._on_keyframe(msg.keyframe_key("uav1"), payload)


def test_a_restarted_vehicle_numbers_anew_and_its_dead_process_is_dropped(
    tmp_path: Path,
) -> None:
    rng = np.random.default_rng(0)
    server = MapServer(tmp_path, NetConfig(mode="router"), SlamConfig())
    start = msg.encode_keyframe("uav1", 0, candidate(1.0, -1, rng), epoch=200)
    server._initialize(msg.INIT_KEY, start)
    send(server, 1, 200, 2.0, rng)
    assert server.process_batch() == 1 and server.acks == {"uav1": 1}

    # The vehicle restarts (epoch 100): its keyframe 1 is new, not a duplicate of the
    # dead process's 1; the dead process's keyframe 2, still in flight, is dropped.
    send(server, 1, 100, 3.0, rng)
    send(server, 2, 200, 2.5, rng)
    assert server.process_batch() == 1
    assert server.acks == {"uav1": 1} and server.epochs == {"uav1": 100}
    v = server.vehicles["uav1"]
    assert (v.rejoins, v.stale_dropped, v.duplicates, v.keyframes_received) == (1, 1, 0, 3)

    # The server restarts from disk: the epoch and its numbering go on.
    server = MapServer(tmp_path, NetConfig(mode="router"), SlamConfig())
    assert server.epochs == {"uav1": 100} and server.vehicles["uav1"].rejoins == 1
    send(server, 1, 100, 3.0, rng)  # resent before the ack came: a duplicate
    send(server, 3, 200, 2.7, rng)  # the dead process again
    send(server, 2, 100, 4.0, rng)
    assert server.process_batch() == 1
    v = server.vehicles["uav1"]
    assert (v.duplicates, v.stale_dropped, server.acks["uav1"]) == (1, 1, 2)
    stamps = [k["timestamp"] for k in server.system.keyframes()]
    assert sorted(stamps) == [1.0, 2.0, 3.0, 4.0]
