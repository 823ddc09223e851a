"""The map server (``mavcore serve``): owns the map and the mapper (thesis Fig 3.1,
the ground station). Vehicles send keyframe candidates numbered 1, 2, ... each; the
server inserts a vehicle's candidates in order, saves the map atomically after each
batch (the acknowledged numbers are in the same file) and then publishes the map
with the acknowledgements, so a candidate is acknowledged only once it is on disk.
A vehicle resends what is not acknowledged; numbers already acknowledged are
dropped as duplicates, so a killed and restarted server (it continues from
``DIR/map.mavmap``) loses and duplicates nothing.

Each vehicle process numbers its keyframes within its *epoch* (a random id drawn at
its start): a vehicle killed and restarted under the same name starts a new epoch at
1, and the candidates of the dead process still in flight (an epoch seen before) are
dropped, so a new keyframe is never taken for a resent old one. The order of the
epochs is the order the server first saw them in: no vehicle clock is trusted."""

from __future__ import annotations

import logging
import queue
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from mavcore import _core
from mavcore.atomic import write_text_atomic
from mavcore.net import messages as msg
from mavcore.net.planner import PlannerMapPublisher
from mavcore.net.transport import NetConfig, Transport
from mavcore.net.wire import MessageType, WireError
from mavcore.slam.config import SlamConfig

log = logging.getLogger("mavcore.net.server")

MAP_FILE = "map.mavmap"
MAX_PAST_EPOCHS = 64  # the dead processes of a vehicle whose late candidates are known
STATUS_FILE = "status.yaml"


@dataclass
class VehicleStatus:
    tracker: int
    keyframes_received: int = 0
    duplicates: int = 0
    rejoins: int = 0  # new epochs: the vehicle process restarted under its name
    stale_dropped: int = 0  # candidates of an earlier epoch (a dead process) dropped
    alive: bool = False
    last_seen: float = 0.0
    stale_since: float | None = None


@dataclass
class ServerStats:
    refused_messages: int = 0
    out_of_order: int = 0
    batches: int = 0
    delivery_ms: list[float] = field(default_factory=list)  # vehicle send -> server receipt
    # Per batch with new keyframes: mapping, saving, publishing (ms).
    map_ms: list[float] = field(default_factory=list)
    save_ms: list[float] = field(default_factory=list)
    publish_ms: list[float] = field(default_factory=list)


class MapServer:
    """Run with :meth:`serve` (until ``stop`` is set). ``config``: the SLAM options
    (the vehicles must use the same mode and pyramid)."""

    def __init__(
        self,
        map_dir: str | Path,
        net: NetConfig,
        config: SlamConfig | None = None,
        planner_period_s: float = 1.0,
    ):
        self.dir = Path(map_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.config = config or SlamConfig()
        self.net = net
        self._lock = threading.RLock()  # the system, acks and vehicles
        self._inbox: queue.Queue[tuple[str, bytes, float]] = queue.Queue()
        self.system: Any = None
        self.acks: dict[str, int] = {}
        self.epochs: dict[str, int] = {}  # the epoch the acks of each vehicle count in
        self.past_epochs: dict[str, list[int]] = {}  # earlier ones, most recent last
        self.vehicles: dict[str, VehicleStatus] = {}
        self.update_seq = 0
        self.restarts = 0
        self.stats = ServerStats()
        self._published_images: set[int] = set()
        # The image streams of the keyframes received since the start, by (tracker,
        # timestamp): forwarded unchanged to the replicas (a compact keyframe's lossy
        # image is not compressed twice). After a restart the map's keyframes go losslessly.
        self._received: dict[tuple[int, float], msg.Packed] = {}
        self.planner_period_s = planner_period_s
        self.planner: PlannerMapPublisher | None = None
        self._load()
        self.transport: Transport | None = None

    # -- persistence -------------------------------------------------------------
    def _load(self) -> None:
        path = self.dir / MAP_FILE
        if not path.exists():
            return
        meta = yaml.safe_load(_core.SlamSystem.read_metadata(str(path)))
        self.config = SlamConfig.model_validate(meta["config"])
        self.system = _core.SlamSystem.load(str(path), self.config.to_core())
        self.acks = {str(k): int(v) for k, v in meta["acks"].items()}
        self.epochs = {str(k): int(v) for k, v in meta.get("epochs", {}).items()}
        self.past_epochs = {
            str(k): [int(e) for e in v] for k, v in meta.get("past_epochs", {}).items()
        }
        self.vehicles = {
            str(name): VehicleStatus(
                int(v["tracker"]), int(v["keyframes_received"]), rejoins=int(v.get("rejoins", 0))
            )
            for name, v in meta["vehicles"].items()
        }
        self.update_seq = int(meta["update_seq"])
        # A server killed before its first save left its count in status.yaml only.
        seen = read_status(self.dir).get("restarts", 0)
        self.restarts = max(int(meta.get("restarts", 0)), int(seen)) + 1
        log.info("continuing from %s: %d keyframes", path, len(self.system.keyframes()))

    def _save(self) -> None:
        meta = {
            "config": self.config.model_dump(mode="json"),
            "acks": self.acks,
            "epochs": self.epochs,
            "past_epochs": self.past_epochs,
            "vehicles": {
                n: {
                    "tracker": v.tracker,
                    "keyframes_received": v.keyframes_received,
                    "rejoins": v.rejoins,
                }
                for n, v in self.vehicles.items()
            },
            "update_seq": self.update_seq,
            "restarts": self.restarts,
        }
        self.system.save(str(self.dir / MAP_FILE), yaml.safe_dump(meta, sort_keys=False))

    def write_status(self) -> None:
        with self._lock:
            keyframes = len(self.system.keyframes()) if self.system is not None else 0
            points = len(self.system.points()[0]) if self.system is not None else 0
            status = {
                "map": {"keyframes": keyframes, "points": points, "update_seq": self.update_seq},
                "restarts": self.restarts,
                "refused_messages": self.stats.refused_messages,
                "out_of_order": self.stats.out_of_order,
                "timing_ms": {
                    name: _percentiles(values)
                    for name, values in (
                        ("delivery", self.stats.delivery_ms),
                        ("map", self.stats.map_ms),
                        ("save", self.stats.save_ms),
                        ("publish", self.stats.publish_ms),
                    )
                },
                "planner_maps": self._planner_status(),
                "vehicles": {
                    n: {
                        "tracker": v.tracker,
                        "keyframes_received": v.keyframes_received,
                        "last_acknowledged": self.acks.get(n, 0),
                        "duplicates": v.duplicates,
                        "rejoins": v.rejoins,
                        "stale_dropped": v.stale_dropped,
                        "alive": v.alive,
                        "last_seen": v.last_seen,
                        "stale_since": v.stale_since,
                    }
                    for n, v in self.vehicles.items()
                },
            }
        write_text_atomic(self.dir / STATUS_FILE, yaml.safe_dump(status, sort_keys=False))

    def _planner_status(self) -> dict[str, Any]:
        p = self.planner
        if p is None:
            return {"seq": None, "keyframes": 0, "build_ms": _percentiles([])}
        return {"seq": p.seq, "keyframes": p.keyframes, "build_ms": _percentiles(p.build_ms)}

    def _planner_export(self) -> tuple[int, dict[str, Any]]:
        """(map version, the map with every keyframe's image and depth) for the
        planner maps."""
        with self._lock:
            if self.system is None:
                return self.update_seq, _empty_state()
            return self.update_seq, _core.export_map_state(self.system, lambda kf: True)

    # -- vehicles ---------------------------------------------------------------
    def _vehicle(self, name: str) -> VehicleStatus:
        if name not in self.vehicles:
            self.vehicles[name] = VehicleStatus(tracker=len(self.vehicles))
        v = self.vehicles[name]
        v.last_seen = time.time()
        return v

    def _on_alive(self, key: str, alive: bool) -> None:
        try:
            name = msg.vehicle_of(key)
        except WireError:
            return
        with self._lock:
            v = self._vehicle(name)
            v.alive = alive
            v.stale_since = None if alive else time.time()
        log.info("vehicle %s %s", name, "alive" if alive else "stale")
        self.write_status()

    # -- map messages -----------------------------------------------------------
    def _map_message(self, kind: MessageType, all_images: bool, **meta: Any) -> bytes:
        """The map with the images of the keyframes not yet published (all of them for
        a snapshot); the caller holds the lock."""
        header = {
            "seq": self.update_seq,
            "acks": dict(self.acks),
            "epochs": dict(self.epochs),
            "sent": time.time(),
            **meta,
        }
        if self.system is None:
            state: dict[str, Any] = _empty_state()
        else:
            published = self._published_images

            def with_image(kf: int) -> bool:
                return all_images or kf not in published

            state = _core.export_map_state(self.system, with_image)
            if not all_images:
                published.update(int(i) for i in state["kf_id"])
        keys = zip(state["kf_id"], state["kf_tracker"], state["kf_timestamp"])
        ids = {(int(tr), float(ts)): int(kf) for kf, tr, ts in keys}
        for key in [k for k in self._received if k not in ids]:  # culled keyframes
            del self._received[key]
        received = {ids[k]: parts for k, parts in self._received.items()}
        return msg.encode_map(kind, header, state, received)

    def _keep_streams(self, tracker: int, meta: dict[str, Any], candidate: dict[str, Any]) -> None:
        self._received[(tracker, float(candidate["timestamp"]))] = meta["packed"]

    def _snapshot(self, key: str, payload: bytes | None) -> bytes:
        with self._lock:
            return self._map_message(MessageType.SNAPSHOT, True)

    def _initialize(self, key: str, payload: bytes | None) -> bytes:
        """Starts the map from a vehicle's first frame unless a map exists; replies
        with the map (keyframe_id -1: not started, the vehicle relocalizes in it)."""
        if payload is None:
            raise WireError("init query without a keyframe")
        meta, candidate = msg.decode_keyframe(payload)
        with self._lock:
            v = self._vehicle(meta["vehicle"])
            self._enter_epoch(meta["vehicle"], v, meta["epoch"])
            keyframe = -1
            if self.system is None:
                fx, fy, cx, cy, width, height = (float(x) for x in candidate["camera"])
                camera = _core.Intrinsics(fx, fy, cx, cy, int(width), int(height))
                system = _core.SlamSystem(camera, self.config.to_core())
                keyframe = _core.initialize_from_candidate(system, candidate, v.tracker)
                if keyframe >= 0:
                    self._keep_streams(v.tracker, meta, candidate)
                    self.system = system
                    v.keyframes_received += 1
                    self.update_seq += 1
                    self._save()
                    self._publish()
            return self._map_message(MessageType.SNAPSHOT, True, keyframe_id=keyframe)

    def _publish(self, changed: bool = True) -> None:
        if self.transport is not None:
            self._map_pub.put(self._map_message(MessageType.MAP_UPDATE, False))
        if changed and self.planner is not None:
            self.planner.changed()

    def _enter_epoch(self, name: str, v: VehicleStatus, epoch: int) -> bool:
        """False for a candidate of an epoch the vehicle had before (a dead process);
        an epoch never seen (the vehicle restarted) starts its numbering again at 1."""
        current = self.epochs.get(name)
        if epoch == current:
            return True
        past = self.past_epochs.setdefault(name, [])
        if epoch in past:
            v.stale_dropped += 1
            return False
        if current is not None:
            past.append(current)
            del past[:-MAX_PAST_EPOCHS]
            v.rejoins += 1
            log.info("vehicle %s restarted (epoch %d): rejoins", name, epoch)
        self.epochs[name] = epoch
        self.acks[name] = 0
        return True

    def _on_keyframe(self, key: str, payload: bytes) -> None:
        self._inbox.put((key, payload, time.time()))

    def process_batch(self, timeout: float = 0.1) -> int:
        """Inserts the waiting keyframes, saves, publishes; returns how many were new."""
        try:
            first = self._inbox.get(timeout=timeout)
        except queue.Empty:
            return 0
        batch = [first]
        while True:
            try:
                batch.append(self._inbox.get_nowait())
            except queue.Empty:
                break
        inserted = 0
        with self._lock:
            start = time.perf_counter()
            for key, payload, received in batch:
                try:
                    meta, candidate = msg.decode_keyframe(payload)
                    if msg.vehicle_of(key) != meta["vehicle"]:
                        raise WireError(f"vehicle {meta['vehicle']!r} sent on {key}")
                except WireError as exc:
                    self.stats.refused_messages += 1
                    log.warning("refused a keyframe message on %s: %s", key, exc)
                    continue
                name, seq = meta["vehicle"], meta["seq"]
                v = self._vehicle(name)
                if not self._enter_epoch(name, v, meta["epoch"]):
                    continue
                last = self.acks.get(name, 0)
                if seq <= last:
                    v.duplicates += 1  # resent before our ack arrived: acknowledged again
                    continue
                if seq != last + 1 or self.system is None:
                    self.stats.out_of_order += 1  # resent later, in order
                    continue
                try:
                    _core.submit_candidate(self.system, candidate, v.tracker)
                except ValueError as exc:
                    self.stats.refused_messages += 1
                    log.warning("refused keyframe %d of %s: %s", seq, name, exc)
                    continue
                self._keep_streams(v.tracker, meta, candidate)
                self.acks[name] = seq
                v.keyframes_received += 1
                inserted += 1
                sent = meta.get("sent")
                if isinstance(sent, float):
                    self.stats.delivery_ms.append(1000.0 * (received - sent))
            if self.system is not None:
                self.system.wait_for_mapper()
                mapped = time.perf_counter()
                if inserted:
                    self.update_seq += 1
                    self._save()
                saved = time.perf_counter()
                # Published after duplicates too: the vehicle's resend gets its ack.
                self._publish(changed=inserted > 0)
                if inserted:
                    self.stats.map_ms.append(1000.0 * (mapped - start))
                    self.stats.save_ms.append(1000.0 * (saved - mapped))
                    self.stats.publish_ms.append(1000.0 * (time.perf_counter() - saved))
            self.stats.batches += 1
        self.write_status()
        return inserted

    def serve(self, stop: threading.Event) -> None:
        """Until ``stop`` is set: receive, map, save, publish."""
        self.transport = Transport(self.net)
        try:
            t = self.transport
            self._map_pub = t.publisher(msg.MAP_KEY, cache=1)
            t.subscribe(f"{msg.PREFIX}/vehicle/*/keyframe", self._on_keyframe)
            t.queryable(msg.SNAPSHOT_KEY, self._snapshot)
            t.queryable(msg.INIT_KEY, self._initialize)
            t.watch(msg.VEHICLE_ALIVE, self._on_alive)
            t.token(msg.SERVER_ALIVE_KEY)
            self.planner = PlannerMapPublisher(
                t, self._planner_export, period_s=self.planner_period_s
            )
            with self._lock:
                self._publish()
            self.write_status()
            last_status = time.monotonic()
            while not stop.is_set():
                self.process_batch(timeout=0.1)
                if time.monotonic() - last_status > 1.0:
                    self.write_status()
                    last_status = time.monotonic()
        finally:
            if self.planner is not None:
                self.planner.close()
            self.transport.close()
            self.transport = None
            with self._lock:
                if self.system is not None:
                    self.system.wait_for_mapper()
            self.write_status()


def read_status(map_dir: Path) -> dict[str, Any]:
    """The server's ``status.yaml`` in ``map_dir`` (empty when missing or unreadable)."""
    try:
        status = yaml.safe_load((map_dir / STATUS_FILE).read_text())
    except (OSError, yaml.YAMLError):
        return {}
    return status if isinstance(status, dict) else {}


def _percentiles(values: list[float]) -> dict[str, float | None]:
    if not values:
        return {"p50": None, "p99": None, "n": 0}
    a = np.asarray(values)
    return {
        "p50": round(float(np.percentile(a, 50)), 2),
        "p99": round(float(np.percentile(a, 99)), 2),
        "n": len(a),
    }


def _empty_state() -> dict[str, Any]:
    z = np.zeros
    return {
        "next_keyframe_id": 0,
        "next_point_id": 0,
        "kf_id": z(0, np.int32),
        "kf_tracker": z(0, np.int32),
        "kf_camera": z((0, 6)),
        "kf_pose": z((0, 4, 4)),
        "kf_mean_depth": z(0),
        "kf_timestamp": z(0),
        "pt_id": z(0, np.int32),
        "pt_position": z((0, 3)),
        "pt_source": z((0, 2), np.int32),
        "pt_source_uv": z((0, 2)),
        "pt_flags": z((0, 3), np.int32),
        "pt_num_obs": z(0, np.int32),
        "obs_keyframe": z(0, np.int32),
        "obs_level": z(0, np.int32),
        "obs_uv": z((0, 2)),
        "obs_depth": z(0),
    }
