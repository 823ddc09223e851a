"""Speed of the synthetic RGB-D renderer and sequence writer (mavcore.synth).

    .venv/bin/python benchmarks/synth_render.py [--frames 60] [--preset mav]

Prints a markdown table: per-frame time and frames/s of the ray cast alone, the
textured RGB render, the Kinect depth model, and of writing a whole TUM folder (RGB +
depth render at their own stamps, noise, PNG encoding, IMU and ground truth), at 640x480.
"""

from __future__ import annotations

import argparse
import itertools
import tempfile
import time
from pathlib import Path

import numpy as np
from mavcore.camera import PinholeCamera
from mavcore.synth import KinectModel, generate_sequence, get_preset, kinect_depth
from mavcore.synth.render import render_depth, render_hits


def _per_frame(fn, poses) -> float:
    fn(poses[0])  # warm-up: texture pyramids, ray cache
    start = time.perf_counter()
    for T in poses:
        fn(T)
    return (time.perf_counter() - start) / len(poses)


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
            start = time.perf_counter()
            generate_sequence(args.preset, Path(tmp) / "seq", n_frames=n, **options)
            rows.append((label, (time.perf_counter() - start) / n))
    size = f"{camera.width}x{camera.height}"
    print(f"\nmavcore synth, {size}, preset {args.preset}, {args.frames} frames\n")
    print("| stage | ms / frame | frames / s |")
    print("|---|---:|---:|")
    for label, seconds in rows:
        print(f"| {label} | {seconds * 1000:.1f} | {1.0 / seconds:.1f} |")


if __name__ == "__main__":
    main()
