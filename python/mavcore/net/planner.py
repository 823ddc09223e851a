"""The maps for planners from the map server (issue 13 item 1, thesis 3.3 / 3.5.3):
the dense cloud, the OctoMap occupancy and the cube map, built from the server's
keyframes (each keyframe's depth at its current, bundle-adjusted pose, in timestamp
order, as :func:`mavcore.mapping.build_from_sequences` builds them from frames).

The server rebuilds them in a thread of their own after the map changed (a BA moves
poses, so they are rebuilt from every keyframe, at most once per ``period_s``),
answers the queryable ``mavcore/slam/planner/maps`` with the latest and publishes a
small notice (map version, keyframes) on ``mavcore/slam/planner/changed`` each time;
a planner fetches the maps with :func:`fetch_planner_maps` or
:meth:`PlannerMapClient.fetch` when notified."""

from __future__ import annotations

import logging
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mavcore.camera import PinholeCamera
from mavcore.mapping.builder import MapBuilder
from mavcore.mapping.config import MappingConfig
from mavcore.mapping.cubes import CubeMap
from mavcore.mapping.occupancy import OccupancyMap
from mavcore.mapping.ply import write_ply
from mavcore.net import messages as msg
from mavcore.net.transport import NetConfig, Transport
from mavcore.net.wire import Message, MessageType, WireError, decode, encode, require

log = logging.getLogger("mavcore.net.planner")

#: The planner maps of a map server's keyframes carry at most this many bytes of files.
MAX_FILE_BYTES = 256 * 1024 * 1024


@dataclass
class PlannerMaps:
    """The server's maps for planners at map version ``seq`` (of ``keyframes``
    keyframes): occupancy octree, cube map, dense cloud (N, 3) float32 of the sampled
    keyframe depths, the sparse SLAM points (M, 3) and the keyframes' camera
    positions (K, 3), all in the map's world frame."""

    seq: int
    keyframes: int
    occupancy: OccupancyMap
    cubes: CubeMap
    dense: NDArray[np.float32]
    sparse: NDArray[np.float64]
    camera_positions: NDArray[np.float64]

    def write(self, out_dir: str | Path) -> dict[str, Path]:
        """occupancy.bt, cubes.txt, dense.ply and sparse.ply in ``out_dir``."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        return {
            "occupancy": self.occupancy.save(out / "occupancy.bt"),
            "cubes": self.cubes.save(out / "cubes.txt"),
            "dense": write_ply(out / "dense.ply", self.dense),
            "sparse": write_ply(out / "sparse.ply", self.sparse),
        }


def build_from_map_state(state: dict[str, Any], config: MappingConfig | None = None) -> MapBuilder:
    """The dense, occupancy and cube maps of an exported map state (keyframes with
    their depths: ``export_map_state`` with every image). Keyframes without a depth
    are left out; their camera comes with each keyframe (vehicles may differ)."""
    config = config or MappingConfig()
    builder: MapBuilder | None = None
    for i in np.argsort(state["kf_timestamp"], kind="stable"):
        kf = int(state["kf_id"][i])
        depth = state.get(f"depth_{kf}")
        if depth is None or depth.size == 0:
            continue
        fx, fy, cx, cy, width, height = (float(x) for x in state["kf_camera"][i])
        camera = PinholeCamera(fx, fy, cx, cy, int(width), int(height))
        if builder is None:
            builder = MapBuilder(camera, config)
        builder.add_frame(
            np.asarray(depth, np.float32),
            state["kf_pose"][i],
            float(state["kf_timestamp"][i]),
            camera=camera,
            vehicle=int(state["kf_tracker"][i]),
        )
    if builder is None:  # no keyframe yet: empty maps
        builder = MapBuilder(PinholeCamera(1.0, 1.0, 0.0, 0.0, 1, 1), config)
    return builder


def encode_planner_maps(
    builder: MapBuilder, seq: int, keyframes: int, sparse: NDArray[np.float64]
) -> bytes:
    """A PLANNER_MAPS message: the occupancy as OctoMap ``.bt`` bytes, the cube map as
    its ``cubes.txt`` bytes (both read back with their own checked loaders), the
    dense and sparse clouds and the camera positions as arrays."""
    with tempfile.TemporaryDirectory(prefix="mavcore-planner-") as tmp:
        bt = builder.occupancy.save(Path(tmp) / "occupancy.bt").read_bytes()
        cubes = builder.cubes.save(Path(tmp) / "cubes.txt").read_bytes()
    meta = {"seq": seq, "keyframes": keyframes, "sent": time.time()}
    arrays: dict[str, NDArray[Any]] = {
        "occupancy_bt": np.frombuffer(bt, np.uint8),
        "cubes_txt": np.frombuffer(cubes, np.uint8),
        "dense": np.asarray(builder.dense.points, np.float32).reshape(-1, 3),
        "sparse": np.asarray(sparse, np.float64).reshape(-1, 3),
        "camera_positions": np.array(builder.camera_positions, np.float64).reshape(-1, 3),
    }
    return encode(Message(MessageType.PLANNER_MAPS, meta, arrays))


def decode_planner_maps(payload: bytes) -> PlannerMaps:
    """:class:`PlannerMaps` of a PLANNER_MAPS message; :class:`WireError` when
    invalid (the occupancy and cube files are checked by their loaders)."""
    m = decode(payload)
    require(m, MessageType.PLANNER_MAPS, "seq", "keyframes")
    if not all(isinstance(m.meta[k], int) and m.meta[k] >= 0 for k in ("seq", "keyframes")):
        raise WireError("seq and keyframes must be counts")
    shapes = {
        "dense": (np.float32, 2),
        "sparse": (np.float64, 2),
        "camera_positions": (np.float64, 2),
    }
    for name, (dtype, ndim) in shapes.items():
        a = m.arrays.get(name)
        if a is None or a.dtype != dtype or a.ndim != ndim or a.shape[1] != 3:
            raise WireError(f"planner maps: {name} is not an (N, 3) {np.dtype(dtype)} array")
    files = {}
    for name in ("occupancy_bt", "cubes_txt"):
        a = m.arrays.get(name)
        if a is None or a.dtype != np.uint8 or a.ndim != 1 or a.size > MAX_FILE_BYTES:
            raise WireError(f"planner maps: {name} missing or too large")
        files[name] = a.tobytes()
    with tempfile.TemporaryDirectory(prefix="mavcore-planner-") as tmp:
        bt, txt = Path(tmp) / "occupancy.bt", Path(tmp) / "cubes.txt"
        bt.write_bytes(files["occupancy_bt"])
        txt.write_bytes(files["cubes_txt"])
        try:
            occupancy, cubes = OccupancyMap.load(bt), CubeMap.load(txt)
        except ValueError as exc:  # DataFormatError
            raise WireError(f"planner maps: {exc}") from None
    return PlannerMaps(
        int(m.meta["seq"]),
        int(m.meta["keyframes"]),
        occupancy,
        cubes,
        np.array(m.arrays["dense"]),
        np.array(m.arrays["sparse"]),
        np.array(m.arrays["camera_positions"]),
    )


class PlannerMapPublisher:
    """The server side: a thread that rebuilds the planner maps when :meth:`changed`
    was called (at most once per ``period_s``) from ``export()`` = (map version,
    exported state with depths), keeps the encoded message for the queryable and
    publishes a notice. ``export`` runs under the server's lock; the build does not."""

    def __init__(
        self,
        transport: Transport,
        export: Callable[[], tuple[int, dict[str, Any]]],
        config: MappingConfig | None = None,
        period_s: float = 1.0,
    ):
        self._export = export
        self.config = config or MappingConfig()
        self.period_s = period_s
        self._dirty = threading.Event()
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._latest: bytes | None = None
        self.seq = -1
        self.keyframes = 0
        self.build_ms: list[float] = []
        self._notice = transport.publisher(msg.PLANNER_CHANGED_KEY, cache=1)
        transport.queryable(msg.PLANNER_MAPS_KEY, self._reply)
        self._thread = threading.Thread(target=self._work, name="planner-maps", daemon=True)
        self._thread.start()

    def changed(self) -> None:
        self._dirty.set()

    def close(self) -> None:
        self._stop.set()
        self._dirty.set()
        self._thread.join(timeout=30)

    def _reply(self, key: str, payload: bytes | None) -> bytes:
        with self._lock:
            if self._latest is None:
                raise RuntimeError("no planner maps yet (the map has not started)")
            return self._latest

    def build_now(self) -> None:
        start = time.perf_counter()
        seq, state = self._export()
        if seq == self.seq:  # flagged again by a change this build already saw
            return
        builder = build_from_map_state(state, self.config)
        blob = encode_planner_maps(builder, seq, len(state["kf_id"]), state["pt_position"])
        with self._lock:
            self._latest = blob
            self.seq, self.keyframes = seq, len(state["kf_id"])
            self.build_ms.append(1000.0 * (time.perf_counter() - start))
        notice = {"seq": seq, "keyframes": self.keyframes, "bytes": len(blob)}
        self._notice.put(encode(Message(MessageType.PLANNER_NOTICE, notice)))

    def _work(self) -> None:
        while not self._stop.is_set():
            self._dirty.wait()
            if self._stop.is_set():
                return
            self._dirty.clear()
            started = time.monotonic()
            try:
                self.build_now()
            except Exception:  # noqa: BLE001 - the server keeps mapping; logged
                log.exception("building the planner maps failed")
            self._stop.wait(max(0.0, self.period_s - (time.monotonic() - started)))


def decode_notice(payload: bytes) -> dict[str, int]:
    """(seq, keyframes, bytes) of a PLANNER_NOTICE message."""
    m = decode(payload)
    require(m, MessageType.PLANNER_NOTICE, "seq", "keyframes", "bytes")
    if not all(isinstance(m.meta[k], int) for k in ("seq", "keyframes", "bytes")):
        raise WireError("planner notice fields must be integers")
    return {k: int(m.meta[k]) for k in ("seq", "keyframes", "bytes")}


class PlannerMapClient:
    """A planner's link to the map server: :meth:`fetch` the current maps;
    ``on_change(notice)`` is called with each notice (map version, keyframes, bytes)."""

    def __init__(self, net: NetConfig, on_change: Callable[[dict[str, int]], None] | None = None):
        self.transport = Transport(net)
        if on_change is not None:

            def on_sample(key: str, payload: bytes) -> None:
                try:
                    on_change(decode_notice(payload))
                except WireError as exc:
                    log.warning("refused a planner notice: %s", exc)

            self.transport.subscribe(msg.PLANNER_CHANGED_KEY, on_sample, history=True)

    def fetch(self, timeout_s: float = 30.0) -> PlannerMaps:
        return decode_planner_maps(self.transport.query(msg.PLANNER_MAPS_KEY, timeout_s=timeout_s))

    def close(self) -> None:
        self.transport.close()

    def __enter__(self) -> PlannerMapClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def fetch_planner_maps(net: NetConfig, timeout_s: float = 30.0) -> PlannerMaps:
    """The map server's current planner maps (one query on a session of its own)."""
    with PlannerMapClient(net) as client:
        return client.fetch(timeout_s)
