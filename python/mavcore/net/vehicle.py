"""A vehicle of the distributed map (``mavcore slam SEQ --connect``): tracks against
a local replica of the server's map (tracking never waits on the network), sends its
keyframe candidates numbered 1, 2, ... and keeps each until the server acknowledges
it (the acknowledgement comes with the map that contains it); after the server comes
back (its liveliness token reappears) or when an acknowledgement is overdue, it
resends every unacknowledged candidate in order. The numbers count within the
process's epoch (a random id): a vehicle restarted under its name starts again
at 1 and joins the server's map by relocalization."""

from __future__ import annotations

import logging
import queue
import secrets
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mavcore import _core
from mavcore.camera import PinholeCamera
from mavcore.net import messages as msg
from mavcore.net.transport import NetConfig, Transport
from mavcore.net.wire import Message, MessageType, WireError, encode
from mavcore.slam.config import SlamConfig
from mavcore.slam.system import Keyframe, SlamEstimate

log = logging.getLogger("mavcore.net.vehicle")

RESEND_AFTER_S = 3.0


@dataclass
class LinkStats:
    keyframes_sent: int = 0
    keyframes_acknowledged: int = 0
    keyframes_resent: int = 0
    refused_messages: int = 0
    updates_applied: int = 0
    snapshots: int = 0
    uplink_bytes: int = 0
    downlink_bytes: int = 0
    # Of the keyframe messages sent first (not resent), by part (messages.keyframe_parts;
    # "messages": their count), and of the pose messages.
    keyframe_bytes: dict[str, int] = field(default_factory=dict)
    pose_bytes: int = 0
    ack_ms: list[float] = field(default_factory=list)  # send -> acknowledged map applied


class Vehicle:
    """One vehicle's tracker and its link to the map server. ``wait_for_acks``
    (deterministic runs, with ``mapper.synchronous``): after a frame that proposed a
    keyframe, block until the server's map with it is in the replica, as the local
    synchronous mapper does."""

    def __init__(
        self,
        name: str,
        camera: PinholeCamera,
        config: SlamConfig,
        net: NetConfig,
        wait_for_acks: bool | None = None,
        ack_timeout_s: float = 30.0,
    ):
        if not msg.valid_vehicle_name(name):
            raise ValueError(f"vehicle name {name!r}: letters, digits, '-', '_', '.' only")
        if any(abs(d) > 0 for d in camera.distortion):
            raise ValueError("the distributed tracker takes undistorted cameras only")
        if config.mode == "mono":
            raise ValueError("the map server cannot start a monocular map (use an RGB-D mode)")
        self.name = name
        self.camera = camera
        self.config = config
        self.wait_for_acks = config.mapper.synchronous if wait_for_acks is None else wait_for_acks
        self.ack_timeout_s = ack_timeout_s
        self.stats = LinkStats()
        self.tracker = _core.VehicleTracker(
            _core.Intrinsics(
                camera.fx, camera.fy, camera.cx, camera.cy, camera.width, camera.height
            ),
            config.to_core(),
        )
        self.codec = net.keyframe_codec
        self._corner_options = config.to_core().tracker.corners
        self._lock = threading.Lock()
        self._acked = threading.Condition(self._lock)
        self._unacked: OrderedDict[int, tuple[bytes, float]] = OrderedDict()  # seq: msg, sent
        self._next_seq = 1
        # This process's numbering (see mavcore.net.server); random, not a clock: a
        # vehicle may boot with its clock anywhere.
        self.epoch = secrets.randbits(62)
        self._applied_seq = -1
        self._server_alive = False
        self._inbox: queue.Queue[bytes | None] = queue.Queue()
        # Candidates taken from the tracker, waiting for the uplink thread to encode
        # (WebP: ~60 ms of CPU each) and send them, so the tracking thread never does.
        self._outbox: queue.Queue[tuple[int, dict[str, Any]] | None] = queue.Queue()
        self._encoding: set[int] = set()
        # An encoding failure is a bug, not a network fault: the server takes keyframes
        # in sequence, so skipping one would stall every later one. The uplink thread
        # stops and the next track() raises it.
        self._uplink_error: BaseException | None = None
        self.transport = Transport(net)
        self._closed = False
        try:
            t = self.transport
            self._kf_pub = t.publisher(msg.keyframe_key(name))
            self._pose_pub = t.publisher(msg.pose_key(name))
            t.subscribe(msg.MAP_KEY, lambda k, p: self._inbox.put(p), history=True)
            t.watch(msg.SERVER_ALIVE_KEY, self._on_server)
            t.token(msg.alive_key(name))
            self.tracker.set_initializer(self._initialize)
            self._worker = threading.Thread(target=self._work, name=f"link-{name}", daemon=True)
            self._worker.start()
            self._uplink = threading.Thread(
                target=self._send_encoded, name=f"uplink-{name}", daemon=True
            )
            self._uplink.start()
            self._fetch_snapshot(timeout_s=5.0)
        except BaseException:
            self.close()
            raise

    # -- tracking ---------------------------------------------------------------
    def track(
        self, image: NDArray[np.uint8], depth: NDArray[np.float32] | None, t: float
    ) -> SlamEstimate:
        if self._uplink_error is not None:
            raise RuntimeError(
                f"vehicle {self.name}: a keyframe could not be encoded"
            ) from self._uplink_error
        cpu_start = time.thread_time()
        est = SlamEstimate.from_core(self.tracker.track(image, depth, float(t)))
        seqs = [self._send(c) for c in self.tracker.take_candidates()]
        pose = encode(
            Message(
                MessageType.POSE,
                {"vehicle": self.name, "t": float(t), "state": est.state},
                {"T_world_cam": est.T_world_cam},
            )
        )
        self._pose_pub.put(pose)
        with self._lock:
            self.stats.pose_bytes += len(pose)
        # The whole step's CPU on this thread (tracking, keyframe encoding, the pose
        # message): what the vehicle pays per frame, beside the tracker's own cpu_ms.
        est.timings["vehicle_cpu_ms"] = 1000.0 * (time.thread_time() - cpu_start)
        if self.wait_for_acks and seqs:
            self.wait_acknowledged(seqs[-1], self.ack_timeout_s)
        return est

    def _send(self, candidate: dict[str, Any]) -> int:
        """Numbers the candidate and hands it to the uplink thread; it counts as in
        flight (for the tracker's keyframe rule) from now on."""
        with self._lock:
            seq = self._next_seq
            self._next_seq += 1
            self._encoding.add(seq)
            self._set_in_flight()
        self._outbox.put((seq, candidate))
        return seq

    def _set_in_flight(self) -> None:
        """(Under the lock.) Sent or being encoded, not yet in the replica."""
        self.tracker.set_in_flight(len(self._unacked) + len(self._encoding))

    def _send_encoded(self) -> None:
        """The uplink thread: encodes the candidates in order and publishes them."""
        while True:
            item = self._outbox.get()
            if item is None:
                return
            seq, candidate = item
            try:
                payload = self._encode(seq, candidate)
            except Exception as exc:
                log.exception("keyframe %d of %s could not be encoded", seq, self.name)
                with self._acked:
                    self._uplink_error = exc
                    self._acked.notify_all()
                return
            with self._acked:
                self._encoding.discard(seq)
                self._unacked[seq] = (payload, time.monotonic())
                self._set_in_flight()
                self.stats.keyframes_sent += 1
                self.stats.uplink_bytes += len(payload)
                sizes = self.stats.keyframe_bytes
                for part, n in {**msg.keyframe_parts(payload), "messages": 1}.items():
                    sizes[part] = sizes.get(part, 0) + n
                self._acked.notify_all()
            self._kf_pub.put(payload)

    def _encode(self, seq: int, candidate: dict[str, Any]) -> bytes:
        return msg.encode_keyframe(
            self.name,
            seq,
            candidate,
            self.camera.depth_factor,
            self.epoch,
            codec=self.codec,
            corner_options=self._corner_options,
        )

    def wait_acknowledged(self, seq: int, timeout_s: float) -> None:
        end = time.monotonic() + timeout_s
        with self._acked:
            while seq in self._unacked or seq in self._encoding:
                if self._uplink_error is not None:
                    raise RuntimeError(
                        f"vehicle {self.name}: keyframe {seq} could not be encoded"
                    ) from self._uplink_error
                left = end - time.monotonic()
                if left <= 0:
                    raise TimeoutError(
                        f"keyframe {seq} of {self.name} not acknowledged within {timeout_s} s"
                    )
                self._acked.wait(min(left, 0.1))

    def unacknowledged(self) -> int:
        with self._lock:
            return len(self._unacked) + len(self._encoding)

    # -- the map from the server -----------------------------------------------------
    def _initialize(self, candidate: dict[str, Any]) -> int:
        """The map start, in the tracking thread: the server starts the map from this
        frame unless it has one; either way its map is applied to the replica."""
        payload = self._encode(0, candidate)
        try:
            reply = self.transport.query(msg.INIT_KEY, payload, timeout_s=5.0)
        except (TimeoutError, RuntimeError) as exc:
            log.warning("map start refused or unanswered: %s", exc)
            return -1
        with self._lock:
            self.stats.uplink_bytes += len(payload)
        meta = self._apply(reply)
        if meta is None:
            return -1
        keyframe = int(meta.get("keyframe_id", -1))
        if keyframe >= 0:
            with self._lock:
                self.stats.keyframes_sent += 1
                self.stats.keyframes_acknowledged += 1
        return keyframe

    def _fetch_snapshot(self, timeout_s: float = 5.0) -> bool:
        try:
            reply = self.transport.query(msg.SNAPSHOT_KEY, timeout_s=timeout_s)
        except (TimeoutError, RuntimeError) as exc:
            log.info("no map snapshot: %s", exc)
            return False
        with self._lock:
            self.stats.snapshots += 1
        return self._apply(reply, snapshot=True) is not None

    def _apply(self, payload: bytes, snapshot: bool = False) -> dict[str, Any] | None:
        """Applies a map message to the replica (older ones are skipped); the map's
        acknowledgements release the cached keyframes. None when refused."""
        try:
            meta, state = msg.decode_map(payload)
        except WireError as exc:
            with self._lock:
                self.stats.refused_messages += 1
            log.warning("refused a map message: %s", exc)
            return None
        with self._lock:
            self.stats.downlink_bytes += len(payload)
            if meta["seq"] < self._applied_seq and not snapshot:
                return meta
        try:
            missing = self.tracker.apply(state)
        except ValueError as exc:
            with self._lock:
                self.stats.refused_messages += 1
            log.warning("refused a map message: %s", exc)
            return None
        if missing:
            # Keyframes published while we were away: the whole map instead.
            if not snapshot:
                self._fetch_snapshot()
            return None
        now = time.monotonic()
        with self._acked:
            self._applied_seq = max(self._applied_seq, int(meta["seq"]))
            self.stats.updates_applied += 1
            # Acknowledgements of an earlier process of this name are not ours.
            mine = meta["epochs"].get(self.name) == self.epoch
            acked = int(meta["acks"].get(self.name, 0)) if mine else 0
            for seq in [s for s in self._unacked if s <= acked]:
                _, sent = self._unacked.pop(seq)
                self.stats.keyframes_acknowledged += 1
                self.stats.ack_ms.append(1000.0 * (now - sent))
            self._set_in_flight()
            self._acked.notify_all()
        return meta

    def _on_server(self, key: str, alive: bool) -> None:
        with self._lock:
            came_back = alive and not self._server_alive
            self._server_alive = alive
        if came_back:
            self._inbox.put(None)  # resend what is not acknowledged

    def _resend(self, only_overdue: bool) -> None:
        now = time.monotonic()
        with self._lock:
            if not self._unacked:
                return
            oldest = next(iter(self._unacked.values()))[1]
            if only_overdue and now - oldest < RESEND_AFTER_S:
                return
            pending = list(self._unacked.items())
            for seq, (payload, _) in pending:
                self._unacked[seq] = (payload, now)
            self.stats.keyframes_resent += len(pending)
            self.stats.uplink_bytes += sum(len(p) for _, (p, _) in pending)
        for _, (payload, _) in pending:
            self._kf_pub.put(payload)

    def _work(self) -> None:
        while not self._closed:
            try:
                item = self._inbox.get(timeout=0.5)
            except queue.Empty:
                self._resend(only_overdue=True)
                continue
            if item is None:
                if self._closed:
                    return
                self._resend(only_overdue=False)
                continue
            self._apply(item)
            self._resend(only_overdue=True)

    # -- the replica, as Slam shows its map -----------------------------------------
    def keyframes(self) -> list[Keyframe]:
        s = self.tracker.replica_state()
        return [
            Keyframe(int(i), int(tr), float(ts), np.array(T))
            for i, tr, ts, T in zip(s["kf_id"], s["kf_tracker"], s["kf_timestamp"], s["kf_pose"])
        ]

    def points(self) -> NDArray[np.float64]:
        return np.array(self.tracker.replica_state()["pt_position"])

    def metrics(self) -> dict[str, Any]:
        with self._lock:
            s = self.stats
            ack = np.array(s.ack_ms)
            return {
                "keyframes_sent": s.keyframes_sent,
                "keyframes_acknowledged": s.keyframes_acknowledged,
                "keyframes_resent": s.keyframes_resent,
                "keyframes_unacknowledged": len(self._unacked) + len(self._encoding),
                "map_updates_applied": s.updates_applied,
                "map_snapshots": s.snapshots,
                "refused_messages": s.refused_messages,
                "uplink_bytes": s.uplink_bytes,
                "downlink_bytes": s.downlink_bytes,
                "keyframe_codec": self.codec,
                "keyframe_bytes": dict(s.keyframe_bytes),
                "pose_bytes": s.pose_bytes,
                "keyframe_ack_ms_p50": round(float(np.percentile(ack, 50)), 2)
                if len(ack)
                else None,
                "keyframe_ack_ms_p99": round(float(np.percentile(ack, 99)), 2)
                if len(ack)
                else None,
            }

    def flush(self, timeout_s: float) -> bool:
        """Waits until every keyframe is acknowledged (resending as needed)."""
        end = time.monotonic() + timeout_s
        while self.unacknowledged() and time.monotonic() < end:
            time.sleep(0.05)
        return self.unacknowledged() == 0

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._inbox.put(None)
        if hasattr(self, "_uplink"):
            self._outbox.put(None)
            # What is queued is encoded and published before the session closes.
            self._uplink.join(timeout=10.0)
        self.transport.close()

    def __enter__(self) -> Vehicle:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
