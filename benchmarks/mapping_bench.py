"""Mapping benchmark (issue 4, thesis 3.3 / 3.5.3): prints the tables of the issue.

    .venv/bin/python benchmarks/mapping_bench.py [--frames 150] [--presets xyz mav]

Sequences come from mavcore.synth (Kinect depth noise on, 640x480, 30 Hz), cached under
mavcore's cache folder. Poses are the ground truth, so the numbers measure the maps and
not a tracker. Times are medians over the frames taken by the (3.13) time law, both wall
time and CPU time of the calling thread around the (single-threaded) C++ calls: rates
(points/s, Hz) come from wall time, what a user waits for; the CPU time beside them shows
how much of it other work on a shared machine took (load average printed).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
from mavcore.io.tum import TumSequence
from mavcore.mapping import (
    CubeConfig,
    CubeMap,
    CubeState,
    MappingConfig,
    Occupancy,
    OccupancyConfig,
    OccupancyMap,
    PointCloud,
    SubsamplingConfig,
    depth_to_cloud,
    frame_poses,
    select_frames,
)
from mavcore.paths import cache_dir
from mavcore.synth import SynthConfig, generate_sequence, load_scene
from rich import box
from rich.console import Console
from rich.progress import track
from rich.table import Table

console = Console(width=250)
# Where each preset's frames start: the hand-held xyz motion is under way after 3 s; the
# MAV has taken off and flies its loops after 6 s.
FIRST_FRAME_S = {"xyz": 3.0, "mav": 6.0, "floor": 3.0}


def sequence(preset: str, frames: int) -> Path:
    """The generated sequence, rendered once per recipe and generator version."""
    recipe = SynthConfig(preset=preset, n_frames=frames, first_frame_s=FIRST_FRAME_S[preset])
    out = cache_dir() / "bench" / f"mapping-{preset}-{recipe.digest()}"
    if not (out / "synth.yaml").is_file():
        generate_sequence(preset, out, config=recipe, progress=True, overwrite=True)
    return out


def timed(fn, *args):
    """(result, wall seconds, CPU seconds of this thread). The C++ calls run
    single-threaded in the calling thread, so wall minus CPU is the wait a shared
    machine adds."""
    w0, c0 = time.perf_counter(), time.thread_time()
    out = fn(*args)
    return out, time.perf_counter() - w0, time.thread_time() - c0


def keys(centres: np.ndarray, res: float) -> set[tuple[int, int, int]]:
    return {tuple(k) for k in np.floor(centres / res + 1e-9).astype(np.int64)}


def dilated(cells: set[tuple[int, int, int]]) -> set[tuple[int, int, int]]:
    """The cells and their 26 neighbours."""
    steps = [(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)]
    return {(x + a, y + b, z + c) for x, y, z in cells for a, b, c in steps}


def uniform(rows: int, cols: int) -> SubsamplingConfig:
    return SubsamplingConfig(
        step_rows_near=rows, step_rows_far=rows, step_cols_near=cols, step_cols_far=cols
    )


# (name, subsampling, OctoMap one-ray-per-cell discretization)
VARIANTS = [
    ("full", SubsamplingConfig(enabled=False), False),
    ("full, OctoMap discretize", SubsamplingConfig(enabled=False), True),
    ("(3.12) default: near 5x10, far 10x20", SubsamplingConfig(), False),
    (
        "(3.12) as printed: near 10x20, far 5x10",
        SubsamplingConfig(step_rows_near=10, step_rows_far=5, step_cols_near=20, step_cols_far=10),
        False,
    ),
    ("uniform 3x5", uniform(3, 5), False),
    ("uniform 2x3", uniform(2, 3), False),
]
DEFAULT = VARIANTS[2][0]


def run(preset: str, frames: int, rows: dict[str, list]) -> None:
    path = sequence(preset, frames)
    seq = TumSequence(path)
    scene = load_scene(path)
    cfg = MappingConfig()
    t = np.array([f.t_depth for f in seq.frames])
    posed, poses = frame_poses(t, seq.groundtruth)
    taken = select_frames(t[posed], poses, cfg.rate)
    maps = {name: OccupancyMap(OccupancyConfig(discretize=disc)) for name, _, disc in VARIANTS}
    stats = {
        name: {"points": [], "t_cloud": [], "t_octo": [], "c_cloud": [], "c_octo": [], "dist": []}
        for name, _, _ in VARIANTS
    }
    cubes = CubeMap(CubeConfig())
    t_cubes = []
    rng = np.random.default_rng(0)
    for j in track(taken, description=f"{preset}: mapping {len(taken)} frames"):
        i = int(posed[j])
        depth, rgb = seq.load_depth(i), seq.load_rgb(i)
        for name, sub, _ in VARIANTS:
            cloud, dt, ct = timed(depth_to_cloud, depth, seq.camera, poses[j], rgb, sub)
            _, dto, cto = timed(maps[name].insert, cloud)
            s = stats[name]
            s["points"].append(len(cloud))
            s["t_cloud"].append(dt)
            s["t_octo"].append(dto)
            s["c_cloud"].append(ct)
            s["c_octo"].append(cto)
            # Accuracy on at most 5000 points a frame (the full cloud has ~300k).
            pick = rng.choice(len(cloud), min(len(cloud), 5000), replace=False)
            s["dist"].append(scene.distance_to_surface(cloud.points[pick].astype(float)))
            if name == DEFAULT:
                _, dtc, _ = timed(cubes.insert, cloud, t[i])
                t_cubes.append(dtc)
    full_occ = keys(maps["full"].cells(Occupancy.OCCUPIED), 0.1)
    t_full = np.median(stats["full"]["t_octo"])
    for name, _, disc in VARIANTS:
        s = stats[name]
        n = np.array(s["points"])
        d = np.concatenate(s["dist"])
        occ = keys(maps[name].cells(Occupancy.OCCUPIED), 0.1)
        both = len(occ & full_occ)
        near = len(full_occ & dilated(occ))
        t_cloud, t_octo = np.median(s["t_cloud"]), np.median(s["t_octo"])
        c_cloud, c_octo = np.median(s["c_cloud"]), np.median(s["c_octo"])
        if not disc:
            rows["points"].append(
                [
                    preset,
                    name,
                    f"{n.mean():,.0f}",
                    f"{n.sum() * 15 / 1e6:.1f}",
                    f"{1e3 * d.mean():.1f}",
                    f"{1e3 * np.percentile(d, 95):.1f}",
                ]
            )
        rows["time"].append(
            [
                preset,
                name,
                f"{n.mean():,.0f}",
                f"{1e3 * t_cloud:.2f} ({1e3 * c_cloud:.2f})",
                f"{1e3 * t_octo:.1f} ({1e3 * c_octo:.1f})",
                f"{n.mean() / t_octo / 1e6:.2f}",
                f"{1 / (t_cloud + t_octo):.0f}",
                f"{t_full / t_octo:.1f}x",
                f"{100 * both / max(1, len(full_occ)):.1f}%",
                f"{100 * both / max(1, len(occ)):.1f}%",
                f"{100 * near / max(1, len(full_occ)):.1f}%",
            ]
        )
    rows["frames"].append(
        [
            preset,
            str(len(seq)),
            str(len(taken)),
            f"{len(taken) / (t[-1] - t[0]):.1f}",
            f"{1e3 * np.median(t_cubes):.1f}",
            str(len(cubes)),
        ]
    )
    outliers(preset, seq, scene, posed, poses, taken, rows)


def outliers(preset, seq, scene, posed, poses, taken, rows) -> None:
    """1% of the sampled points moved to a random range in front of the true surface."""
    half_diagonal = np.sqrt(3) / 2 * 0.1
    sub = SubsamplingConfig()
    clouds = [
        depth_to_cloud(seq.load_depth(int(posed[j])), seq.camera, poses[j], None, sub)
        for j in taken
    ]
    for weight in (0.0, 0.1):
        for threshold in (3, 10):
            rng = np.random.default_rng(1)
            config = CubeConfig(obstacle_threshold=threshold, free_weight=weight)
            cubes, clean = CubeMap(config), CubeMap(config)
            injected = total = 0
            for k, cloud in enumerate(clouds):
                clean.insert(cloud, float(k))
                bad = rng.random(len(cloud)) < 0.01
                points = cloud.points.copy()
                ray = points[bad] - cloud.origin
                points[bad] = cloud.origin + ray * rng.uniform(0.15, 0.95, (bad.sum(), 1))
                injected += int(bad.sum())
                total += len(cloud)
                cubes.insert(PointCloud(points, None, cloud.origin), float(k))
            c = cubes.cubes()
            obstacles = c.centres[c.states == CubeState.OBSTACLE]
            far = scene.distance_to_surface(obstacles) > half_diagonal + 1e-6
            rows["outliers"].append(
                [
                    preset,
                    "thesis counting" if weight == 0 else "rays wear counts (default)",
                    str(threshold),
                    f"{100 * injected / total:.2f}%",
                    str(clean.cubes().count(CubeState.OBSTACLE)),
                    str(len(obstacles)),
                    str(int(far.sum())),
                ]
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=150, help="frames per generated sequence (30 Hz)")
    ap.add_argument("--presets", nargs="+", default=["xyz", "mav"])
    args = ap.parse_args()
    rows: dict[str, list] = {"points": [], "time": [], "frames": [], "outliers": []}
    for preset in args.presets:
        run(preset, args.frames, rows)
    load = os.getloadavg()[0]
    heads = {
        "points": (
            "Points per frame, dense-map memory and accuracy (distance to the true surfaces)",
            ["seq", "cloud", "points/frame", "map MB (15 B/pt)", "mean mm", "p95 mm"],
        ),
        "time": (
            f"OctoMap at 10 cm: wall (CPU) time per frame, rates from wall time (median; "
            f"load average {load:.1f} on "
            f"{os.cpu_count()} cores) and occupied cells against the full cloud's",
            [
                "seq",
                "cloud",
                "points/frame",
                "cloud ms (C++)",
                "OctoMap ms",
                "Mpts/s",
                "cloud+OctoMap Hz",
                "insertion speed-up",
                "full's occupied kept",
                "occupied also in full",
                "full's occupied within 1 cell",
            ],
        ),
        "frames": (
            "Time law (3.13) and cube map",
            ["seq", "frames", "taken", "taken Hz", "cube map wall ms/frame", "cubes"],
        ),
        "outliers": (
            "1% outliers in front of the surfaces: obstacle cubes in free space (centre "
            "farther than the half diagonal from every surface)",
            [
                "seq",
                "cube map",
                "threshold",
                "outliers",
                "obstacles (clean)",
                "obstacles (outliers)",
                "in free space",
            ],
        ),
    }
    for key, (title, columns) in heads.items():
        table = Table(title=title, box=box.MARKDOWN)
        for c in columns:
            table.add_column(c, justify="right")
        for r in rows[key]:
            table.add_row(*r)
        console.print(table)


if __name__ == "__main__":
    main()
