"""From posed RGB-D frames to the four maps: dense coloured cloud, sparse cloud, OctoMap
occupancy and the cube map (thesis 3.3, 3.5.3)."""

from __future__ import annotations

import time as _time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore.camera import PinholeCamera
from mavcore.io.formats import Dataset
from mavcore.io.sequence import RgbdSequence, open_sequence
from mavcore.io.trajectory import Trajectory
from mavcore.mapping.cloud import DenseMap, PointCloud, depth_to_cloud
from mavcore.mapping.config import MappingConfig, SubsamplingConfig
from mavcore.mapping.cubes import CubeMap
from mavcore.mapping.occupancy import OccupancyMap
from mavcore.mapping.ply import write_ply
from mavcore.mapping.rate import select_frames
from mavcore.report import progress_bar


@dataclass
class MapStats:
    """Counters and timings of a mapping run (seconds are wall-clock totals)."""

    frames_in: int = 0
    frames_taken: int = 0
    frames_without_pose: int = 0
    points: int = 0
    seconds_sampling: float = 0.0
    seconds_occupancy: float = 0.0
    seconds_cubes: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass
class MapBuilder:
    """Accumulates posed frames into the dense map, the occupancy octree and the cube map."""

    camera: PinholeCamera
    config: MappingConfig = field(default_factory=MappingConfig)

    def __post_init__(self) -> None:
        self.dense = DenseMap()
        self.occupancy = OccupancyMap(self.config.occupancy)
        self.cubes = CubeMap(self.config.cubes)
        self.stats = MapStats()
        self.camera_positions: list[NDArray[np.float64]] = []
        #: The vehicle of each entry of ``camera_positions`` (0 for a single camera).
        self.camera_vehicles: list[int] = []

    def add_frame(
        self,
        depth: ArrayLike,
        T_world_cam: ArrayLike,
        time: float,
        rgb: ArrayLike | None = None,
        camera: PinholeCamera | None = None,
        vehicle: int = 0,
    ) -> PointCloud:
        """Sample one frame (3.12) and add it to all maps; returns the sampled cloud.
        ``camera`` is the frame's own camera (default: the builder's), so that vehicles
        with different cameras feed one map; ``vehicle`` labels its camera path."""
        camera = camera or self.camera
        t0 = _time.perf_counter()
        cloud = depth_to_cloud(depth, camera, T_world_cam, rgb, self.config.subsampling)
        t1 = _time.perf_counter()
        if self.config.occupancy.source == "full":
            full = SubsamplingConfig(enabled=False)
            self.occupancy.insert(depth_to_cloud(depth, camera, T_world_cam, None, full))
        else:
            self.occupancy.insert(cloud)
        t2 = _time.perf_counter()
        self.cubes.insert(cloud, time)
        t3 = _time.perf_counter()
        self.dense.add(cloud)
        self.camera_positions.append(cloud.origin)
        self.camera_vehicles.append(vehicle)
        s = self.stats
        s.frames_taken += 1
        s.points += len(cloud)
        s.seconds_sampling += t1 - t0
        s.seconds_occupancy += t2 - t1
        s.seconds_cubes += t3 - t2
        return cloud

    def write(
        self,
        out_dir: str | Path,
        sparse_points: ArrayLike | None = None,
        up: ArrayLike = (0.0, 0.0, 1.0),
    ) -> dict[str, Path]:
        """Write dense.ply, sparse.ply (when points are given), occupancy.bt, cubes.txt,
        map.png and config.yaml into ``out_dir``; returns the paths by name. ``up`` is the
        world's vertical for the picture's top view: z for ground truth (TUM, synth),
        (0, -1, 0) for a SLAM world whose origin is a level first camera (y down)."""
        from mavcore.mapping.plots import plot_map

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = {
            "dense": write_ply(out / "dense.ply", self.dense.points, self.dense.colors),
            "occupancy": self.occupancy.save(out / "occupancy.bt"),
            "cubes": self.cubes.save(out / "cubes.txt"),
        }
        if sparse_points is not None:
            paths["sparse"] = write_ply(out / "sparse.ply", sparse_points)
        # The cameras of the taken frames, one path per vehicle.
        positions = np.array(self.camera_positions).reshape(-1, 3)
        vehicles = np.array(self.camera_vehicles, dtype=int)
        tracks = [positions[vehicles == v] for v in sorted(set(self.camera_vehicles))]
        paths["picture"] = plot_map(
            out / "map.png",
            self.dense.points,
            self.dense.colors,
            tracks or [positions],
            self.cubes.cubes(),
            up=up,
        )
        paths["config"] = out / "config.yaml"
        self.config.to_yaml(paths["config"])
        return paths


def frame_poses(
    frame_times: ArrayLike, trajectory: Trajectory, max_gap: float = 0.2
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Indices of the frames that have a pose and their poses T_world_cam, interpolated
    between the two trajectory samples around each frame. A frame outside the
    trajectory's span, or in a gap longer than ``max_gap`` seconds between two samples
    (a SLAM trajectory leaves out its lost frames), has no pose."""
    t = np.asarray(frame_times, dtype=float)
    stamps = trajectory.timestamps
    last = len(stamps) - 1
    after = np.searchsorted(stamps, t)  # first sample at or after each frame
    hi, lo = np.clip(after, 0, last), np.clip(after - 1, 0, last)
    on_sample = np.isclose(stamps[hi], t, rtol=0.0, atol=1e-9)
    in_span = (t >= stamps[0] - 1e-9) & (t <= stamps[-1] + 1e-9)
    inside = np.flatnonzero(in_span & (on_sample | (stamps[hi] - stamps[lo] <= max_gap)))
    poses = trajectory.interpolate(t[inside]) if len(inside) else np.zeros((0, 4, 4))
    return inside, poses


def build_from_sequence(
    sequence: str | Path | Dataset | RgbdSequence,
    trajectory: Trajectory | None = None,
    config: MappingConfig | None = None,
    progress: bool = True,
    max_frames: int | None = None,
) -> MapBuilder:
    """Map an RGB-D sequence (a TUM or EuRoC folder, its reader, or an
    :class:`~mavcore.io.sequence.RgbdSequence`) with the camera poses of ``trajectory``
    (default: the sequence's ground truth of the camera). Frames outside the
    trajectory's time span have no pose and are counted in ``stats.frames_without_pose``."""
    return build_from_sequences([sequence], [trajectory], config, progress, max_frames)


def build_from_sequences(
    sequences: Sequence[str | Path | Dataset | RgbdSequence],
    trajectories: Sequence[Trajectory | None] | None = None,
    config: MappingConfig | None = None,
    progress: bool = True,
    max_frames: int | None = None,
) -> MapBuilder:
    """One map from several vehicles (thesis 3.3: the dense map is assembled from each
    vehicle's poses and depths): every sequence's frames, placed by its own trajectory
    (default: its ground truth) in the common world and seen through its own camera, go
    into the same dense, occupancy and cube maps in timestamp order (the cube map's
    vanishing (3.5.3) follows time). The time sampling (3.13) runs per vehicle.
    ``max_frames`` bounds the frames taken in all. The trajectories must share one
    world: those of one cooperative SLAM run, or the ground truths of one setup."""
    if max_frames is not None and max_frames < 1:
        # taken[:0] or taken[:-n] would silently map nothing or drop the last frames.
        raise ValueError(f"max_frames must be >= 1, got {max_frames}")
    if not sequences:
        raise ValueError("no sequences to map")
    seqs = [open_sequence(s) for s in sequences]
    trajectories = list(trajectories) if trajectories is not None else [None] * len(seqs)
    if len(trajectories) != len(seqs):
        raise ValueError(f"{len(trajectories)} trajectories for {len(seqs)} sequences")
    builder = MapBuilder(seqs[0].camera, config or MappingConfig())
    # (time, vehicle, frame index, pose) of every frame taken, all vehicles together.
    frames: list[tuple[float, int, int, NDArray[np.float64]]] = []
    for vehicle, (seq, trajectory) in enumerate(zip(seqs, trajectories)):
        trajectory = trajectory if trajectory is not None else seq.groundtruth
        if trajectory is None:
            raise ValueError(f"{seq.path}: no trajectory given and no ground truth in the sequence")
        # The depth image is the geometry: pose it at the depth stamp (RGB may lag a few ms).
        times = seq.depth_timestamps
        posed, poses = frame_poses(times, trajectory)
        builder.stats.frames_in += len(times)
        builder.stats.frames_without_pose += len(times) - len(posed)
        for j in select_frames(times[posed], poses, builder.config.rate):  # (3.13)
            i = int(posed[j])
            frames.append((float(times[i]), vehicle, i, poses[j]))
    frames.sort(key=lambda f: (f[0], f[1]))
    if max_frames is not None:
        frames = frames[:max_frames]
    with progress_bar(progress, transient=True) as bar:
        task = bar.add_task("mapping", total=len(frames))
        for t, vehicle, i, T_world_cam in frames:
            seq = seqs[vehicle]
            rgb, depth = seq.load_rgbd(i)
            builder.add_frame(depth, T_world_cam, t, rgb, camera=seq.camera, vehicle=vehicle)
            bar.advance(task)
    return builder
