"""Crash-safe outputs: a writer process killed (SIGKILL) at random moments while it
rewrites a map (.mavmap), a trajectory, a PLY, an OctoMap .bt, a cubes.txt and a
YAML config leaves each file either as it was or complete, never torn.

A fork server (this file run as a script) loads everything once and writes two
reference versions of every output; for each kill it forks a child that rewrites
all outputs, alternating the two versions, until the test kills it at a random
moment. Every output must then equal one reference byte for byte."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

KILLS = 60
TARGETS = ("map.mavmap", "trajectory.txt", "cloud.ply", "occupancy.bt", "cubes.txt", "slam.yaml")


def _versions(src: Path):
    """Two versions of each output: (name -> writer(path)) for version 0 and 1."""
    from mavcore.io.trajectory import Trajectory, write_tum_trajectory
    from mavcore.mapping.cloud import PointCloud
    from mavcore.mapping.cubes import CubeMap
    from mavcore.mapping.occupancy import OccupancyMap
    from mavcore.mapping.ply import write_ply
    from mavcore.slam import Slam, SlamConfig

    rng = np.random.default_rng(0)
    versions = []
    for v in range(2):
        slam = Slam.load(src / f"map{v}.mavmap")
        n = 100 + 100 * v
        poses = np.tile(np.eye(4), (n, 1, 1))
        poses[:, :3, 3] = rng.normal(size=(n, 3))
        traj = Trajectory(np.arange(n) * 0.01, poses)
        points = rng.uniform(-2, 2, size=(1000 * (v + 1), 3)).astype(np.float32)
        colors = rng.integers(0, 255, size=points.shape, dtype=np.uint8)
        cloud = PointCloud(points, colors, np.zeros(3))
        occupancy = OccupancyMap()
        occupancy.insert(cloud)
        cubes = CubeMap()
        cubes.insert(cloud, 0.0)
        config = SlamConfig(mode="rgbd" if v == 0 else "depth-every-frame")
        versions.append(
            {
                "map.mavmap": slam.save,
                "trajectory.txt": lambda p, t=traj: write_tum_trajectory(p, t),
                "cloud.ply": lambda p, c=cloud: write_ply(p, c.points, c.colors),
                "occupancy.bt": occupancy.save,
                "cubes.txt": cubes.save,
                "slam.yaml": config.to_yaml,
            }
        )
    return versions


def _serve(src: Path, work: Path) -> None:
    """Fork server: writes the references, then one killable writer child per line
    read from stdin; prints each child's pid, and 'reaped' once it is gone."""
    import cv2

    cv2.setNumThreads(0)  # no worker threads across fork
    versions = _versions(src)
    start = time.perf_counter()
    for v, writers in enumerate(versions):
        for name, write in writers.items():
            write(work / f"ref{v}" / name)
    (work / "out").mkdir()
    # The time of one pass over both versions: the kills spread over a few passes.
    print(f"ready {time.perf_counter() - start}", flush=True)
    for _ in sys.stdin:
        pid = os.fork()
        if pid == 0:
            v = 0
            while True:
                for name in TARGETS:
                    versions[v][name](work / "out" / name)
                v = 1 - v
        print(pid, flush=True)
        os.waitpid(pid, 0)
        print("reaped", flush=True)


@pytest.fixture(scope="module")
def maps(tmp_path_factory: pytest.TempPathFactory, xyz_clean: Path) -> Path:
    """Two SLAM maps (2 and 3 frames of the generated sequence), saved with a
    synchronous mapper: the fork server's loaded systems then run no thread."""
    from mavcore.io.sequence import open_sequence
    from mavcore.slam import Slam, SlamConfig

    src = tmp_path_factory.mktemp("maps")
    seq = open_sequence(xyz_clean)
    for v, frames in enumerate((2, 3)):
        config = SlamConfig(mode="rgbd")
        config.mapper.synchronous = True
        slam = Slam(seq.camera, config)
        for i in range(frames):
            t, rgb, depth = seq.load(i)
            slam.track(rgb, depth, t)
        slam.save(src / f"map{v}.mavmap")
    return src


def test_sigkill_at_random_moments_leaves_old_or_complete_files(maps: Path, tmp_path: Path) -> None:
    log = (tmp_path / "server.log").open("w")  # OctoMap's chatter, and any error
    server = subprocess.Popen(
        [sys.executable, __file__, str(maps), str(tmp_path)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=log,
        text=True,
    )
    assert server.stdout is not None and server.stdin is not None
    try:
        ready, seconds = server.stdout.readline().split()
        assert ready == "ready", (tmp_path / "server.log").read_text()
        cycle = float(seconds)
        refs = [{n: (tmp_path / f"ref{v}" / n).read_bytes() for n in TARGETS} for v in range(2)]
        for name in TARGETS:
            assert refs[0][name] != refs[1][name], name
        out = tmp_path / "out"
        rng = random.Random(1)
        interrupted = 0
        for kill in range(KILLS):
            server.stdin.write("go\n")
            server.stdin.flush()
            pid = int(server.stdout.readline())
            time.sleep(rng.uniform(0.0, cycle))
            os.kill(pid, signal.SIGKILL)
            assert server.stdout.readline().strip() == "reaped"
            temps = list(out.glob(".*.tmp"))  # a write the kill cut short
            interrupted += bool(temps)
            for t in temps:
                t.unlink()
            for name in TARGETS:
                path = out / name
                if not path.exists():
                    continue  # never written yet: the "old" state
                data = path.read_bytes()
                assert data in (refs[0][name], refs[1][name]), f"kill {kill}: {name} is torn"
        assert all((out / n).exists() for n in TARGETS)
        # The kills landed inside writes, not only between them.
        assert interrupted >= KILLS // 3, f"only {interrupted} of {KILLS} kills cut a write"
        print(f"{KILLS} kills, {interrupted} inside a write, pass {cycle:.3f} s: no torn file")
    finally:
        server.stdin.close()
        server.wait(timeout=30)
        log.close()


if __name__ == "__main__":
    _serve(Path(sys.argv[1]), Path(sys.argv[2]))
