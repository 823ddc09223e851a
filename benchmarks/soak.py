"""Soak: a long run of the SLAM and the maps. Is memory flat, is the map bounded when
the camera revisits the same place, does the speed hold, does anything throw?

A generated sequence (preset ``xyz``, Kinect noise) is played back and forth (frames
0..N-1, N-2..1, 0.. with increasing timestamps) for ``--frames`` frames through
:class:`mavcore.slam.Slam` (rgbd), and each tracked frame's depth goes into an
occupancy map and a cube map at the SLAM pose (what ``mavcore map --slam`` does).
Every ``--every`` frames a row reports: resident memory (MB), keyframes, map points,
occupancy leaves, cubes, frames per second over the window, frames not OK, exceptions.
At the end: the memory growth after warm-up (target: within 5 %).

    nice .venv/bin/python benchmarks/soak.py [--frames 10000] [--every 1000]
"""

from __future__ import annotations

import argparse
import tempfile
import time
import traceback
from pathlib import Path

import numpy as np
import psutil


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=10000)
    parser.add_argument("--every", type=int, default=1000)
    parser.add_argument("--sequence-frames", type=int, default=150)
    parser.add_argument("--warmup", type=int, default=2000, help="frames before the memory base")
    args = parser.parse_args()

    from mavcore.io.sequence import open_sequence
    from mavcore.mapping.cloud import depth_to_cloud
    from mavcore.mapping.cubes import CubeMap
    from mavcore.mapping.occupancy import OccupancyMap
    from mavcore.slam import Slam, SlamConfig
    from mavcore.synth import generate_sequence

    with tempfile.TemporaryDirectory(prefix="mavcore-soak-") as tmp:
        folder = generate_sequence("xyz", Path(tmp) / "xyz", seed=3, n_frames=args.sequence_frames)
        seq = open_sequence(folder)
        frames = [seq.load(i) for i in range(len(seq))]  # decoded once: the run measures SLAM
    period = float(np.median(np.diff([f[0] for f in frames])))
    n = len(frames)
    order = list(range(n)) + list(range(n - 2, 0, -1))  # back and forth

    slam = Slam(seq.camera, SlamConfig(mode="rgbd"))
    occupancy = OccupancyMap()
    cubes = CubeMap()
    process = psutil.Process()
    rows = []
    exceptions: list[str] = []
    not_ok = 0
    window_start = time.perf_counter()
    print(
        "| frame | RSS (MB) | keyframes | map points | occupancy leaves | cubes | frames/s "
        "| not OK | exceptions |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for k in range(args.frames):
        _, rgb, depth = frames[order[k % len(order)]]
        t = k * period
        try:
            est = slam.track(rgb, depth, t)
            if est.ok:
                cloud = depth_to_cloud(depth, seq.camera, est.T_world_cam, rgb)
                occupancy.insert(cloud)
                cubes.insert(cloud, t)
            else:
                not_ok += 1
        except Exception:  # noqa: BLE001  (counted and reported: the soak goes on)
            exceptions.append(traceback.format_exc(limit=2))
        if (k + 1) % args.every == 0:
            now = time.perf_counter()
            rss = process.memory_info().rss / 2**20
            row = (
                k + 1,
                rss,
                len(slam.keyframes()),
                len(slam.points()),
                occupancy.num_leaves,
                len(cubes),
                args.every / (now - window_start),
                not_ok,
                len(exceptions),
            )
            rows.append(row)
            print(
                f"| {row[0]} | {row[1]:.0f} | {row[2]} | {row[3]} | {row[4]} | {row[5]} "
                f"| {row[6]:.1f} | {row[7]} | {row[8]} |",
                flush=True,
            )
            window_start = time.perf_counter()
    slam.wait_for_mapper()
    base = [r[1] for r in rows if r[0] >= args.warmup]
    if len(base) >= 2:
        growth = 100.0 * (base[-1] - base[0]) / base[0]
        print(f"memory after warm-up: {base[0]:.0f} -> {base[-1]:.0f} MB ({growth:+.1f} %)")
    for text in exceptions[:3]:
        print(text)


if __name__ == "__main__":
    main()
