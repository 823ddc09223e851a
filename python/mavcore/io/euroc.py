"""EuRoC MAV / ASL folders: ``mav0/cam0``, ``mav0/cam1``, ``mav0/imu0`` with their
``sensor.yaml`` (intrinsics, distortion, ``T_BS`` = T_body_sensor) and ground truth.

Timestamps in the files are nanoseconds; everything returned is in seconds.
Ground truth (body frame) is read from ``mav0/state_groundtruth_estimate0/data.csv``
when present, else from a ``groundtruth/*_asl.csv`` (or ``*.txt`` TUM) next to ``mav0``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from mavcore.camera import PinholeCamera
from mavcore.config import read_yaml
from mavcore.errors import DataFormatError
from mavcore.geometry import quat_to_rotation
from mavcore.io.association import associate
from mavcore.io.images import read_gray
from mavcore.io.textfiles import check_timestamps, iter_rows, read_numeric_table
from mavcore.io.trajectory import Trajectory, read_tum_trajectory, unit_quaternions

NS = 1e-9


def read_sensor_yaml(path: Path) -> dict:
    """An ASL ``sensor.yaml`` (OpenCV's ``%YAML:1.0`` header tolerated)."""
    data = read_yaml(path, "sensor.yaml")
    if not isinstance(data, dict):
        raise DataFormatError(path, "expected a YAML mapping")
    return data


def _matrix(path: Path, data: dict, key: str) -> np.ndarray:
    entry = data.get(key)
    if not isinstance(entry, dict) or "data" not in entry:
        raise DataFormatError(path, f"missing {key} matrix")
    try:
        values = np.asarray(entry["data"], dtype=float)
        rows, cols = int(entry.get("rows", 4)), int(entry.get("cols", 4))
    except (TypeError, ValueError) as exc:
        raise DataFormatError(path, f"bad {key} matrix: {exc}") from None
    if (rows, cols) != (4, 4) or values.size != 16:
        raise DataFormatError(path, f"{key} has {values.size} values for {rows}x{cols}, not 4x4")
    if not np.all(np.isfinite(values)):
        raise DataFormatError(path, f"{key} has a non-finite value")
    return values.reshape(rows, cols)


@dataclass
class CameraStream:
    """One ASL camera: intrinsics, extrinsics, timestamps (s) and image files."""

    name: str
    camera: PinholeCamera
    T_body_cam: np.ndarray
    timestamps: np.ndarray
    files: list[Path] = field(repr=False)

    def __len__(self) -> int:
        return len(self.timestamps)

    def load(self, i: int) -> np.ndarray:
        """Grey uint8 image i (distorted, as recorded)."""
        return read_gray(self.files[i])


@dataclass
class ImuStream:
    """IMU samples: times (s), angular rates (rad/s), specific forces (m/s^2), IMU frame."""

    timestamps: np.ndarray
    gyro: np.ndarray
    acc: np.ndarray
    T_body_imu: np.ndarray
    noise: dict[str, float]

    def __len__(self) -> int:
        return len(self.timestamps)


def _read_camera(folder: Path) -> CameraStream:
    yaml_path = folder / "sensor.yaml"
    data = read_sensor_yaml(yaml_path)
    try:
        fx, fy, cx, cy = (float(v) for v in data["intrinsics"])
        width, height = (int(v) for v in data["resolution"])
    except (KeyError, TypeError, ValueError) as exc:
        raise DataFormatError(yaml_path, f"bad or missing intrinsics/resolution: {exc}") from None
    model = data.get("distortion_model", "radial-tangential")
    if model not in ("radial-tangential", "radtan"):
        raise DataFormatError(yaml_path, f"unsupported distortion model {model!r}")
    try:
        camera = PinholeCamera(
            fx,
            fy,
            cx,
            cy,
            width=width,
            height=height,
            distortion=tuple(float(d) for d in data.get("distortion_coefficients", [])),
            name=folder.name,
        )
    except (TypeError, ValueError) as exc:
        raise DataFormatError(yaml_path, f"bad camera: {exc}") from None
    csv = folder / "data.csv"
    stamps: list[float] = []
    files: list[Path] = []
    lines: list[int] = []
    for number, fields in iter_rows(csv):
        if len(fields) != 2:
            raise DataFormatError(
                csv, f"expected 'timestamp,filename', found {','.join(fields)!r}", number
            )
        try:
            stamps.append(float(int(fields[0])))
        except ValueError:
            raise DataFormatError(
                csv, f"timestamp {fields[0]!r} is not an integer (ns)", number
            ) from None
        image = folder / "data" / fields[1]
        if not image.is_file():
            raise DataFormatError(csv, f"listed image data/{fields[1]} does not exist", number)
        files.append(image)
        lines.append(number)
    ns = np.array(stamps)
    check_timestamps(csv, ns, np.array(lines), unit="ns")
    return CameraStream(folder.name, camera, _matrix(yaml_path, data, "T_BS"), ns * NS, files)


def _read_imu(folder: Path) -> ImuStream:
    yaml_path = folder / "sensor.yaml"
    data = read_sensor_yaml(yaml_path)
    csv = folder / "data.csv"
    table, lines = read_numeric_table(csv, 7)
    check_timestamps(csv, table[:, 0], lines, unit="ns")
    try:
        noise = {
            k: float(data[k])
            for k in (
                "gyroscope_noise_density",
                "gyroscope_random_walk",
                "accelerometer_noise_density",
                "accelerometer_random_walk",
            )
            if k in data
        }
    except (TypeError, ValueError) as exc:
        raise DataFormatError(yaml_path, f"bad noise density: {exc}") from None
    return ImuStream(
        table[:, 0] * NS, table[:, 1:4], table[:, 4:7], _matrix(yaml_path, data, "T_BS"), noise
    )


def read_asl_groundtruth(csv: Path) -> tuple[Trajectory, np.ndarray]:
    """ASL ground truth csv: time(ns), p (3), q (w x y z), v (3), [biases...]."""
    rows: list[list[float]] = []
    lines: list[int] = []
    for number, fields in iter_rows(csv):
        if len(fields) < 11:
            raise DataFormatError(
                csv, f"expected >= 11 columns (t, p, q_wxyz, v), found {len(fields)}", number
            )
        try:
            row = [float(f) for f in fields[:11]]
        except ValueError:
            raise DataFormatError(csv, "non-numeric value", number) from None
        if not np.all(np.isfinite(row)):
            raise DataFormatError(csv, "non-finite value (nan or inf)", number)
        rows.append(row)
        lines.append(number)
    table = np.array(rows).reshape(-1, 11)
    check_timestamps(csv, table[:, 0], np.array(lines), unit="ns")
    poses = np.tile(np.eye(4), (len(table), 1, 1))
    q_xyzw = table[:, [5, 6, 7, 4]]  # the file's q is (w, x, y, z)
    poses[:, :3, :3] = quat_to_rotation(unit_quaternions(csv, q_xyzw, lines))
    poses[:, :3, 3] = table[:, 1:4]
    return Trajectory(table[:, 0] * NS, poses), table[:, 8:11]


class EurocSequence:
    """An EuRoC/ASL sequence: ``path`` is the folder holding ``mav0`` (or ``mav0`` itself)."""

    def __init__(self, path: str | Path):
        root = Path(path)
        mav0 = root / "mav0" if (root / "mav0").is_dir() else root
        if not (mav0 / "cam0").is_dir():
            raise DataFormatError(root, "not an ASL folder: no mav0/cam0")
        self.path = mav0.parent if mav0.name == "mav0" else mav0
        self.mav0 = mav0
        self.cam0 = _read_camera(mav0 / "cam0")
        self.cam1 = _read_camera(mav0 / "cam1") if (mav0 / "cam1").is_dir() else None
        self.imu = _read_imu(mav0 / "imu0") if (mav0 / "imu0").is_dir() else None
        self.groundtruth: Trajectory | None = None
        self.groundtruth_velocity: np.ndarray | None = None
        self.groundtruth_source: Path | None = None
        official = mav0 / "state_groundtruth_estimate0" / "data.csv"
        candidates = [official] + sorted((self.path / "groundtruth").glob("*_asl.csv"))
        for csv in candidates:
            if csv.is_file():
                self.groundtruth, self.groundtruth_velocity = read_asl_groundtruth(csv)
                self.groundtruth_source = csv
                break
        else:
            tums = sorted((self.path / "groundtruth").glob("*.txt"))
            if tums:
                self.groundtruth = read_tum_trajectory(tums[0])
                self.groundtruth_source = tums[0]

    def stereo_pairs(self, max_dt: float = 0.001) -> list[tuple[int, int]]:
        """(cam0 index, cam1 index) of frames taken together (hardware-synchronized stereo)."""
        if self.cam1 is None:
            return []
        return associate(self.cam0.timestamps, self.cam1.timestamps, max_dt=max_dt)


@dataclass
class StereoRectifier:
    """Rectification of a calibrated stereo pair and depth from disparity.

    ``camera`` is the rectified left camera (no distortion); ``T_cam0_rect`` rotates
    rectified-left coordinates into the original cam0 frame; ``baseline`` in metres.
    """

    camera: PinholeCamera
    baseline: float
    T_cam0_rect: np.ndarray
    maps_left: tuple[np.ndarray, np.ndarray] = field(repr=False)
    maps_right: tuple[np.ndarray, np.ndarray] = field(repr=False)

    @classmethod
    def from_streams(cls, left: CameraStream, right: CameraStream) -> StereoRectifier:
        size = (left.camera.width, left.camera.height)
        # T_cam1_cam0 maps cam0 coordinates into cam1: what stereoRectify wants as (R, T).
        T_cam1_cam0 = np.linalg.inv(right.T_body_cam) @ left.T_body_cam
        R = np.ascontiguousarray(T_cam1_cam0[:3, :3])
        T = np.ascontiguousarray(T_cam1_cam0[:3, 3]).reshape(3, 1)
        d0 = np.array(left.camera.distortion, dtype=float)
        d1 = np.array(right.camera.distortion, dtype=float)
        R1, R2, P1, P2, _, _, _ = cv2.stereoRectify(
            left.camera.K,
            d0,
            right.camera.K,
            d1,
            size,
            R,
            T,
            flags=cv2.CALIB_ZERO_DISPARITY,
            alpha=0,
        )
        maps_left = cv2.initUndistortRectifyMap(left.camera.K, d0, R1, P1, size, cv2.CV_32FC1)
        maps_right = cv2.initUndistortRectifyMap(right.camera.K, d1, R2, P2, size, cv2.CV_32FC1)
        camera = PinholeCamera(
            P1[0, 0], P1[1, 1], P1[0, 2], P1[1, 2], width=size[0], height=size[1], name="rectified"
        )
        baseline = float(-P2[0, 3] / P2[0, 0])
        T_cam0_rect = np.eye(4)
        T_cam0_rect[:3, :3] = R1.T  # R1 maps cam0 coordinates to rectified ones
        return cls(camera, baseline, T_cam0_rect, maps_left, maps_right)

    def rectify(self, left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return (
            cv2.remap(left, *self.maps_left, cv2.INTER_LINEAR),
            cv2.remap(right, *self.maps_right, cv2.INTER_LINEAR),
        )

    def depth(
        self,
        left_rect: np.ndarray,
        right_rect: np.ndarray,
        num_disparities: int = 64,
        block_size: int = 5,
    ) -> np.ndarray:
        """Depth (float32 m, 0 = none) of the rectified left image by OpenCV's StereoSGBM."""
        sgbm = cv2.StereoSGBM.create(
            minDisparity=0,
            numDisparities=num_disparities,
            blockSize=block_size,
            P1=8 * block_size**2,
            P2=32 * block_size**2,
            uniquenessRatio=10,
            speckleWindowSize=100,
            speckleRange=2,
            disp12MaxDiff=1,
            mode=cv2.STEREO_SGBM_MODE_SGBM,
        )
        disparity = sgbm.compute(left_rect, right_rect).astype(np.float32) / 16.0
        depth = np.zeros_like(disparity)
        valid = disparity > 0.5
        depth[valid] = self.camera.fx * self.baseline / disparity[valid]
        return depth
