"""The distributed map on loopback (mavcore serve + vehicle processes): per vehicle
count, uplink bytes/s per vehicle at the sequence's frame rate, keyframe delivery
(send -> server receipt) and acknowledgement (send -> map with it applied on the
vehicle) latency p50/p99, tracker frames/s against in-process, ATE against the
in-process cooperative run; a fault run with the server killed (SIGKILL) and
restarted N times; vehicle faults (a vehicle SIGKILLed and restarted under its name,
its link cut for seconds through a relay, N times); a decoder fuzz of mutated
keyframe and map messages.

    .venv/bin/python benchmarks/distributed_bench.py [--frames 150] [--vehicles 1 2 4]
        [--restarts 10] [--link-drops 3] [--fuzz 10000] [--out DIR]
        [--keyframe-codec compact|lossless]

The vehicles fly one generated sequence (preset xyz, Kinect-like noise, 30 Hz), vehicle
k from frame k * frames / (2 * vehicles) on; they track as fast as they can (not
paced), so frames/s compares tracking throughput and bytes/s is per second of
sequence time (what a 30 Hz camera would send). fps_tracking is frames per second of
wall time in the tracking call, which on a shared machine includes waiting for a core
(here the server and the other vehicles compete for 2 cores); fps_cpu is frames per
CPU-second of the tracker itself (its thread's CPU in the tracking call), against the
same in process; fps_step_cpu is per CPU-second of the vehicle's whole step on the
tracking thread (tracking, the Python call, the pose message; keyframes are encoded on
the uplink thread)."""

from __future__ import annotations

import argparse
import shutil
import signal
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from distributed_harness import (  # noqa: E402
    LinkRelay,
    Processes,
    free_port,
    read_yaml,
    serve_args,
    sub_sequence,
    vehicle_args,
    wait_until,
)


def sequence(frames: int) -> Path:
    from mavcore.paths import cache_dir
    from mavcore.synth import generate_sequence

    folder = cache_dir() / "distributed_bench" / f"xyz-{frames}"
    if not (folder / "rgb.txt").exists():
        print(f"rendering {frames} frames into {folder} (once)")
        generate_sequence(
            "xyz", folder, seed=1, n_frames=frames, fps=30.0, first_frame_s=3.0, overwrite=True
        )
    return folder


def vehicle_sequences(seq: Path, vehicles: int, frames: int, work: Path) -> list[Path]:
    step = frames // (2 * vehicles)
    return [seq] + [
        sub_sequence(seq, work / f"from{k * step}", k * step) for k in range(1, vehicles)
    ]


def in_process(seqs: list[Path]) -> list[dict[str, Any]]:
    from mavcore.io.sequence import open_sequence
    from mavcore.slam.config import SlamConfig
    from mavcore.slam.report import write_outputs
    from mavcore.slam.run import run_slam, run_slam_vehicles

    opened = [open_sequence(s) for s in seqs]
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        if len(seqs) == 1:
            runs = [run_slam(opened[0], SlamConfig(), progress=False)]
        else:
            runs = run_slam_vehicles(opened, SlamConfig(), progress=False).runs
        for i, (run, seq) in enumerate(zip(runs, opened)):
            m = write_outputs(run, seq, Path(tmp) / str(i))
            # Interleaved in one thread: a vehicle's own rate is its frames over the
            # time spent tracking them.
            fps = len(run.estimates) / (run.tracking_ms().sum() / 1000.0)
            cpu_s = sum(e.timings["cpu_ms"] for e in run.estimates) / 1000.0
            out.append(
                {"ate_rmse_m": m["ate_rmse_m"], "fps": fps, "fps_cpu": len(run.estimates) / cpu_s}
            )
    return out


#: Every run's configuration: the threaded mapper (main adds the keyframe codec).
BASE_CONFIG = "mapper:\n  synchronous: false\n"


def distributed(seqs: list[Path], work: Path, config: Path) -> dict[str, Any]:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    work.mkdir(parents=True, exist_ok=True)
    procs = Processes(work)
    map_dir = work / "map"
    try:
        procs.start("server", *serve_args(endpoint, map_dir, config))
        assert wait_until(lambda: (map_dir / "status.yaml").exists(), 30)
        vehicles = []
        for k, seq in enumerate(seqs):
            vehicles.append(
                procs.start(
                    f"uav{k + 1}",
                    *vehicle_args(seq, endpoint, f"uav{k + 1}", work / f"v{k + 1}", config),
                )
            )
            if k == 0:  # the first vehicle starts the map
                assert wait_until(
                    lambda: read_yaml(map_dir / "status.yaml").get("map", {}).get("keyframes"), 60
                )
        for p in vehicles:
            p.wait(timeout=900)
            assert p.returncode == 0, procs.log(p)[-2000:]
        status = read_yaml(map_dir / "status.yaml")
    finally:
        procs.stop_all()
    from mavcore.io.sequence import open_sequence

    rows = []
    for k, seq in enumerate(seqs):
        m = read_yaml(work / f"v{k + 1}" / "metrics.yaml")
        duration = float(np.ptp(open_sequence(seq).timestamps))
        timings = np.genfromtxt(work / f"v{k + 1}" / "timings.csv", delimiter=",", names=True)
        rows.append(
            {
                **m,
                "fps_tracking": len(timings) / (timings["total_ms"].sum() / 1000.0),
                "fps_tracking_cpu": len(timings) / (timings["cpu_ms"].sum() / 1000.0),
                "fps_step_cpu": len(timings) / (timings["vehicle_cpu_ms"].sum() / 1000.0),
                "duration_s": duration,
                "uplink_Bps": m["uplink_bytes"] / duration,
                "downlink_Bps": m["downlink_bytes"] / duration,
            }
        )
    return {"vehicles": rows, "status": status}


def throughput(frames: int, counts: list[int], work: Path) -> list[dict[str, Any]]:
    seq = sequence(frames)
    work.mkdir(parents=True, exist_ok=True)
    config = work / "config.yaml"
    config.write_text(BASE_CONFIG)
    table = []
    for n in counts:
        seqs = vehicle_sequences(seq, n, frames, work / f"seq{n}")
        local = in_process(seqs)
        run = distributed(seqs, work / f"run{n}", config)
        timing = run["status"].get("timing_ms", {})
        for k, (remote, ref) in enumerate(zip(run["vehicles"], local)):
            table.append(
                {
                    "vehicles": n,
                    "vehicle": k + 1,
                    "uplink_kB_s": remote["uplink_Bps"] / 1000,
                    "downlink_kB_s": remote["downlink_Bps"] / 1000,
                    "kf_sent": remote["keyframes_sent"],
                    "kf_acked": remote["keyframes_acknowledged"],
                    "kf_resent": remote["keyframes_resent"],
                    # Mean bytes per keyframe message by part (kB), pose messages (kB/s).
                    **{
                        f"kf_{part}_kB": n / 1000 / max(1, remote["keyframe_bytes"]["messages"])
                        for part, n in remote["keyframe_bytes"].items()
                        if part != "messages"
                    },
                    "pose_kB_s": remote.get("pose_bytes", 0) / remote["duration_s"] / 1000,
                    "delivery_p50_ms": timing.get("delivery", {}).get("p50"),
                    "delivery_p99_ms": timing.get("delivery", {}).get("p99"),
                    "ack_p50_ms": remote["keyframe_ack_ms_p50"],
                    "ack_p99_ms": remote["keyframe_ack_ms_p99"],
                    "fps_wall": remote["frames_per_second"],
                    "fps_tracking": remote["fps_tracking"],
                    "fps_tracking_in_process": ref["fps"],
                    "fps_cpu": remote["fps_tracking_cpu"],
                    "fps_cpu_in_process": ref["fps_cpu"],
                    "fps_step_cpu": remote["fps_step_cpu"],
                    "ate_m": remote["ate_rmse_m"],
                    "ate_in_process_m": ref["ate_rmse_m"],
                }
            )
        table[-1]["server_map_save_publish_p50_ms"] = "/".join(
            str(timing.get(k, {}).get("p50")) for k in ("map", "save", "publish")
        )
    return table


def fault_rig(
    frames: int, work: Path, extra_config: str = ""
) -> tuple[Path, Path, str, Processes, Path, Path]:
    """What every fault run starts from: the sequence, a config with the threaded mapper
    (plus ``extra_config``), a free loopback endpoint, the process set, the server's map
    folder and its status.yaml."""
    seq = sequence(frames)
    work.mkdir(parents=True, exist_ok=True)
    config = work / "config.yaml"
    config.write_text(BASE_CONFIG + extra_config)
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    map_dir = work / "map"
    return seq, config, endpoint, Processes(work), map_dir, map_dir / "status.yaml"


def fault_run(frames: int, restarts: int, work: Path, fault_fps: float) -> dict[str, Any]:
    """One vehicle; the server is SIGKILLed every ~2 s and restarted at once."""
    seq, config, endpoint, procs, map_dir, status = fault_rig(frames, work)
    back_s = []
    try:
        server = procs.start("server", *serve_args(endpoint, map_dir, config))
        assert wait_until(status.exists, 30)
        # Fed slowly (fault_fps) so that the run outlasts the kills and restarts.
        args = [*vehicle_args(seq, endpoint, "uav1", work / "v1", config), "--fps", str(fault_fps)]
        vehicle = procs.start("uav1", *args)
        assert wait_until(lambda: read_yaml(status).get("map", {}).get("keyframes"), 60)
        kills = 0
        while kills < restarts and vehicle.poll() is None:
            time.sleep(2.0)
            server.send_signal(signal.SIGKILL)
            server.wait(timeout=10)
            kills += 1
            before = read_yaml(status).get("restarts", 0)
            t = time.monotonic()
            server = procs.start("server", *serve_args(endpoint, map_dir, config))
            wait_until(lambda b=before: read_yaml(status).get("restarts", 0) > b, 30)
            back_s.append(time.monotonic() - t)
        vehicle.wait(timeout=900)
        assert vehicle.returncode == 0, procs.log(vehicle)[-2000:]
        server.send_signal(signal.SIGTERM)
        server.wait(timeout=30)
    finally:
        procs.stop_all()
    m = read_yaml(work / "v1" / "metrics.yaml")
    s = read_yaml(status)
    received = s["vehicles"]["uav1"]["keyframes_received"]
    from mavcore import _core
    from mavcore.slam.config import SlamConfig

    system = _core.SlamSystem.load(str(map_dir / "map.mavmap"), SlamConfig().to_core())
    stamps = [k["timestamp"] for k in system.keyframes()]
    return {
        "server_kills": kills,
        "frames": m["frames"],
        "tracked": m["tracked"],
        "keyframes_sent": m["keyframes_sent"],
        "keyframes_acknowledged": m["keyframes_acknowledged"],
        "keyframes_resent": m["keyframes_resent"],
        "keyframes_received_by_server": received,
        "lost": m["keyframes_sent"] - received,
        "duplicated_in_map": len(stamps) - len(set(stamps)),
        "duplicates_dropped": s["vehicles"]["uav1"]["duplicates"],
        "server_up_again_s_max": round(max(back_s), 2) if back_s else None,
    }


def _uav1(status: Path) -> dict[str, Any]:
    return dict(read_yaml(status).get("vehicles", {}).get("uav1", {}))


def _map_duplicates(map_dir: Path) -> int:
    from mavcore import _core
    from mavcore.slam.config import SlamConfig

    system = _core.SlamSystem.load(str(map_dir / "map.mavmap"), SlamConfig().to_core())
    stamps = [k["timestamp"] for k in system.keyframes()]
    return len(stamps) - len(set(stamps))


def vehicle_kill_run(frames: int, work: Path, fps: float) -> dict[str, Any]:
    """uav1 flies the first half at ``fps``, is SIGKILLed after 2 keyframes, then
    restarted under its name on the second half (it relocalizes in the server's map)."""
    seq, config, endpoint, procs, map_dir, status = fault_rig(frames, work)
    try:
        server = procs.start("server", *serve_args(endpoint, map_dir, config))
        assert wait_until(status.exists, 30)
        args = vehicle_args(seq, endpoint, "uav1", work / "v1", config)
        first = procs.start("uav1", *args, "-n", str(frames // 2), "--fps", str(fps))
        assert wait_until(lambda: read_yaml(status).get("map", {}).get("keyframes", 0) >= 2, 60)
        assert wait_until(lambda: bool(_uav1(status).get("alive")), 10)
        assert first.poll() is None, "the vehicle finished before it was killed"
        killed = time.time()
        first.kill()
        assert wait_until(lambda: not _uav1(status).get("alive"), 5, poll=0.005)
        stale_s = _uav1(status)["stale_since"] - killed
        time.sleep(0.5)
        received_before = _uav1(status)["keyframes_received"]
        later = sub_sequence(seq, work / "later", frames // 2 + 5)
        again = procs.start(
            "uav1-again", *vehicle_args(later, endpoint, "uav1", work / "v2", config)
        )
        again.wait(timeout=900)
        assert again.returncode == 0, procs.log(again)[-2000:]
        server.send_signal(signal.SIGTERM)
        server.wait(timeout=30)
    finally:
        procs.stop_all()
    m = read_yaml(work / "v2" / "metrics.yaml")
    s = _uav1(status)
    return {
        "stale_after_kill_s": round(stale_s, 3),
        "restarted_first_pose_frame": m["first_pose_frame"],
        "restarted_tracked": m["tracked_fraction"],
        "restarted_kf_sent": m["keyframes_sent"],
        "restarted_kf_acked": m["keyframes_acknowledged"],
        "lost": received_before + m["keyframes_sent"] - s["keyframes_received"],
        "duplicated_in_map": _map_duplicates(map_dir),
        "dead_process_kf_dropped": s["stale_dropped"],
        "rejoins": s["rejoins"],
    }


def link_drop_run(
    frames: int, drops: int, outage_s: float, work: Path, fps: float, lease_ms: int = 800
) -> dict[str, Any]:
    """uav1 reaches the server through a LinkRelay cut ``drops`` times for
    ``outage_s`` each (every ~outage_s + 3 s) while it flies ``frames`` at ``fps``;
    ``lease_ms``: the Zenoh lease of both ends (a silent link is dropped after it)."""
    seq, config, endpoint, procs, map_dir, status = fault_rig(
        frames, work, f"net:\n  lease_ms: {lease_ms}\n"
    )
    relay = LinkRelay(int(endpoint.rsplit(":", 1)[1]))
    stale_s, back_s = [], []
    try:
        server = procs.start("server", *serve_args(endpoint, map_dir, config))
        assert wait_until(status.exists, 30)
        args = vehicle_args(seq, relay.endpoint, "uav1", work / "v1", config)
        vehicle = procs.start("uav1", *args, "--fps", str(fps))
        assert wait_until(lambda: read_yaml(status).get("map", {}).get("keyframes", 0) >= 2, 60)
        done = 0
        while done < drops and vehicle.poll() is None:
            assert wait_until(lambda: bool(_uav1(status).get("alive")), 30)
            time.sleep(2.0)
            cut = time.monotonic()
            relay.down()
            if wait_until(lambda: not _uav1(status).get("alive"), outage_s, poll=0.005):
                stale_s.append(time.monotonic() - cut)
            time.sleep(max(0.0, outage_s - (time.monotonic() - cut)))
            relay.up()
            up = time.monotonic()
            if wait_until(lambda: bool(_uav1(status).get("alive")), 30, poll=0.005):
                back_s.append(time.monotonic() - up)
            done += 1
        vehicle.wait(timeout=900)
        assert vehicle.returncode == 0, procs.log(vehicle)[-2000:]
        server.send_signal(signal.SIGTERM)
        server.wait(timeout=30)
    finally:
        relay.close()
        procs.stop_all()
    m = read_yaml(work / "v1" / "metrics.yaml")
    s = _uav1(status)
    timings = np.genfromtxt(work / "v1" / "timings.csv", delimiter=",", names=True)
    return {
        "link_drops": done,
        "outage_s": outage_s,
        "lease_ms": lease_ms,
        "stale_after_cut_s_max": round(max(stale_s), 3) if stale_s else None,
        "stale_detected": len(stale_s),
        "alive_after_restore_s_max": round(max(back_s), 3) if back_s else None,
        "frames": m["frames"],
        "tracked": m["tracked_fraction"],
        # Frame 0 waits for the map start (a query); the others must not wait on the link.
        "frame_ms_max_after_first": round(float(timings["total_ms"][1:].max()), 1),
        "kf_sent": m["keyframes_sent"],
        "kf_acked": m["keyframes_acknowledged"],
        "kf_resent": m["keyframes_resent"],
        "lost": m["keyframes_sent"] - s["keyframes_received"],
        "duplicated_in_map": _map_duplicates(map_dir),
        "duplicates_dropped": s["duplicates"],
        "relay_connections": relay.connections,
    }


def planner_builder(camera: Any) -> Any:
    """The planner maps of one frame of a wall 1.5 m ahead (a seed of the fuzz)."""
    from mavcore.mapping.builder import MapBuilder

    builder = MapBuilder(camera)
    builder.add_frame(np.full((camera.height, camera.width), 1.5, np.float32), np.eye(4), 0.0)
    return builder


def fuzz(n: int) -> dict[str, Any]:
    """Mutated keyframe (both codecs), map (with PNG and forwarded WebP images) and
    planner-map messages through the decoders and the C++ checks (the planner maps'
    OctoMap and cube-map file loaders too)."""
    from mavcore import _core
    from mavcore.camera import PinholeCamera
    from mavcore.net import messages as msg
    from mavcore.net.planner import decode_planner_maps, encode_planner_maps
    from mavcore.net.server import _empty_state
    from mavcore.net.wire import WireError
    from mavcore.slam.config import SlamConfig

    rng = np.random.default_rng(0)
    camera = PinholeCamera.preset("ros_default").scaled(0.25)
    h, w = camera.height, camera.width
    candidate = {
        "tracker": 0, "use_depth": True, "reference_keyframe": -1, "timestamp": 1.0,
        "camera": np.array([camera.fx, camera.fy, camera.cx, camera.cy, w, h], float),
        "T_world_cam": np.eye(4), "reference_T_world_kf": np.eye(4),
        "image": rng.integers(0, 255, (h, w), dtype=np.uint8),
        "depth": np.full((h, w), 1.5, np.float32),
        "match_points": np.zeros(0, np.int32), "match_levels": np.zeros(0, np.int32),
        "match_uv": np.zeros((0, 2)), "match_depth": np.zeros(0),
        "searches": np.zeros((0, 3), np.int32),
    }  # fmt: skip
    options = SlamConfig().to_core()
    compact = msg.encode_keyframe(
        "uav1", 1, candidate, 5000.0, codec="compact", corner_options=options.tracker.corners
    )
    kf_meta, kf_fields = msg.decode_keyframe(compact)
    forwarded = dict(_empty_state(), image_4=kf_fields["image"], depth_4=kf_fields["depth"])
    update = {"seq": 1, "acks": {}}
    seeds = [
        ("keyframe", msg.encode_keyframe("uav1", 1, candidate)),
        ("keyframe", compact),
        ("map", msg.encode_map(msg.MessageType.MAP_UPDATE, update, _empty_state())),
        (
            "map",
            msg.encode_map(msg.MessageType.MAP_UPDATE, update, forwarded, {4: kf_meta["packed"]}),
        ),
        ("planner", encode_planner_maps(planner_builder(camera), 1, 1, np.zeros((1, 3)))),
    ]
    intr = _core.Intrinsics(camera.fx, camera.fy, camera.cx, camera.cy, w, h)
    tracker = _core.VehicleTracker(intr, options)
    system = _core.SlamSystem(intr, options)
    outcome = {"inputs": 0, "accepted": 0, "refused": 0, "other_errors": 0}
    for i in range(n):
        kind, seed = seeds[i % len(seeds)]
        data = bytearray(seed)
        # Half of the inputs are mutated in the header, meta and array headers only
        # (the first 2 kB), so that many reach the C++ checks behind the decoder.
        span = 2048 if i % 4 < 2 else len(data)
        for _ in range(int(rng.integers(1, 4))):
            op = rng.integers(0, 3)
            if op == 0 and data:
                data[int(rng.integers(0, min(span, len(data))))] = int(rng.integers(0, 256))
            elif op == 1:
                data = data[: int(rng.integers(0, len(data) + 1))]
            else:
                pos = int(rng.integers(0, len(data) + 1))
                data[pos:pos] = rng.integers(
                    0, 256, int(rng.integers(1, 16)), dtype=np.uint8
                ).tobytes()
        outcome["inputs"] += 1
        try:
            if kind == "keyframe":
                _, fields = msg.decode_keyframe(bytes(data))
                _core.submit_candidate(system, fields, 0)
            elif kind == "planner":  # the OctoMap and cube-map loaders behind it
                decode_planner_maps(bytes(data))
            else:
                _, fields = msg.decode_map(bytes(data))
                tracker.apply(fields)
            outcome["accepted"] += 1
        except (WireError, ValueError, TypeError):
            outcome["refused"] += 1
        except Exception as exc:  # noqa: BLE001 - counted: a bug
            outcome["other_errors"] += 1
            print(f"input {i}: {type(exc).__name__}: {exc}")
    system.wait_for_mapper()
    return outcome


def markdown(title: str, rows: list[dict[str, Any]]) -> str:
    header = list(rows[0])
    for r in rows[1:]:
        header += [k for k in r if k not in header]

    def cell(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:.4g}"
        return "" if v is None else str(v)

    lines = [f"### {title}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(r.get(k)) for k in header) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument("--vehicles", type=int, nargs="*", default=[1, 2])
    ap.add_argument("--restarts", type=int, default=10)
    ap.add_argument("--fault-frames", type=int, default=150)
    ap.add_argument("--fault-fps", type=float, default=1.0, help="frame rate of the fault run")
    ap.add_argument("--link-drops", type=int, default=3, help="link cuts in the vehicle run")
    ap.add_argument("--outage", type=float, default=3.0, help="seconds each link cut lasts")
    ap.add_argument("--lease-ms", type=int, default=800, help="Zenoh lease of the link run")
    ap.add_argument("--vehicle-faults-fps", type=float, default=6.0)
    ap.add_argument("--fuzz", type=int, default=10000)
    ap.add_argument("--out", type=Path, default=None, help="also write the tables here (md)")
    ap.add_argument("--keyframe-codec", choices=["compact", "lossless"], default="compact")
    args = ap.parse_args()
    global BASE_CONFIG
    BASE_CONFIG += f"net:\n  keyframe_codec: {args.keyframe_codec}\n"
    work = Path(tempfile.mkdtemp(prefix="distributed-bench-"))
    parts = []
    try:
        if args.fuzz:
            parts.append(markdown("Decoder fuzz", [fuzz(args.fuzz)]))
            print(parts[-1])
        if args.vehicles:
            parts.append(
                markdown("Throughput", throughput(args.frames, args.vehicles, work / "throughput"))
            )
            print(parts[-1])
        if args.restarts:
            parts.append(
                markdown(
                    f"Fault run ({args.restarts} server kills)",
                    [fault_run(args.fault_frames, args.restarts, work / "faults", args.fault_fps)],
                )
            )
            print(parts[-1])
        if args.link_drops:
            f, fps = args.fault_frames, args.vehicle_faults_fps
            kill = vehicle_kill_run(f, work / "vehicle-kill", fps)
            parts.append(markdown("Vehicle SIGKILLed and restarted under its name", [kill]))
            print(parts[-1])
            drop = link_drop_run(f, args.link_drops, args.outage, work / "link", fps, args.lease_ms)
            parts.append(markdown(f"Link cut {args.link_drops} times (relay)", [drop]))
            print(parts[-1])
    finally:
        shutil.rmtree(work, ignore_errors=True)
    if args.out is not None:
        args.out.write_text("\n".join(parts))


if __name__ == "__main__":
    main()
