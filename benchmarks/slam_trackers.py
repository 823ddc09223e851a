"""Tracker latency and mapper throughput with 1, 2 and 4 trackers in one map.

Each tracker is a vehicle flying its own sequence, in its own Python thread (the C++
tracking releases the GIL), all against the shared map, at the sequence's frame rate
(a tracker that falls behind does not wait). Prints per tracker count: the median and
p99 of every tracker's per-frame tracking time (the tracker's own total_ms), the
slowdown of the median against one tracker alone, and the keyframes the mapper took in
per second of run. The vehicles are generated two-vehicle flights (coop_b, 320x240, 15
Hz), repeated for 4.

Where a tracker's time goes, per frame (medians): its thread's CPU time, the time it
was runnable but waited for a core (run-queue wait, /proc/thread-self/schedstat) and
the rest, blocked (a lock of the shared map, the GIL, I/O): wall = CPU + run-queue +
blocked. Run-queue wait growing with the tracker count is CPU saturation of the
machine; blocked time growing is contention.

    .venv/bin/python benchmarks/slam_trackers.py [--frames 150] [--out table.md]
"""

from __future__ import annotations

import argparse
import os
import threading
import time
from pathlib import Path

import numpy as np


def _run_queue_wait_s() -> float:
    """This thread's total run-queue wait (s); 0 where /proc has no schedstat."""
    try:
        with open("/proc/thread-self/schedstat") as f:
            return int(f.read().split()[1]) * 1e-9
    except (OSError, IndexError, ValueError):
        return 0.0


def run(seqs, trackers: int, realtime: bool) -> dict:
    from mavcore.slam import Slam, SlamConfig

    chosen = [seqs[i % len(seqs)] for i in range(trackers)]
    slam = Slam(chosen[0].camera, SlamConfig(mode="rgbd"))
    ids = [0] + [slam.add_tracker(s.camera) for s in chosen[1:]]
    frames = [[s.load(i) for i in range(len(s))] for s in chosen]
    # The first vehicle starts the map before the others fly (they join by relocalization).
    t0, rgb0, depth0 = frames[0][0]
    assert slam.track(rgb0, depth0, t0, 0).ok
    slam.wait_for_mapper()
    cpu0 = os.times().user + os.times().system
    times: list[list[float]] = [[] for _ in chosen]
    # Per frame: (wall, thread CPU, run-queue wait) in ms around the track call.
    split: list[list[tuple[float, float, float]]] = [[] for _ in chosen]
    tracked = [0] * trackers
    start = time.perf_counter()

    def fly(k: int) -> None:
        period = 1.0 / 15.0
        for i, (t, rgb, depth) in enumerate(frames[k][1 if k == 0 else 0 :]):
            w0, c0, q0 = time.perf_counter(), time.thread_time(), _run_queue_wait_s()
            est = slam.track(rgb, depth, t, ids[k])
            w1, c1, q1 = time.perf_counter(), time.thread_time(), _run_queue_wait_s()
            split[k].append((1e3 * (w1 - w0), 1e3 * (c1 - c0), 1e3 * (q1 - q0)))
            times[k].append(est.timings["total_ms"])
            tracked[k] += est.ok
            if realtime:  # the camera's next frame arrives one period later
                wait = start + (i + 1) * period - time.perf_counter()
                if wait > 0:
                    time.sleep(wait)

    threads = [threading.Thread(target=fly, args=(k,)) for k in range(trackers)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    slam.wait_for_mapper()
    wall = time.perf_counter() - start
    ms = [np.array(t) for t in times]
    parts = np.concatenate([np.array(p) for p in split])  # every tracker's frames
    wall_ms, cpu_ms, queue_ms = parts[:, 0], parts[:, 1], parts[:, 2]
    return {
        "wall_ms": float(np.median(wall_ms)),
        "cpu_ms": float(np.median(cpu_ms)),
        "queue_ms": float(np.median(queue_ms)),
        "blocked_ms": float(np.median(np.maximum(wall_ms - cpu_ms - queue_ms, 0.0))),
        "cpu_load": float(os.times().user + os.times().system - cpu0) / wall,
        "trackers": trackers,
        "median_ms": [float(np.median(m)) for m in ms],
        "p99_ms": [float(np.percentile(m, 99)) for m in ms],
        "tracked": [f"{tracked[k]}/{len(times[k])}" for k in range(trackers)],
        "keyframes": len(slam.keyframes()),
        "keyframes_per_s": len(slam.keyframes()) / wall,
        "wall_s": wall,
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--frames", type=int, default=150, help="frames per vehicle")
    parser.add_argument("--data", type=Path, default=Path("bench-trackers-data"))
    parser.add_argument("--as-fast-as-possible", action="store_true", help="no frame pacing")
    parser.add_argument("--out", type=Path, help="also write the table (markdown) here")
    args = parser.parse_args()

    from mavcore.io.sequence import open_sequence
    from mavcore.report import TableData
    from mavcore.slam.cooperative import CooperativeSetup, generate_experiment
    from rich.console import Console

    folder = generate_experiment("coop_b", 0, args.data, CooperativeSetup(frames=args.frames))
    seqs = [open_sequence(folder / f"vehicle{v}") for v in (1, 2)]
    results = [run(seqs, n, not args.as_fast_as_possible) for n in (1, 2, 4)]
    alone = results[0]["median_ms"][0]
    rows = []
    for r in results:
        rows.append(
            {
                "trackers": r["trackers"],
                "median ms (per tracker)": " / ".join(f"{m:.1f}" for m in r["median_ms"]),
                "p99 ms (per tracker)": " / ".join(f"{m:.1f}" for m in r["p99_ms"]),
                "worst median / 1 tracker": max(r["median_ms"]) / alone,
                "call ms/frame": r["wall_ms"],
                "CPU ms/frame": r["cpu_ms"],
                "run-queue wait ms/frame": r["queue_ms"],
                "blocked ms/frame": r["blocked_ms"],
                "process CPU (cores)": r["cpu_load"],
                "tracked": " ".join(r["tracked"]),
                "keyframes": r["keyframes"],
                "mapper keyframes/s": r["keyframes_per_s"],
            }
        )
    table = TableData.from_dicts("trackers", "tracker latency with 1, 2, 4 trackers", rows, ".2f")
    Console().print(table.rich())
    print(f"load average during the runs: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    if args.out:
        args.out.write_text(table.markdown())


if __name__ == "__main__":
    main()
