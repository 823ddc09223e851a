"""Fuzz targets shared by benchmarks/fuzz.py (>= 10,000 inputs per target, crashes
counted in subprocesses) and tests/test_fuzz.py (hypothesis, bounded to seconds).

A *loader* target has a valid seed file (generated here, never real data), the
loader that reads it, and the errors that count as clean: :class:`DataFormatError`
(naming the file, and the line where there is one). A *binding* target draws
arguments for a public function taking arrays (wrong dtype, shape, NaN, empty, huge)
and counts ``ValueError`` / ``TypeError`` as clean. Anything else is a bug."""

from __future__ import annotations

import re
import struct
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mavcore.errors import DataFormatError

# ---------------------------------------------------------------------------------------
# Mutations of a seed file's bytes.

_NUMBERS = [b"1e308", b"-1", b"0", b"nan", b"inf", b"-inf", b"99999999999999999999", b"1e-320",
            b"-2147483649", b"4294967296", b"", b"0x10", b"1,5", b"--3"]  # fmt: skip
_WORDS = [0, 0xFFFFFFFF, 0x7FFFFFFF, 0x80000000, 1 << 40, 2**63 - 1, 2**64 - 1]
_NUMBER_RE = re.compile(rb"-?\d+(\.\d+)?(e-?\d+)?")


def mutate(seed: bytes, rng: np.random.Generator) -> bytes:
    """One mutated input: bit flips, interesting bytes, truncation, insertion,
    duplication, number replacement, huge size words or random bytes (1-3 stacked)."""
    data = bytearray(seed)
    for _ in range(int(rng.integers(1, 4))):
        kind = int(rng.integers(0, 8))
        n = len(data)
        if kind == 0 and n:  # bit flips
            for _ in range(int(rng.integers(1, 17))):
                i = int(rng.integers(0, n))
                data[i] ^= 1 << int(rng.integers(0, 8))
        elif kind == 1 and n:  # interesting bytes
            for _ in range(int(rng.integers(1, 5))):
                data[int(rng.integers(0, n))] = int(rng.choice([0, 0xFF, 0x7F, 0x80, 0x0A, 0x20]))
        elif kind == 2:  # truncation
            data = data[: int(rng.integers(0, n + 1))]
        elif kind == 3:  # random bytes inserted
            i = int(rng.integers(0, n + 1))
            data[i:i] = rng.bytes(int(rng.integers(1, 64)))
        elif kind == 4 and n:  # a chunk duplicated
            i = int(rng.integers(0, n))
            j = min(n, i + int(rng.integers(1, 256)))
            data[j:j] = data[i:j]
        elif kind == 5:  # a number replaced (text formats)
            matches = list(_NUMBER_RE.finditer(bytes(data)))
            if matches:
                m = matches[int(rng.integers(0, len(matches)))]
                data[m.start() : m.end()] = _NUMBERS[int(rng.integers(0, len(_NUMBERS)))]
        elif kind == 6 and n >= 8:  # a huge size word (binary formats)
            i = int(rng.integers(0, n - 7))
            word = _WORDS[int(rng.integers(0, len(_WORDS)))]
            data[i : i + 8] = struct.pack("<Q", word)
        elif kind == 7:  # random bytes instead
            data = bytearray(rng.bytes(int(rng.integers(0, max(2 * n, 16)))))
    return bytes(data)


def fix_mavmap_checksum(data: bytes) -> bytes:
    """A mutated map file with a valid header size and CRC, so that the parser behind
    the checksum is reached (magic 8 B, version 4 B, size 8 B, payload, CRC-32 4 B)."""
    if len(data) < 24:
        return data
    payload = data[20:-4]
    return (
        data[:12]
        + struct.pack("<Q", len(payload))
        + payload
        + struct.pack("<I", zlib.crc32(payload))
    )


# ---------------------------------------------------------------------------------------
# Seeds: small valid files, generated.


def _poses(n: int, rng: np.random.Generator) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    poses = np.tile(np.eye(4), (n, 1, 1))
    poses[:, :3, :3] = Rotation.random(n, random_state=1).as_matrix()
    poses[:, :3, 3] = rng.normal(size=(n, 3))
    return poses


def _seed_trajectory(folder: Path) -> Path:
    from mavcore.io.trajectory import Trajectory, write_tum_trajectory

    path = folder / "traj.txt"
    write_tum_trajectory(path, Trajectory(1.0 + np.arange(20) * 0.05, _poses(20, _rng())))
    return path


def _seed_tum_list(folder: Path) -> Path:
    (folder / "rgb").mkdir(exist_ok=True)
    lines = ["# color images", "# timestamp filename"]
    for i in range(10):
        name = f"rgb/{1305031102.1 + i * 0.033:.6f}.png"
        (folder / name).write_bytes(b"")
        lines.append(f"{1305031102.1 + i * 0.033:.6f} {name}")
    path = folder / "rgb.txt"
    path.write_text("\n".join(lines) + "\n")
    return path


def _seed_asl_groundtruth(folder: Path) -> Path:
    from scipy.spatial.transform import Rotation

    rng = _rng()
    rows = ["#time(ns),px,py,pz,qw,qx,qy,qz,vx,vy,vz,bwx,bwy,bwz,bax,bay,baz"]
    q = Rotation.random(20, random_state=2).as_quat()  # x y z w
    for i in range(20):
        vals = [*rng.normal(size=3), q[i, 3], *q[i, :3], *rng.normal(size=9)]
        rows.append(f"{1403715273262142976 + i * 5000000}," + ",".join(f"{v:.6f}" for v in vals))
    path = folder / "gt_asl.csv"
    path.write_text("\n".join(rows) + "\n")
    return path


_CAM_YAML = """%YAML:1.0
sensor_type: camera
comment: VI-Sensor cam0 (MT9M034)
T_BS:
  cols: 4
  rows: 4
  data: [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,
         0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,
        -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,
         0.0, 0.0, 0.0, 1.0]
rate_hz: 20
resolution: [752, 480]
camera_model: pinhole
intrinsics: [458.654, 457.296, 367.215, 248.375]
distortion_model: radial-tangential
distortion_coefficients: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]
"""

_IMU_YAML = """%YAML:1.0
sensor_type: imu
T_BS:
  cols: 4
  rows: 4
  data: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]
rate_hz: 200
gyroscope_noise_density: 1.6968e-04
gyroscope_random_walk: 1.9393e-05
accelerometer_noise_density: 2.0000e-3
accelerometer_random_walk: 3.0000e-3
"""


def _euroc_folder(folder: Path) -> Path:
    """A tiny ASL folder: cam0 (3 listed images), imu0 (20 samples)."""
    mav0 = folder / "mav0"
    (mav0 / "cam0" / "data").mkdir(parents=True, exist_ok=True)
    (mav0 / "imu0").mkdir(parents=True, exist_ok=True)
    (mav0 / "cam0" / "sensor.yaml").write_text(_CAM_YAML)
    rows = ["#timestamp [ns],filename"]
    for i in range(3):
        t = 1403715273262142976 + i * 50000000
        (mav0 / "cam0" / "data" / f"{t}.png").write_bytes(b"")
        rows.append(f"{t},{t}.png")
    (mav0 / "cam0" / "data.csv").write_text("\n".join(rows) + "\n")
    (mav0 / "imu0" / "sensor.yaml").write_text(_IMU_YAML)
    rng = _rng()
    rows = ["#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y,w_RS_S_z,a_RS_S_x [m s^-2],a_y,a_z"]
    for i in range(20):
        vals = [*rng.normal(0, 0.1, size=3), *rng.normal(0, 1, size=3) + [9.81, 0, 0]]
        rows.append(f"{1403715273262142976 + i * 5000000}," + ",".join(f"{v:.6f}" for v in vals))
    (mav0 / "imu0" / "data.csv").write_text("\n".join(rows) + "\n")
    return folder


def _image(height: int = 48, width: int = 64) -> np.ndarray:
    rng = _rng()
    return (rng.random((height, width, 3)) * 255).astype(np.uint8)


def _seed_png(folder: Path) -> Path:
    import cv2

    path = folder / "image.png"
    cv2.imwrite(str(path), _image())
    return path


def _seed_jpeg(folder: Path) -> Path:
    import cv2

    path = folder / "image.jpg"
    cv2.imwrite(str(path), _image())
    return path


def _seed_depth_png(folder: Path) -> Path:
    from mavcore.io.images import write_depth_png

    path = folder / "depth.png"
    write_depth_png(path, (_rng().random((48, 64)) * 3 + 0.5).astype(np.float32), 5000.0)
    return path


def _seed_camera_yaml(folder: Path) -> Path:
    from mavcore.camera import PinholeCamera

    path = folder / "camera.yaml"
    PinholeCamera.preset("freiburg1").to_yaml(path)
    return path


def _seed_config_yaml(folder: Path) -> Path:
    from mavcore.slam import SlamConfig

    path = folder / "slam.yaml"
    SlamConfig(mode="depth-every-frame").to_yaml(path)
    return path


def _small_slam(synchronous: bool = True):
    """A SLAM on a 96x72 camera that has mapped one generated frame."""
    from mavcore.camera import PinholeCamera
    from mavcore.slam import Slam, SlamConfig

    camera = PinholeCamera(80.0, 80.0, 47.5, 35.5, 96, 72)
    config = SlamConfig(mode="rgbd")
    config.mapper.synchronous = synchronous
    config.tracker.min_inliers = 6
    return Slam(camera, config)


def _textured_frame() -> tuple[np.ndarray, np.ndarray]:
    import cv2

    rng = np.random.default_rng(3)
    gray = cv2.resize((rng.random((9, 12)) * 255).astype(np.uint8), (96, 72), cv2.INTER_CUBIC)
    gray = cv2.add(gray, (rng.random((72, 96)) * 40).astype(np.uint8))
    depth = np.full((72, 96), 1.5, np.float32)
    return gray, depth


def _seed_mavmap(folder: Path) -> Path:
    slam = _small_slam()
    gray, depth = _textured_frame()
    slam.track(gray, depth, 0.0)
    slam.track(gray, depth, 0.05)
    return slam.save(folder / "map.mavmap")


def _seed_occupancy(folder: Path, suffix: str) -> Path:
    from mavcore.mapping.cloud import PointCloud
    from mavcore.mapping.occupancy import OccupancyMap

    occupancy = OccupancyMap()
    points = _rng().uniform(-1, 1, size=(300, 3)).astype(np.float32)
    occupancy.insert(PointCloud(points, None, np.zeros(3)))
    return occupancy.save(folder / f"occupancy{suffix}")


def _seed_cubes(folder: Path) -> Path:
    from mavcore.mapping.cloud import PointCloud
    from mavcore.mapping.cubes import CubeMap

    cubes = CubeMap()
    points = _rng().uniform(-1, 1, size=(300, 3)).astype(np.float32)
    cubes.insert(PointCloud(points, None, np.zeros(3)), 0.0)
    return cubes.save(folder / "cubes.txt")


def _seed_ply(folder: Path) -> Path:
    from mavcore.mapping.ply import write_ply

    rng = _rng()
    points = rng.normal(size=(50, 3)).astype(np.float32)
    return write_ply(folder / "cloud.ply", points, rng.integers(0, 255, (50, 3), dtype=np.uint8))


def _rng() -> np.random.Generator:
    return np.random.default_rng(0)


# ---------------------------------------------------------------------------------------
# Loaders of the mutated file.


def _load_trajectory(path: Path) -> object:
    from mavcore.io.formats import read_trajectory

    return read_trajectory(path)


def _load_tum_list(path: Path) -> object:
    from mavcore.io.tum import read_file_list

    return read_file_list(path)


def _load_asl(path: Path) -> object:
    from mavcore.io.euroc import read_asl_groundtruth

    return read_asl_groundtruth(path)


def _load_euroc(path: Path) -> object:
    from mavcore.io.euroc import EurocSequence

    return EurocSequence(path.parents[2])  # the folder holding mav0/<sensor>/<file>


def _load_rgb(path: Path) -> object:
    from mavcore.io.images import read_rgb

    return read_rgb(path)


def _load_depth(path: Path) -> object:
    from mavcore.io.images import read_depth_png

    return read_depth_png(path, 5000.0)


def _load_camera(path: Path) -> object:
    from mavcore.camera import PinholeCamera

    return PinholeCamera.from_yaml(path)


def _load_config(path: Path) -> object:
    from mavcore.slam import SlamConfig

    return SlamConfig.from_yaml(path)


def _load_mavmap(path: Path) -> object:
    from mavcore.slam import Slam

    return Slam.load(path)


def _load_occupancy(path: Path) -> object:
    from mavcore.mapping.occupancy import OccupancyMap

    return OccupancyMap.load(path)


def _load_cubes(path: Path) -> object:
    from mavcore.mapping.cubes import CubeMap

    return CubeMap.load(path)


def _load_ply(path: Path) -> object:
    from mavcore.mapping.ply import read_ply

    return read_ply(path)


@dataclass(frozen=True)
class LoaderTarget:
    name: str
    seed: Callable[[Path], Path]  # writes a valid file into a folder, returns its path
    load: Callable[[Path], object]
    fix: Callable[[bytes], bytes] | None = None  # applied after mutation


def _euroc_file(relative: str) -> Callable[[Path], Path]:
    def seed(folder: Path) -> Path:
        return _euroc_folder(folder) / relative

    return seed


LOADERS: dict[str, LoaderTarget] = {
    t.name: t
    for t in [
        LoaderTarget("tum_trajectory", _seed_trajectory, _load_trajectory),
        LoaderTarget("tum_file_list", _seed_tum_list, _load_tum_list),
        LoaderTarget("asl_groundtruth_csv", _seed_asl_groundtruth, _load_asl),
        LoaderTarget("euroc_cam_csv", _euroc_file("mav0/cam0/data.csv"), _load_euroc),
        LoaderTarget("euroc_cam_yaml", _euroc_file("mav0/cam0/sensor.yaml"), _load_euroc),
        LoaderTarget("euroc_imu_csv", _euroc_file("mav0/imu0/data.csv"), _load_euroc),
        LoaderTarget("png_rgb", _seed_png, _load_rgb),
        LoaderTarget("jpeg_rgb", _seed_jpeg, _load_rgb),
        LoaderTarget("png_depth", _seed_depth_png, _load_depth),
        LoaderTarget("camera_yaml", _seed_camera_yaml, _load_camera),
        LoaderTarget("slam_config_yaml", _seed_config_yaml, _load_config),
        LoaderTarget("mavmap", _seed_mavmap, _load_mavmap),
        LoaderTarget("mavmap_crc_fixed", _seed_mavmap, _load_mavmap, fix_mavmap_checksum),
        LoaderTarget("octomap_bt", lambda f: _seed_occupancy(f, ".bt"), _load_occupancy),
        LoaderTarget("octomap_ot", lambda f: _seed_occupancy(f, ".ot"), _load_occupancy),
        LoaderTarget("cubes_txt", _seed_cubes, _load_cubes),
        LoaderTarget("ply", _seed_ply, _load_ply),
    ]
}
LOADER_ERRORS: tuple[type[BaseException], ...] = (DataFormatError,)


# ---------------------------------------------------------------------------------------
# Bindings: public functions taking arrays, called with drawn arguments.

_DTYPES = [np.uint8, np.uint16, np.int32, np.int64, np.float32, np.float64, np.bool_, object]
_SPECIALS = [np.nan, np.inf, -np.inf, 0.0, -1.0, 1e308, -1e308, 1e-320]


def draw_array(rng: np.random.Generator, like: np.ndarray) -> np.ndarray:
    """An argument near ``like``: its own, or another dtype / shape / size, with NaN,
    infinities, huge values; sometimes empty or of one more or one less dimension."""
    kind = int(rng.integers(0, 7))
    a = like.copy()
    if kind == 0:  # special values sprinkled in
        if a.size and a.dtype.kind == "f":
            idx = rng.integers(0, a.size, size=int(rng.integers(1, 4)))
            a.flat[idx] = rng.choice(_SPECIALS, size=len(idx))
    elif kind == 1:  # another dtype
        dtype = _DTYPES[int(rng.integers(0, len(_DTYPES)))]
        a = like.astype(dtype) if dtype is not object else like.astype(object)
    elif kind == 2:  # another shape, same ndim
        shape = tuple(int(rng.integers(0, 2 * s + 3)) for s in like.shape)
        a = np.resize(like, shape) if all(shape) else np.zeros(shape, like.dtype)
    elif kind == 3:  # empty
        a = np.zeros((0,) * max(like.ndim, 1), like.dtype)
    elif kind == 4:  # one dimension more or less
        a = like[..., None] if rng.random() < 0.5 or like.ndim == 0 else like.reshape(-1)
    elif kind == 5:  # non-contiguous view
        a = like[::2] if like.ndim else like
    elif kind == 6:  # all special
        if like.dtype.kind == "f":
            a = np.full(like.shape, rng.choice(_SPECIALS), like.dtype)
    return a


def _bind_track(rng: np.random.Generator) -> None:
    slam = _BINDING_STATE.setdefault("slam", _small_slam(synchronous=True))
    gray, depth = _textured_frame()
    t = float(rng.choice([0.0, 1.0, np.nan, -1.0, 1e300]))
    slam.track(draw_array(rng, gray), draw_array(rng, depth), t)


def _bind_set_pose(rng: np.random.Generator) -> None:
    slam = _BINDING_STATE.setdefault("slam", _small_slam(synchronous=True))
    slam.set_tracker_pose(0, draw_array(rng, np.eye(4)))


def _bind_corners(rng: np.random.Generator) -> None:
    from mavcore.features import detect_corners

    detect_corners(draw_array(rng, _textured_frame()[0]))


def _bind_depth_to_cloud(rng: np.random.Generator) -> None:
    from mavcore.camera import PinholeCamera
    from mavcore.mapping.cloud import depth_to_cloud

    gray, depth = _textured_frame()
    camera = PinholeCamera(80.0, 80.0, 47.5, 35.5, 96, 72)
    rgb = np.stack([gray] * 3, -1)
    depth_to_cloud(draw_array(rng, depth), camera, draw_array(rng, np.eye(4)), draw_array(rng, rgb))


def _bind_occupancy(rng: np.random.Generator) -> None:
    from mavcore.mapping.cloud import PointCloud
    from mavcore.mapping.occupancy import OccupancyMap

    occupancy = _BINDING_STATE.setdefault("occupancy", OccupancyMap())
    points = np.random.default_rng(4).uniform(-1, 1, size=(20, 3)).astype(np.float32)
    occupancy.insert(PointCloud(draw_array(rng, points), None, draw_array(rng, np.zeros(3))))
    occupancy.state_at(draw_array(rng, points.astype(float)))
    occupancy.along(draw_array(rng, np.zeros(3)), draw_array(rng, np.ones(3)))


def _bind_cubes(rng: np.random.Generator) -> None:
    from mavcore.mapping.cloud import PointCloud
    from mavcore.mapping.cubes import CubeMap

    cubes = _BINDING_STATE.setdefault("cubes", CubeMap())
    points = np.random.default_rng(5).uniform(-1, 1, size=(20, 3)).astype(np.float32)
    t = _BINDING_STATE["time"] = _BINDING_STATE.get("time", 0.0) + 1.0
    cubes.insert(PointCloud(draw_array(rng, points), None, draw_array(rng, np.zeros(3))), t)
    cubes.state_at(draw_array(rng, points.astype(float)))
    cubes.along(draw_array(rng, np.zeros(3)), draw_array(rng, np.ones(3)))
    cubes.in_box(draw_array(rng, -np.ones(3)), draw_array(rng, np.ones(3)))


def _bind_scale(rng: np.random.Generator) -> None:
    from mavcore.slam import estimate_scale

    visual = np.random.default_rng(6).uniform(0.5, 3, size=30)
    estimate_scale(draw_array(rng, visual), draw_array(rng, visual * 1.01))


def _bind_trajectory_eval(rng: np.random.Generator) -> None:
    from mavcore.eval import ate
    from mavcore.io.trajectory import Trajectory

    poses = _poses(30, np.random.default_rng(7))
    gt = Trajectory(np.arange(30) * 0.1, poses)
    est = Trajectory(draw_array(rng, np.arange(30) * 0.1), draw_array(rng, poses))
    ate(gt, est)


_BINDING_STATE: dict[str, object] = {}
BINDINGS: dict[str, Callable[[np.random.Generator], None]] = {
    "Slam.track": _bind_track,
    "Slam.set_tracker_pose": _bind_set_pose,
    "detect_corners": _bind_corners,
    "depth_to_cloud": _bind_depth_to_cloud,
    "OccupancyMap insert/state_at/along": _bind_occupancy,
    "CubeMap insert/state_at/along/in_box": _bind_cubes,
    "estimate_scale": _bind_scale,
    "Trajectory + ate": _bind_trajectory_eval,
}
BINDING_ERRORS: tuple[type[BaseException], ...] = (ValueError, TypeError)
