"""Pinhole camera model (thesis (1.2)-(1.3)), presets and YAML calibration files."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from numpy.typing import ArrayLike, NDArray

from mavcore.atomic import write_text_atomic
from mavcore.config import read_yaml
from mavcore.errors import DataFormatError


@dataclass(frozen=True)
class PinholeCamera:
    """Intrinsics of a pinhole camera with optional radial-tangential distortion.

    ``distortion`` follows OpenCV's order (k1, k2, p1, p2[, k3]). ``depth_factor``
    is the number of depth-PNG units per metre (TUM: 5000).
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int = 640
    height: int = 480
    distortion: tuple[float, ...] = field(default_factory=tuple)
    depth_factor: float = 5000.0
    name: str = "custom"

    def __post_init__(self) -> None:
        if not (0 < self.fx < np.inf and 0 < self.fy < np.inf):
            raise ValueError(f"focal lengths must be positive, got fx={self.fx}, fy={self.fy}")
        if not (np.isfinite(self.cx) and np.isfinite(self.cy)):
            raise ValueError(f"principal point must be finite, got ({self.cx}, {self.cy})")
        if not all(np.isfinite(d) for d in self.distortion):
            raise ValueError(f"distortion coefficients must be finite, got {self.distortion}")
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"image size must be positive, got {self.width}x{self.height}")
        if not 0 < self.depth_factor < np.inf:
            raise ValueError(f"depth_factor must be positive, got {self.depth_factor}")

    @property
    def K(self) -> NDArray[np.float64]:
        """3x3 intrinsic matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def project(self, points_cam: ArrayLike) -> NDArray[np.float64]:
        """(N, 3) camera-frame points to (N, 2) pixels, ignoring distortion (1.2)."""
        p = np.atleast_2d(np.asarray(points_cam, dtype=float))
        z = p[:, 2]
        return np.stack([self.fx * p[:, 0] / z + self.cx, self.fy * p[:, 1] / z + self.cy], axis=1)

    def backproject(self, pixels: ArrayLike, depth: ArrayLike) -> NDArray[np.float64]:
        """(N, 2) pixels with (N,) depths along z to (N, 3) camera-frame points."""
        uv = np.atleast_2d(np.asarray(pixels, dtype=float))
        z = np.asarray(depth, dtype=float).reshape(-1)
        x = (uv[:, 0] - self.cx) / self.fx * z
        y = (uv[:, 1] - self.cy) / self.fy * z
        return np.stack([x, y, z], axis=1)

    def depth_to_points(self, depth_m: NDArray) -> NDArray[np.float64]:
        """(H, W) metric depth image to (H, W, 3) camera-frame points (z = 0 where no reading)."""
        h, w = depth_m.shape
        u, v = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
        z = depth_m.astype(float)
        return np.dstack([(u - self.cx) / self.fx * z, (v - self.cy) / self.fy * z, z])

    def scaled(self, factor: float) -> PinholeCamera:
        """The same camera at another resolution (pixel-centre convention)."""
        return PinholeCamera(
            fx=self.fx * factor,
            fy=self.fy * factor,
            cx=(self.cx + 0.5) * factor - 0.5,
            cy=(self.cy + 0.5) * factor - 0.5,
            width=int(round(self.width * factor)),
            height=int(round(self.height * factor)),
            distortion=self.distortion,
            depth_factor=self.depth_factor,
            name=f"{self.name}@{factor:g}",
        )

    def to_yaml(self, path: str | Path) -> None:
        """Write a calibration file readable by :meth:`from_yaml`."""
        data = {
            "camera": {
                "name": self.name,
                "width": self.width,
                "height": self.height,
                "fx": self.fx,
                "fy": self.fy,
                "cx": self.cx,
                "cy": self.cy,
                "distortion": list(self.distortion),
                "depth_factor": self.depth_factor,
            }
        }
        write_text_atomic(path, yaml.safe_dump(data, sort_keys=False))

    @classmethod
    def from_yaml(cls, path: str | Path) -> PinholeCamera:
        """Read a calibration file: a ``camera:`` mapping with fx, fy, cx, cy, width,
        height and optional distortion, depth_factor, name."""
        path = Path(path)
        data = read_yaml(path, "calibration file")
        if not isinstance(data, dict) or not isinstance(data.get("camera"), dict):
            raise DataFormatError(path, "expected a top-level 'camera:' mapping")
        cam = data["camera"]
        missing = [k for k in ("fx", "fy", "cx", "cy", "width", "height") if k not in cam]
        if missing:
            raise DataFormatError(path, f"camera calibration lacks {', '.join(missing)}")
        try:
            return cls(
                fx=float(cam["fx"]),
                fy=float(cam["fy"]),
                cx=float(cam["cx"]),
                cy=float(cam["cy"]),
                width=int(cam["width"]),
                height=int(cam["height"]),
                distortion=tuple(float(d) for d in cam.get("distortion", []) or []),
                depth_factor=float(cam.get("depth_factor", 5000.0)),
                name=str(cam.get("name", path.stem)),
            )
        except (TypeError, ValueError) as exc:
            raise DataFormatError(path, f"bad camera calibration value: {exc}") from exc

    @classmethod
    def preset(cls, name: str) -> PinholeCamera:
        """A named preset: freiburg1, freiburg2, freiburg3, ros_default."""
        try:
            return CAMERA_PRESETS[name]
        except KeyError:
            raise ValueError(
                f"unknown camera preset {name!r}; choose one of {', '.join(CAMERA_PRESETS)}"
            ) from None


# Calibrations published with the TUM RGB-D benchmark (RGB camera, 640x480).
CAMERA_PRESETS: dict[str, PinholeCamera] = {
    "freiburg1": PinholeCamera(
        517.3,
        516.5,
        318.6,
        255.3,
        distortion=(0.2624, -0.9531, -0.0054, 0.0026, 1.1633),
        name="freiburg1",
    ),
    "freiburg2": PinholeCamera(
        520.9,
        521.0,
        325.1,
        249.7,
        distortion=(0.2312, -0.7849, -0.0033, -0.0001, 0.9172),
        name="freiburg2",
    ),
    "freiburg3": PinholeCamera(535.4, 539.2, 320.1, 247.6, name="freiburg3"),
    "ros_default": PinholeCamera(525.0, 525.0, 319.5, 239.5, name="ros_default"),
}
