"""Speed of the synthetic RGB-D renderer and sequence writer (mavcore.synth).

    .venv/bin/python benchmarks/synth_render.py [--frames 60] [--preset mav]

Prints a markdown table: per-frame wall and CPU time and frames/s of the ray cast alone, the
textured RGB render, the Kinect depth model, and of writing a whole TUM folder (RGB +
depth render at their own stamps, noise, PNG encoding, IMU and ground truth), at 640x480.
"""

from __future__ import annotations

import argparse
import itertools
import os
import tempfile
import time
from pathlib import Path

import numpy as np
from mavcore.camera import PinholeCamera
from mavcore.report import TableData
from mavcore.synth import KinectModel, generate_sequence, get_preset, kinect_depth
from mavcore.synth.render import render_depth, render_hits


def _timed(fn, n: int) -> tuple[float, float]:
    """(wall, CPU) seconds per item of ``fn()`` doing ``n`` items. CPU time tells the
    speed on an idle machine when other processes share the cores."""
    wall, cpu = time.perf_counter(), time.process_time()
    fn()
    return (time.perf_counter() - wall) / n, (time.process_time() - cpu) / n


def _per_frame(fn, poses) -> tuple[float, float]:
    fn(poses[0])  # warm-up: texture pyramids, ray cache

    def run() -> None:
        for T in poses:
            fn(T)

    return _timed(run, len(poses))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60, help="frames per measurement")
    parser.add_argument("--preset", default="mav", help="trajectory preset")
    args = parser.parse_args()
    camera = PinholeCamera.preset("ros_default")
    preset = get_preset(args.preset)
    scene = preset.make_scene()
    traj = preset.make_trajectories()[0]
    times = np.linspace(0.1, preset.default_frames / 30.0, args.frames)
    poses = traj.camera_poses(times)
    rng = np.random.default_rng(0)
    model = KinectModel()
    depth_hits = [render_depth(scene, camera, T) for T in poses[:5]]

    cycle = itertools.cycle(depth_hits)

    def kinect(_T) -> None:
        depth, hits = next(cycle)
        kinect_depth(depth, hits.cos_incidence, model, rng, camera.fx)

    rows = [
        ("ray cast (depth only)", _per_frame(lambda T: scene.raycast(camera, T), poses)),
        ("textured RGB render", _per_frame(lambda T: render_hits(scene, camera, T), poses)),
        ("Kinect depth model", _per_frame(kinect, poses)),
    ]
    for label, options in (
        ("write sequence, noise on", {}),
        ("write sequence, noise off", {"noise": False}),
        ("write sequence, motion blur 5 sub-frames", {"motion_blur_exposure_s": 0.01}),
    ):
        with tempfile.TemporaryDirectory() as tmp:
            n = max(args.frames // (3 if "blur" in label else 1), 2)
            out = Path(tmp) / "seq"

            def write(out=out, n=n, options=options) -> None:
                generate_sequence(args.preset, out, n_frames=n, **options)

            rows.append((label, _timed(write, n)))
    size = f"{camera.width}x{camera.height}"
    load = os.getloadavg()[0]
    print(f"\nmavcore synth, {size}, preset {args.preset}, {args.frames} frames")
    print(f"{os.cpu_count()} cores, load average {load:.1f} during the run\n")
    header = ["stage", "wall ms / frame", "frames / s (wall)", "CPU ms / frame", "frames / s (CPU)"]
    cells = [
        [label, f"{wall * 1000:.1f}", f"{1 / wall:.1f}", f"{cpu * 1000:.1f}", f"{1 / cpu:.1f}"]
        for label, (wall, cpu) in rows
    ]
    print(TableData("synth_render", "", header, cells).markdown(title=False), end="")


if __name__ == "__main__":
    main()
