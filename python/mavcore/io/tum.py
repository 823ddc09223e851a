"""TUM RGB-D benchmark folders: ``rgb.txt``, ``depth.txt``, ``groundtruth.txt``,
``accelerometer.txt`` (and mavcore's ``imu.txt``, ``camera.yaml``).

RGB and depth images are associated by :func:`mavcore.io.association.associate`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mavcore.camera import CAMERA_PRESETS, PinholeCamera
from mavcore.errors import DataFormatError
from mavcore.io.association import associate
from mavcore.io.images import read_depth_png, read_gray, read_rgb
from mavcore.io.textfiles import check_timestamps, iter_rows, read_numeric_table
from mavcore.io.trajectory import Trajectory, read_tum_trajectory


@dataclass(frozen=True)
class RgbdFrame:
    """One associated RGB-D pair."""

    index: int
    t_rgb: float
    rgb_path: Path
    t_depth: float
    depth_path: Path


def read_file_list(path: str | Path) -> tuple[np.ndarray, list[Path]]:
    """``timestamp filename`` rows of rgb.txt / depth.txt: (stamps, absolute paths).

    Every listed file must exist; timestamps must increase strictly and be in seconds."""
    path = Path(path)
    stamps: list[float] = []
    files: list[Path] = []
    lines: list[int] = []
    for number, fields in iter_rows(path):
        if len(fields) != 2:
            raise DataFormatError(
                path, f"expected 'timestamp filename', found {' '.join(fields)!r}", number
            )
        try:
            stamp = float(fields[0])
        except ValueError:
            raise DataFormatError(
                path, f"timestamp {fields[0]!r} is not a number", number
            ) from None
        image = path.parent / fields[1]
        if not image.is_file():
            raise DataFormatError(path, f"listed image {fields[1]} does not exist", number)
        stamps.append(stamp)
        files.append(image)
        lines.append(number)
    arr = np.array(stamps, dtype=float)
    check_timestamps(path, arr, np.array(lines))
    return arr, files


def _camera_for(folder: Path) -> PinholeCamera:
    calib = folder / "camera.yaml"
    if calib.is_file():
        return PinholeCamera.from_yaml(calib)
    name = folder.name.lower()
    for preset in ("freiburg1", "freiburg2", "freiburg3"):
        if preset in name:
            return CAMERA_PRESETS[preset]
    return CAMERA_PRESETS["ros_default"]


class TumSequence:
    """A TUM RGB-D sequence folder.

    Parameters
    ----------
    path: the folder with ``rgb.txt`` and ``depth.txt``.
    max_dt: largest RGB/depth stamp difference accepted when associating (s).
    offset: added to depth stamps before associating (s).
    camera: intrinsics; default: ``camera.yaml`` in the folder, else the freiburg
        preset named by the folder, else the ROS default (525, 525, 319.5, 239.5).
    """

    def __init__(
        self,
        path: str | Path,
        max_dt: float = 0.02,
        offset: float = 0.0,
        camera: PinholeCamera | None = None,
    ):
        self.path = Path(path)
        if not self.path.is_dir():
            raise DataFormatError(self.path, "sequence folder not found")
        self.rgb_stamps, self.rgb_files = read_file_list(self.path / "rgb.txt")
        depth_list = self.path / "depth.txt"
        if depth_list.is_file():
            self.depth_stamps, self.depth_files = read_file_list(depth_list)
        else:
            self.depth_stamps, self.depth_files = np.zeros(0), []
        self.camera = camera or _camera_for(self.path)
        pairs = associate(self.rgb_stamps, self.depth_stamps, max_dt, offset)
        self.frames = [
            RgbdFrame(
                k,
                float(self.rgb_stamps[i]),
                self.rgb_files[i],
                float(self.depth_stamps[j]),
                self.depth_files[j],
            )
            for k, (i, j) in enumerate(pairs)
        ]
        #: RGB images without a depth partner within max_dt (kept, reported by `info`).
        self.unpaired_rgb = len(self.rgb_stamps) - len(pairs)
        gt = self.path / "groundtruth.txt"
        self.groundtruth: Trajectory | None = read_tum_trajectory(gt) if gt.is_file() else None
        self.accelerometer = self._read_stamped(self.path / "accelerometer.txt", 4)
        self.imu = self._read_stamped(self.path / "imu.txt", 7)

    @staticmethod
    def _read_stamped(path: Path, columns: int) -> np.ndarray | None:
        if not path.is_file():
            return None
        table, lines = read_numeric_table(path, columns)
        check_timestamps(path, table[:, 0], lines)
        return table

    def __len__(self) -> int:
        return len(self.frames)

    def load_rgb(self, i: int) -> np.ndarray:
        """RGB uint8 (H, W, 3) of associated frame i."""
        return self._load("rgb.txt", self.frames[i].rgb_path, read_rgb)

    def load_gray(self, i: int) -> np.ndarray:
        """Grey uint8 (H, W) of associated frame i."""
        return self._load("rgb.txt", self.frames[i].rgb_path, read_gray)

    def load_depth(self, i: int) -> np.ndarray:
        """Depth in metres, float32 (H, W), 0 where there is no reading."""
        return self._load(
            "depth.txt",
            self.frames[i].depth_path,
            lambda path: read_depth_png(path, self.camera.depth_factor),
        )

    def _load(
        self, list_name: str, image: Path, reader: Callable[[Path], np.ndarray]
    ) -> np.ndarray:
        """``reader(image)``; a bad image is reported at the line of the list naming it."""
        try:
            return reader(image)
        except DataFormatError as exc:
            listing = self.path / list_name
            for number, fields in iter_rows(listing):
                if len(fields) == 2 and listing.parent / fields[1] == image:
                    raise DataFormatError(listing, f"{fields[1]}: {exc.reason}", number) from None
            raise

    @property
    def timestamps(self) -> np.ndarray:
        """RGB timestamps of the associated frames."""
        return np.array([f.t_rgb for f in self.frames])

    @property
    def duration(self) -> float:
        t = self.timestamps
        return float(t[-1] - t[0]) if len(t) > 1 else 0.0

    def groundtruth_coverage(self) -> float:
        """Fraction of associated frames whose time lies inside the ground truth."""
        if self.groundtruth is None or not self.frames:
            return 0.0
        t = self.timestamps
        g = self.groundtruth.timestamps
        return float(np.mean((t >= g[0]) & (t <= g[-1])))
